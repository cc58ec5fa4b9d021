"""TOML scenarios: a terrain, a vehicle, a start and goal, planners, and variants.

The format is the JSON Schema in ``ompl_terrain/schemas/scenario.schema.json`` (the README has
the same as a table). Every error names the file, the key and what is allowed. Paths inside a
scenario are relative to the scenario file, and ``${VAR}`` is expanded from the environment.
"""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jsonschema

from ompl_terrain.errors import OmplTerrainError, ScenarioError
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams


def bundled_dir() -> Path:
    """Where the bundled scenarios are: ``$OMPL_TERRAIN_SCENARIOS``, else the repository's
    ``scenarios/`` beside the package (source checkouts and editable installs), else
    ``./scenarios``."""
    env = os.environ.get("OMPL_TERRAIN_SCENARIOS")
    if env:
        return Path(env)
    beside = Path(__file__).resolve().parent.parent / "scenarios"
    return beside if beside.is_dir() else Path.cwd() / "scenarios"

DEFAULT_PLANNERS = ("hybrid_astar", "rrt", "kpiece", "est")
SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "scenario.schema.json"
"""The JSON Schema every scenario file is validated against."""


def _schema() -> dict[str, Any]:
    return json.loads(SCHEMA_PATH.read_text())


@dataclass(frozen=True)
class PlannerSpec:
    """One planner of a scenario: registry name, parameters and time limit (s)."""

    name: str
    params: dict[str, Any]
    time_limit_s: float


@dataclass(frozen=True)
class Case:
    """One variant of a scenario, ready to build a problem from."""

    variant: str
    vehicle: VehicleParams
    start: tuple[float, float, float]
    """Local metres and radians."""
    goal: tuple[float, float, float | None]
    goal_tolerance_m: float
    goal_yaw_tolerance_rad: float | None
    planners: tuple[PlannerSpec, ...]


