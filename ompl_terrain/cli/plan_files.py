"""The set of files ``ompl-terrain plan`` writes into its output folder, written whole or not
at all (:mod:`ompl_terrain.outputs.folder`)."""

from __future__ import annotations

import shutil
from pathlib import Path

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs.folder import commit, staging_folder
from ompl_terrain.outputs.formats import FORMAT_FILES, OutputChoice, write_formats
from ompl_terrain.run.result import PlanResult
from ompl_terrain.scenario.files import Case, Scenario

PLAN_OUTPUTS = ("summary.json", *FORMAT_FILES, "profile.png", "path.png", "scenario.toml")
"""The files ``plan`` writes: each run replaces the whole set (a run without a path leaves
no path files of an earlier run behind)."""


def write_plan_outputs(out: Path, scenario: Scenario, case: Case, result: PlanResult,
                       scenario_text: str | None = None, figures: bool = True,
                       formats: OutputChoice | None = None) -> list[Path]:
    """Write the run's outputs into a fresh folder inside ``out``, then replace ``out``'s
    previous set with them (:func:`ompl_terrain.outputs.folder.commit`): the folder never mixes
    two runs, and a failure leaves the previous set whole and no new summary."""
    staging = staging_folder(out)
    try:
        try:
            names = [p.name for p in write_plan_files(staging, scenario, case, result,
                                                      figures, formats)]
            if scenario_text is not None:  # the run's scenario, to repeat or edit it
                from ompl_terrain.outputs.files import atomic_write

                names.append(atomic_write(staging / "scenario.toml",
                                          lambda fh: fh.write(scenario_text)).name)
        except OSError as exc:  # (name the output folder, not the staging folder)
            raise OmplTerrainError(f"cannot write the outputs into {out}: "
                                   f"{exc.strerror or exc} (nothing was written)") from exc
        commit(staging, out, names, PLAN_OUTPUTS)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [out / name for name in names]


def write_plan_files(out: Path, scenario: Scenario, case: Case, result: PlanResult,
                     figures: bool = True, formats: OutputChoice | None = None) -> list[Path]:
    """Write the plan's files straight into ``out``: ``summary.json``, the ``formats``
    (default: :data:`~ompl_terrain.outputs.formats.DEFAULT_FORMATS`) and the figures; the
    paths written."""
    terrain = scenario.terrain()
    written = write_formats(out, result, terrain,
                            {"scenario": scenario.name, "variant": case.variant,
                             "result": result.to_dict(include_path=False)},
                            case.start, case.goal, formats or OutputChoice())
    if not figures:  # (matplotlib and the two PNGs are most of a small plan's process time)
        return written
    from ompl_terrain.outputs.figures import path_figure, profile_figure

    if result.x is not None:
        profile_figure(result, path=out / "profile.png")
        written.append(out / "profile.png")
    path_figure(terrain, [result], start=case.start, goal=case.goal[:2],
                expanded_xy=result.stats.get("_expanded_xy"),
                title=f"{scenario.name} [{case.variant}] — {result.planner}: {result.status}",
                path=out / "path.png", vehicle=case.vehicle)
    written.append(out / "path.png")
    return written
