"""Benchmark campaigns: scenarios × variants × planners × runs, as a list of plain run specs.

A :class:`Campaign` is what the user asks for (scenario names or files, planners, runs, time
limit, memory limit, base seed); :meth:`Campaign.build` loads and validates every scenario and
planner and expands it into a :class:`CampaignPlan`: one :class:`RunSpec` per run, each
carrying only plain data (the scenario's file text and path, the variant, the planner, its
parameters, the seed and the limits), so a run can be shipped to any process or Dask worker
and rebuilt there.

Run ``k`` (0-based) of a scenario uses seed ``base + k`` for every planner and variant, where
``base`` is the campaign's ``seed`` or else the scenario's ``planning.seed``. The campaign's
*fingerprint* (a SHA-256 over every run's identity: scenario name and file contents, variant,
planner, parameters, seed, limits) is stored in the output folder, so ``--resume`` can tell
the same campaign from a different one.

A campaign file is TOML with a ``[campaign]`` table (and no ``[terrain]`` table, so it is
never mistaken for a scenario)::

    [campaign]
    name = "paper"
    description = "..."
    scenarios = ["quarry-floor-to-rim", "two-pits-passage"]   # bundled names or paths
    planners = ["hybrid_astar", "rrt", "kpiece", "est"]      # default: each scenario's own
    runs = 3                                                 # default: each scenario's own
    time_limit_s = 30.0                # the same for every planner (default: the scenario's)
    memory_limit_mb = 4096             # per run, above the worker's size at the run's start
    seed = 1                           # base seed (default: each scenario's planning.seed)
    variants = ["paper-torque"]        # default: every variant
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ompl_terrain.errors import OmplTerrainError

#: Default memory limit of one run (MB above the worker process's size when the run starts).
DEFAULT_MEMORY_LIMIT_MB = 4096.0
#: Keys allowed in a campaign file's ``[campaign]`` table.
CAMPAIGN_KEYS = ("name", "description", "scenarios", "planners", "runs", "time_limit_s",
                 "memory_limit_mb", "seed", "variants", "smooth")
_MAX_SEED = 2**32 - 2


class BenchError(OmplTerrainError):
    """Bad campaign input: unknown scenario or planner, zero runs, an output folder holding a
    different campaign, an unreachable scheduler ... (the CLI exits with code 2)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign, as plain data (picklable, JSON-able)."""

    scenario: str
    """Scenario name (its ``name`` key)."""
    scenario_path: str
    """Absolute path of the scenario file (relative paths inside it resolve against it)."""
    scenario_text: str
    """The scenario file's contents, as read when the campaign was built."""
    variant: str
    planner: str
    run_index: int
    seed: int
    time_limit_s: float
    planner_params: dict[str, Any] = field(default_factory=dict)
    memory_limit_mb: float | None = DEFAULT_MEMORY_LIMIT_MB
    smooth: bool = True
    """Build the path's trajectory and check it closed loop (``plan(..., smooth=...)``)."""

    @property
    def run_id(self) -> str:
        """``scenario/variant/planner/run_index``: the run's key in the results store."""
        return f"{self.scenario}/{self.variant}/{self.planner}/{self.run_index}"

    @property
    def experiment(self) -> str:
        """``scenario`` or ``scenario/variant``: the OMPL experiment the run belongs to."""
        return experiment_name(self.scenario, self.variant)

    @property
    def scenario_sha256(self) -> str:
        return hashlib.sha256(self.scenario_text.encode()).hexdigest()

    def identity(self) -> dict[str, Any]:
        """What makes two runs the same run (the file's path is left out: moving a folder
        does not change a campaign)."""
        return {"run_id": self.run_id, "scenario_sha256": self.scenario_sha256,
                "seed": self.seed, "time_limit_s": self.time_limit_s,
                "planner_params": self.planner_params, "memory_limit_mb": self.memory_limit_mb,
                "smooth": self.smooth}

    def to_task(self) -> dict[str, Any]:
        """The plain dict a worker receives (see :func:`ompl_terrain.bench.worker.run_task`)."""
        out = asdict(self)
        out["run_id"] = self.run_id
        return out

    @classmethod
    def from_task(cls, task: dict[str, Any]) -> RunSpec:
        names = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in task.items() if k in names})


def plural(n: int, word: str) -> str:
    """``1 run``, ``2 runs``."""
    return f"{n} {word}{'s' * (n != 1)}"


def experiment_name(scenario: str, variant: str) -> str:
    """The OMPL experiment name of a scenario variant (one token: OMPL's log parser reads the
    experiment name as the last word of its line)."""
    name = scenario if variant == "default" else f"{scenario}/{variant}"
    return "_".join(name.split())