@dataclass
class Scenario:
    """A parsed, validated scenario file. Build the terrain once with :meth:`terrain`."""

    name: str
    description: str
    source: Path
    raw: dict[str, Any]
    runs: int
    seed: int
    _terrain: TerrainMap | None = field(default=None, repr=False)

    # --- terrain ----------------------------------------------------------------------
    def terrain(self) -> TerrainMap:
        """The scenario's map (built on first call, then kept)."""
        if self._terrain is None:
            self._terrain = _build_terrain(self.raw["terrain"], self.source,
                                           self.raw.get("frame", "local"))
        return self._terrain

    # --- cases ------------------------------------------------------------------------
    def variant_names(self) -> list[str]:
        """Names of the scenario's variants (``["default"]`` when it has none)."""
        return [v["name"] for v in self.raw.get("variants", [])] or ["default"]

    def cases(self, planners: list[str] | None = None,
              time_limit_s: float | None = None) -> list[Case]:
        """One :class:`Case` per variant, optionally restricting planners / overriding time."""
        variants = self.raw.get("variants") or [{"name": "default"}]
        return [self._case(v, planners, time_limit_s) for v in variants]

    def case(self, variant: str | None = None, planners: list[str] | None = None,
             time_limit_s: float | None = None) -> Case:
        """The case of one variant (the first when ``variant`` is None)."""
        cases = self.cases(planners, time_limit_s)
        if variant is None:
            return cases[0]
        for c in cases:
            if c.variant == variant:
                return c
        raise ScenarioError(f"{self.source}: no variant {variant!r}; "
                            f"available: {', '.join(self.variant_names())}")

    def _case(self, variant: dict[str, Any], planners: list[str] | None,
              time_limit_s: float | None) -> Case:
        where = f"{self.source}: variants[{variant['name']}]" if variant["name"] != "default" \
            else str(self.source)
        vehicle_cfg = {**self.raw.get("vehicle", {}), **variant.get("vehicle", {})}
        try:
            vehicle = VehicleParams().replace(**vehicle_cfg)
        except OmplTerrainError as exc:
            raise ScenarioError(f"{where}: {exc}") from exc
        start_cfg = {**self.raw["start"], **variant.get("start", {})}
        goal_cfg = {**self.raw["goal"], **variant.get("goal", {})}
        unknown = sorted(set(goal_cfg) - {"x", "y", "tolerance_m", "yaw_deg",
                                          "yaw_tolerance_deg"})
        if unknown:
            raise ScenarioError(f"{where}: unknown goal key(s) {unknown}; allowed: x, y, "
                                "tolerance_m, yaw_deg, yaw_tolerance_deg")
        terrain = self.terrain()
        to_local = (lambda x, y: terrain.world_to_local(x, y)) \
            if self.raw.get("frame", "local") == "crs" else (lambda x, y: (x, y))
        sx, sy = to_local(float(start_cfg["x"]), float(start_cfg["y"]))
        gx, gy = to_local(float(goal_cfg["x"]), float(goal_cfg["y"]))
        goal_yaw = math.radians(goal_cfg["yaw_deg"]) if "yaw_deg" in goal_cfg else None
        yaw_tol = math.radians(goal_cfg["yaw_tolerance_deg"]) \
            if "yaw_tolerance_deg" in goal_cfg else None
        if yaw_tol is not None and goal_yaw is None:
            raise ScenarioError(f"{where}: goal.yaw_tolerance_deg needs goal.yaw_deg")
        planning = self.raw.get("planning", {})
        names = planners or planning.get("planners", list(DEFAULT_PLANNERS))
        limit = time_limit_s or planning.get("time_limit_s", 10.0)
        tables = copy.deepcopy(self.raw.get("planners", {}))
        for pname, over in variant.get("planners", {}).items():
            tables.setdefault(pname, {}).update(over)
        specs = []
        for pname in names:
            params = dict(tables.get(pname, {}))
            own_limit = params.pop("time_limit_s", None)
            if own_limit is not None and (not isinstance(own_limit, (int, float))
                                          or own_limit <= 0):
                raise ScenarioError(f"{where}: planners.{pname}.time_limit_s must be a number "
                                    f"> 0, got {own_limit!r}")
            specs.append(PlannerSpec(pname, params,
                                     float(time_limit_s or own_limit or limit)))
        return Case(variant["name"], vehicle,
                    (sx, sy, math.radians(start_cfg.get("yaw_deg", 0.0))),
                    (gx, gy, goal_yaw), float(goal_cfg.get("tolerance_m", 2.0)), yaw_tol,
                    tuple(specs))

    def problem(self, case: Case | None = None, **problem_options: Any):
        """A :class:`~ompl_terrain.problem.TerrainProblem` for a case (default: the first)."""
        from ompl_terrain.problem import TerrainProblem

        case = case or self.case()
        return TerrainProblem(
            self.terrain(), case.vehicle, case.start,
            case.goal[:2] if case.goal[2] is None else case.goal,
            goal_tolerance_m=case.goal_tolerance_m,
            goal_heading_tolerance_rad=case.goal_yaw_tolerance_rad, **problem_options)


def _expand(path_text: str, base: Path) -> Path:
    p = Path(os.path.expandvars(path_text)).expanduser()
    return p if p.is_absolute() else (base.parent / p)


