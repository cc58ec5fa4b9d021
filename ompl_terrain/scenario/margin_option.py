"""The planning margin as a per-planner option of a scenario file (``[planners.NAME]``).

Off by default for every planner, so that ``compare`` and ``bench`` compare planners under the
same limits. A planner table turns it on with ``planning_margin = true`` (the defaults of
:class:`~ompl_terrain.vehicle.planning_margin.PlanningMargin`) or a table
``planning_margin = {clearance_m = 0.1, step_share = 0.75}``; ``false`` keeps it off (a
variant can turn off what the file's table turned on).
"""

from __future__ import annotations

from typing import Any

from ompl_terrain.errors import OmplTerrainError, ScenarioError
from ompl_terrain.vehicle.planning_margin import PlanningMargin

KEY = "planning_margin"
"""The planner-table key (not an OMPL parameter: it changes the vehicle planned with)."""
FIELDS = ("clearance_m", "step_share")


def margin_from_table(value: Any, where: str, planner: str) -> PlanningMargin | None:
    """The :class:`PlanningMargin` of a planner table's ``planning_margin`` value (None: off).

    ``where`` names the file (and variant) in the error of a bad value."""
    key = f"{where}: planners.{planner}.{KEY}"
    if value is None or value is False:
        return None
    if value is True:
        return PlanningMargin()
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be true, false or a table of {', '.join(FIELDS)}; "
                            f"got {value!r}")
    unknown = sorted(set(value) - set(FIELDS))
    if unknown:
        raise ScenarioError(f"{key}: unknown key(s) {unknown}; allowed: {', '.join(FIELDS)}")
    try:
        return PlanningMargin(**value)
    except OmplTerrainError as exc:
        raise ScenarioError(f"{key}: {exc}") from exc


def margin_settings(margin: PlanningMargin | None) -> dict[str, float] | None:
    """A margin as the settings outputs name (None when off)."""
    if margin is None:
        return None
    return {"clearance_m": float(margin.clearance_m), "step_share": float(margin.step_share)}


def margin_text(settings: dict[str, float] | None) -> str:
    """A margin's settings (:func:`margin_settings`) in a table cell: ``off`` or
    ``0.1 m/0.75`` (clearance, step share)."""
    if settings is None:
        return "off"
    return f"{settings['clearance_m']:g} m/{settings['step_share']:g}"