@dataclass
class CampaignPlan:
    """A validated campaign: its runs in order, a JSON definition and a fingerprint."""

    name: str
    specs: list[RunSpec]
    definition: dict[str, Any]
    fingerprint: str

    @property
    def total(self) -> int:
        return len(self.specs)

    def describe(self) -> str:
        """``3 scenarios, 5 variants, 4 planners, 3 runs: 60 runs``."""
        d = self.definition
        n_var = sum(len(s["variants"]) for s in d["scenarios"])
        runs = sorted({s["runs"] for s in d["scenarios"]})
        run_text = "/".join(str(r) for r in runs)
        return (f"{len(d['scenarios'])} scenario{'s' * (len(d['scenarios']) != 1)}, "
                f"{n_var} variant{'s' * (n_var != 1)}, {len(d['planners'])} planner"
                f"{'s' * (len(d['planners']) != 1)}, {run_text} run{'s' * (runs != [1])} each: "
                f"{plural(self.total, 'run')}")


@dataclass
class Campaign:
    """What to benchmark. ``None`` fields take each scenario's own value."""

    scenarios: list[str]
    """Bundled scenario names or scenario file paths."""
    planners: list[str] | None = None
    runs: int | None = None
    time_limit_s: float | None = None
    memory_limit_mb: float | None = DEFAULT_MEMORY_LIMIT_MB
    """Per-run memory limit (MB); None or 0 for no limit."""
    seed: int | None = None
    variants: list[str] | None = None
    name: str | None = None
    description: str = ""
    source: Path | None = None
    smooth: bool | None = None
    """Build and check each path's trajectory (None: yes, as ``plan()`` does)."""
    """The campaign file this came from (None when built from arguments)."""

    # --- campaign files ---------------------------------------------------------------
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Campaign:
        """Read a campaign file (a path, or a bundled name such as ``campaign-paper``)."""
        p = resolve_campaign_path(path)
        if p is None:
            raise BenchError(f"{path}: not a campaign file (a TOML file with a [campaign] "
                             "table)")
        try:
            raw = tomllib.loads(p.read_text())
        except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError) as exc:
            raise BenchError(f"{p}: cannot read the campaign: {exc}") from exc
        extra = sorted(set(raw) - {"campaign"})
        if extra:
            raise BenchError(f"{p}: unknown top-level key(s) {extra}; a campaign file has only "
                             "a [campaign] table")
        cfg = raw["campaign"]
        if not isinstance(cfg, dict):
            raise BenchError(f"{p}: campaign must be a table")
        unknown = sorted(set(cfg) - set(CAMPAIGN_KEYS))
        if unknown:
            raise BenchError(f"{p}: unknown key(s) {unknown} in campaign; allowed: "
                             f"{', '.join(CAMPAIGN_KEYS)}")
        scen = cfg.get("scenarios")
        if not isinstance(scen, list) or not scen or not all(isinstance(s, str) for s in scen):
            raise BenchError(f"{p}: campaign.scenarios must be a non-empty list of scenario "
                             "names or paths")
        resolved = []
        for s in scen:  # paths relative to the campaign file, names beside it or bundled
            rel = p.parent / s
            beside = p.parent / f"{s}.toml"
            if (Path(s).suffix or "/" in s) and rel.exists():
                resolved.append(str(rel))
            elif not Path(s).suffix and beside.is_file() and beside.resolve() != p.resolve():
                resolved.append(str(beside))
            else:
                resolved.append(s)

        def strings(key: str) -> list[str] | None:
            v = cfg.get(key)
            if v is None:
                return None
            if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
                raise BenchError(f"{p}: campaign.{key} must be a non-empty list of strings")
            return list(v)

        def number(key: str, kind: type) -> Any:
            v = cfg.get(key)
            if v is None:
                return None
            if isinstance(v, bool) or not isinstance(v, (int, float) if kind is float else int):
                what = "a number" if kind is float else "an integer"
                raise BenchError(f"{p}: campaign.{key} must be {what}, got {v!r}")
            return kind(v)

        name = cfg.get("name", p.stem)
        if not isinstance(name, str) or not name.strip():
            raise BenchError(f"{p}: campaign.name must be a non-empty string")
        smooth = cfg.get("smooth")
        if smooth is not None and not isinstance(smooth, bool):
            raise BenchError(f"{p}: campaign.smooth must be true or false, got {smooth!r}")
        return cls(scenarios=resolved, planners=strings("planners"), runs=number("runs", int),
                   time_limit_s=number("time_limit_s", float),
                   memory_limit_mb=number("memory_limit_mb", float)
                   if "memory_limit_mb" in cfg else DEFAULT_MEMORY_LIMIT_MB,
                   seed=number("seed", int), variants=strings("variants"), name=name,
                   description=str(cfg.get("description", "")), source=p.resolve(),
                   smooth=smooth)

    def with_overrides(self, **overrides: Any) -> Campaign:
        """A copy with the given fields replaced where the value is not None."""
        data = {k: getattr(self, k) for k in self.__dataclass_fields__}
        data.update({k: v for k, v in overrides.items() if v is not None})
        return Campaign(**data)

    # --- expansion --------------------------------------------------------------------
    def build(self) -> CampaignPlan:
        """Load and check every scenario and planner; expand into runs (raises BenchError)."""
        from ompl_terrain.planners.registry import require_available
        from ompl_terrain.scenario.files import load_scenario
        from ompl_terrain.scenario.margin_option import margin_settings

        if not self.scenarios:
            raise BenchError("no scenarios given")
        if self.runs is not None and (isinstance(self.runs, bool) or self.runs < 1):
            raise BenchError(f"runs must be >= 1, got {self.runs}")
        if self.time_limit_s is not None and not (math.isfinite(self.time_limit_s)
                                                  and 0 < self.time_limit_s <= 1.0e8):
            raise BenchError(f"time limit must be in (0, 1e8] s (OMPL's clock overflows "
                             f"beyond), got {self.time_limit_s}")
        mem = self.memory_limit_mb
        if mem is not None and not (mem >= 0 and math.isfinite(mem)):
            raise BenchError(f"memory limit must be >= 0 MB (0: none), got {mem}")
        mem = float(mem) if mem else None
        if self.seed is not None and not 0 <= self.seed <= _MAX_SEED:
            raise BenchError(f"seed must be in [0, {_MAX_SEED}], got {self.seed}")
        planners = None
        if self.planners is not None:
            planners = [p.strip().lower() for p in self.planners if p.strip()]
            if not planners:
                raise BenchError("no planners given")
            dup = sorted({p for p in planners if planners.count(p) > 1})
            if dup:
                raise BenchError(f"planner(s) listed twice: {', '.join(dup)}")
        try:
            for p in planners or []:
                require_available(p)
        except OmplTerrainError as exc:
            raise BenchError(str(exc)) from exc

        specs: list[RunSpec] = []
        scen_defs = []
        names_seen: dict[str, str] = {}
        wanted_variants = set(self.variants or [])
        found_variants: set[str] = set()
        for arg in self.scenarios:
            try:
                scenario = load_scenario(arg)
                text = scenario.source.read_text()
            except OmplTerrainError as exc:
                raise BenchError(str(exc)) from exc
            except OSError as exc:
                raise BenchError(f"{arg}: cannot read: {exc}") from exc
            if scenario.name in names_seen:
                other = names_seen[scenario.name]
                what = "listed twice" if other == str(scenario.source) else \
                    f"also the name of {other}"
                raise BenchError(f"scenario {scenario.name!r} ({scenario.source}) is {what}")
            names_seen[scenario.name] = str(scenario.source)
            try:
                cases = scenario.cases(planners, self.time_limit_s)
                for case in cases:
                    for spec in case.planners:
                        require_available(spec.name)
            except OmplTerrainError as exc:
                raise BenchError(f"{scenario.source}: {exc}" if str(scenario.source)
                                 not in str(exc) else str(exc)) from exc
            if wanted_variants:
                found_variants |= {c.variant for c in cases} & wanted_variants
                cases = [c for c in cases if c.variant in wanted_variants]
                if not cases:
                    continue
            runs = self.runs if self.runs is not None else scenario.runs
            base = self.seed if self.seed is not None else scenario.seed
            if base + runs - 1 > _MAX_SEED:
                raise BenchError(f"{scenario.name}: seeds {base}..{base + runs - 1} exceed "
                                 f"{_MAX_SEED}")
            variants = []
            for case in cases:
                variants.append({"name": case.variant,
                                 "planners": {p.name: {"time_limit_s": p.time_limit_s,
                                                       "params": p.params,
                                                       "planning_margin": margin_settings(
                                                           p.planning_margin)}
                                              for p in case.planners}})
                for spec in case.planners:
                    for k in range(runs):
                        specs.append(RunSpec(
                            scenario=scenario.name, scenario_path=str(scenario.source),
                            scenario_text=text, variant=case.variant, planner=spec.name,
                            run_index=k, seed=base + k, time_limit_s=float(spec.time_limit_s),
                            planner_params=_plain(spec.params), memory_limit_mb=mem,
                            smooth=self.smooth is not False))
            scen_defs.append({"name": scenario.name, "path": str(scenario.source),
                              "sha256": hashlib.sha256(text.encode()).hexdigest(),
                              "runs": runs, "seed": base, "variants": variants})
        missing = sorted(wanted_variants - found_variants)
        if missing:
            raise BenchError(f"no scenario has variant(s) {', '.join(missing)}")
        if not specs:
            raise BenchError("the campaign has no runs")
        planner_names: list[str] = []
        for s in specs:
            if s.planner not in planner_names:
                planner_names.append(s.planner)
        name = self.name or (scen_defs[0]["name"] if len(scen_defs) == 1
                             else f"{scen_defs[0]['name']}+{len(scen_defs) - 1}")
        definition = {"name": name, "description": self.description,
                      "source": str(self.source) if self.source else None,
                      "scenarios": scen_defs, "planners": planner_names,
                      "time_limit_s": self.time_limit_s, "memory_limit_mb": mem,
                      "smooth": self.smooth is not False, "total_runs": len(specs)}
        fingerprint = hashlib.sha256(json.dumps([s.identity() for s in specs],
                                                sort_keys=True).encode()).hexdigest()
        return CampaignPlan(name, specs, definition, fingerprint)