def _build_terrain(cfg: dict[str, Any], source: Path, frame: str) -> TerrainMap:
    sources = [k for k in ("synthetic", "dtm", "points") if k in cfg]
    if len(sources) != 1:
        raise ScenarioError(f"{source}: terrain needs exactly one of synthetic, dtm, points; "
                            f"got {sources or 'none'}")
    common = {k: cfg[k] for k in ("obstacle_tolerance_m", "min_obstacle_area_m2",
                                  "inflation_radius_m") if k in cfg}
    try:
        if "synthetic" in cfg:
            from ompl_terrain.terrain import synthetic

            extra = set(cfg) - {"synthetic", "params"}
            if extra:
                raise ScenarioError(f"{source}: terrain keys {sorted(extra)} do not apply to a "
                                    "synthetic terrain (put generator options in "
                                    "terrain.params)")
            return synthetic.generate(cfg["synthetic"], **cfg.get("params", {}))
        if "params" in cfg:
            raise ScenarioError(f"{source}: terrain.params only applies to synthetic terrains")
        crop = cfg.get("crop")
        if "dtm" in cfg:
            from ompl_terrain.terrain.raster import load_geotiff

            if crop is not None and frame != "crs":
                raise ScenarioError(f"{source}: terrain.crop on a raster needs frame = \"crs\"")
            dsm = _expand(cfg["dsm"], source) if "dsm" in cfg else None
            return load_geotiff(_expand(cfg["dtm"], source), dsm,
                                resample_dsm=cfg.get("resample_dsm", False),
                                window=tuple(crop) if crop else None,
                                obstacle_tolerance_m=common.get("obstacle_tolerance_m", 0.5),
                                min_obstacle_area_m2=common.get("min_obstacle_area_m2", 0.0),
                                inflation_radius_m=common.get("inflation_radius_m", 0.0))
        from ompl_terrain.terrain.points import load_points

        if "dsm" in cfg or "resample_dsm" in cfg or crop is not None:
            raise ScenarioError(f"{source}: terrain.dsm, resample_dsm and crop apply to raster "
                                "sources only")
        return load_points(_expand(cfg["points"], source),
                           resolution_m=cfg.get("resolution_m", 1.0), **common)
    except ScenarioError:
        raise
    except OmplTerrainError as exc:
        raise ScenarioError(f"{source}: terrain: {exc}") from exc
    except TypeError as exc:
        raise ScenarioError(f"{source}: terrain.params: {exc}") from exc


def _format_schema_error(source: Path, err: jsonschema.ValidationError) -> str:
    key = ".".join(str(p) for p in err.absolute_path) or "(top level)"
    if err.validator == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        extra = sorted(set(err.instance) - set(allowed)) if isinstance(err.instance, dict) \
            else []
        return (f"{source}: unknown key(s) {extra} in {key}; allowed: {', '.join(allowed)}")
    if err.validator == "required":
        return f"{source}: {key}: {err.message}"
    if err.validator == "enum":
        return f"{source}: {key} = {err.instance!r} is not allowed; allowed: " \
               f"{', '.join(map(repr, err.validator_value))}"
    return f"{source}: {key} = {err.instance!r}: {err.message}"


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file (a path, or the name of a bundled scenario)."""
    p = Path(path)
    if not p.exists() and not p.suffix:
        bundled = bundled_dir() / f"{p.name}.toml"
        if bundled.exists():
            p = bundled
    if not p.is_file():
        names = ", ".join(bundled_scenarios()) or "none"
        raise ScenarioError(f"{path}: no such scenario file (bundled scenarios: {names})")
    try:
        raw = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read: {exc}") from exc
    validator = jsonschema.Draft202012Validator(_schema())
    errors = sorted(validator.iter_errors(raw), key=lambda e: list(e.absolute_path))
    if errors:
        raise ScenarioError(_format_schema_error(p, errors[0]))
    planning = raw.get("planning", {})
    scenario = Scenario(raw["name"], raw.get("description", ""), p.resolve(), raw,
                        int(planning.get("runs", 1)), int(planning.get("seed", 1)))
    # Vehicle fields and variants are checked now, not at planning time.
    try:
        VehicleParams().replace(**raw.get("vehicle", {}))
    except OmplTerrainError as exc:
        raise ScenarioError(f"{p}: vehicle: {exc}") from exc
    names = [v["name"] for v in raw.get("variants", [])]
    if len(set(names)) != len(names):
        raise ScenarioError(f"{p}: variants: duplicate names in {names}")
    return scenario


def bundled_scenarios() -> dict[str, str]:
    """Bundled scenario names with their one-line descriptions."""
    out = {}
    for f in sorted(bundled_dir().glob("*.toml")):
        try:
            raw = tomllib.loads(f.read_text())
        except (tomllib.TOMLDecodeError, OSError):
            continue
        if "terrain" in raw:
            out[f.stem] = raw.get("description", "")
    return out