def _plain(value: Any) -> Any:
    """A JSON round trip: plain dicts/lists/numbers only (TOML values already are)."""
    return json.loads(json.dumps(value))


def resolve_campaign_path(arg: str | os.PathLike[str]) -> Path | None:
    """The campaign file ``arg`` names (a path, or a bundled name), or None when it is not a
    campaign file (e.g. a scenario)."""
    from ompl_terrain.scenario.files import bundled_file

    p = Path(arg)
    candidates: list[Path] = [p]
    if not p.suffix and (bundled := bundled_file(str(arg))) is not None:
        candidates.append(Path(str(bundled)))
    for c in candidates:
        if not c.is_file():
            continue
        try:
            raw = tomllib.loads(c.read_text())
        except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
            return None
        return c if "campaign" in raw and "terrain" not in raw else None
    return None


def diff_definitions(old: dict[str, Any], new: dict[str, Any]) -> str:
    """A short phrase naming the first difference between two campaign definitions."""
    def names(d: dict) -> list[str]:
        return [s["name"] for s in d.get("scenarios", [])]

    if names(old) != names(new):
        return (f"its scenarios are {', '.join(names(old)) or 'none'}; this campaign's are "
                f"{', '.join(names(new))}")
    for so, sn in zip(old["scenarios"], new["scenarios"], strict=True):
        if so.get("sha256") != sn.get("sha256"):
            return f"scenario {sn['name']} changed since ({sn['path']} has other contents)"
        vo = [v["name"] for v in so["variants"]]
        vn = [v["name"] for v in sn["variants"]]
        if vo != vn:
            return f"its variants of {sn['name']} are {', '.join(vo)}; this campaign's are " \
                   f"{', '.join(vn)}"
        if so["runs"] != sn["runs"]:
            return f"it has {so['runs']} runs per planner of {sn['name']}; this campaign " \
                   f"{sn['runs']}"
        if so["seed"] != sn["seed"]:
            return f"its base seed of {sn['name']} is {so['seed']}; this campaign's " \
                   f"{sn['seed']}"
    if old.get("planners") != new.get("planners"):
        return (f"its planners are {', '.join(old.get('planners', []))}; this campaign's are "
                f"{', '.join(new['planners'])}")
    if old.get("memory_limit_mb") != new.get("memory_limit_mb"):
        return f"its memory limit is {old.get('memory_limit_mb')} MB; this campaign's " \
               f"{new.get('memory_limit_mb')} MB"
    if old.get("smooth", True) != new.get("smooth", True):
        return (f"its runs {'build' if old.get('smooth', True) else 'skip'} trajectories; "
                f"this campaign's {'build' if new.get('smooth', True) else 'skip'} them "
                f"(--no-smooth)")
    for so, sn in zip(old["scenarios"], new["scenarios"], strict=True):
        for vo, vn in zip(so["variants"], sn["variants"], strict=True):
            for planner, po in vo["planners"].items():
                pn = vn["planners"].get(planner, {})
                if po.get("time_limit_s") != pn.get("time_limit_s"):
                    return (f"its time limit of {planner} on {sn['name']} is "
                            f"{po.get('time_limit_s')} s; this campaign's "
                            f"{pn.get('time_limit_s')} s")
                if po.get("params") != pn.get("params"):
                    return f"its parameters of {planner} on {sn['name']} differ"
    return "its runs differ"
