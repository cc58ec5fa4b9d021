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
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jsonschema

from ompl_terrain.errors import OmplTerrainError, ProblemError, ScenarioError
from ompl_terrain.ompl_glue.limits import MAX_SEED, MAX_TIME_LIMIT_S
from ompl_terrain.scenario.margin_option import KEY as MARGIN_KEY
from ompl_terrain.scenario.margin_option import margin_from_table
from ompl_terrain.terrain.budget import CellBudgetError
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.planning_margin import PlanningMargin

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.scenario.compare import Comparison, RunProgressFn

SCENARIOS_ENV = "OMPL_TERRAIN_SCENARIOS"
"""The environment variable naming a folder of scenario files that replaces the bundled ones."""


def bundled_dir() -> Traversable:
    """Where the bundled scenarios are: the folder ``$OMPL_TERRAIN_SCENARIOS`` names, else the
    package's own ``ompl_terrain/scenarios/`` (read through :mod:`importlib.resources`, so
    that it works from a wheel, a zip or an editable install)."""
    env = os.environ.get(SCENARIOS_ENV)
    if env:
        folder = Path(os.path.expanduser(env))
        if not folder.is_dir():
            raise ScenarioError(f"${SCENARIOS_ENV} = {env!r}: no such folder (it names the "
                                f"folder of scenario files to use instead of the bundled ones; "
                                f"unset it to use those)")
        return folder
    return resources.files("ompl_terrain") / "scenarios"


def bundled_file(name: str) -> Traversable | None:
    """The bundled scenario or campaign file ``name`` (``smoke``, ``examples/slovenia-hill-climb``;
    with or without ``.toml``), else None."""
    path = Path(name)
    if not path.name or path.is_absolute() or ".." in path.parts:
        return None
    parts = [part for part in path.with_suffix(".toml").parts if part != "."]
    f = bundled_dir().joinpath(*parts)
    return f if f.is_file() else None


DEFAULT_PLANNERS = ("hybrid_astar", "rrt", "kpiece", "est")
SCHEMA_PATH = Path(__file__).resolve().parent.parent / "schemas" / "scenario.schema.json"
"""The JSON Schema every scenario file is validated against."""


def _schema() -> dict[str, Any]:
    return json.loads(SCHEMA_PATH.read_text())


@dataclass(frozen=True)
class PlannerSpec:
    """One planner of a scenario: registry name, parameters and time limit (s)."""

    name: str
    params: dict[str, Any]
    time_limit_s: float
    planning_margin: PlanningMargin | None = None
    """The margin this planner plans with (off by default; :mod:`.margin_option`)."""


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
    def dtm_path(self) -> Path | None:
        """The ``terrain.dtm`` raster or mosaic (variables expanded), None without one."""
        cfg = self.raw.get("terrain", {})
        return _expand(cfg["dtm"], self.source, "terrain.dtm") if "dtm" in cfg else None

    def terrain(self) -> TerrainMap:
        """The scenario's map (built on first call, then kept)."""
        if self._terrain is None:
            near = tuple((float(self.raw[k]["x"]), float(self.raw[k]["y"]))
                         for k in ("start", "goal") if k in self.raw)
            terrain = _build_terrain(self.raw["terrain"], self.source,
                                     self.raw.get("frame", "local"), near)
            if "surfaces" in self.raw:
                terrain = _apply_surfaces(terrain, self.raw["surfaces"], self.raw["terrain"],
                                          self.source)
            self._terrain = terrain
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
        if self.raw.get("frame", "local") == "crs":  # off the map: say so in the user's terms
            for label, cfg, (lx, ly) in (("start", start_cfg, (sx, sy)),
                                         ("goal", goal_cfg, (gx, gy))):
                if not terrain.inside(lx, ly):
                    x0, y0 = terrain.origin_x_m, terrain.origin_y_m
                    raise ScenarioError(
                        f"{where}: {label} ({float(cfg['x']):.2f}, {float(cfg['y']):.2f}) is "
                        f"off the map (map coordinates, frame = crs: the map spans x "
                        f"[{x0:.2f}, {x0 + terrain.width_m:.2f}), y [{y0:.2f}, "
                        f"{y0 + terrain.height_m:.2f}))")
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
            margin = margin_from_table(params.pop(MARGIN_KEY, None), where, pname)
            if own_limit is not None and (not isinstance(own_limit, (int, float))
                                          or not 0 < own_limit <= MAX_TIME_LIMIT_S):
                raise ScenarioError(f"{where}: planners.{pname}.time_limit_s must be a number "
                                    f"in (0, {MAX_TIME_LIMIT_S:g}] s, got {own_limit!r}")
            specs.append(PlannerSpec(pname, params,
                                     float(time_limit_s or own_limit or limit), margin))
        return Case(variant["name"], vehicle,
                    (sx, sy, math.radians(start_cfg.get("yaw_deg", 0.0))),
                    (gx, gy, goal_yaw), float(goal_cfg.get("tolerance_m", 2.0)), yaw_tol,
                    tuple(specs))

    def problem(self, case: Case | None = None, **problem_options: Any):
        """A :class:`~ompl_terrain.ompl_glue.problem.TerrainProblem` for a case (default: the
        first)."""
        from ompl_terrain.ompl_glue.problem import TerrainProblem

        case = case or self.case()
        try:
            return TerrainProblem(
                self.terrain(), case.vehicle, case.start,
                case.goal[:2] if case.goal[2] is None else case.goal,
                goal_tolerance_m=case.goal_tolerance_m,
                goal_heading_tolerance_rad=case.goal_yaw_tolerance_rad, **problem_options)
        except ProblemError as exc:  # start/goal off the map or on an obstacle, ...
            raise ScenarioError(f"{self._where(case.variant)}: {exc}{self._in_crs(case)}") \
                from exc

    def plan(self, planner: str = "hybrid_astar", *, variant: str | None = None,
             seed: int | None = None, time_limit_s: float | None = None,
             smooth: bool = True):
        """Plan one case (default: the first variant) with one planner -> ``PlanResult``.

        The planner's parameters and time limit come from the scenario unless overridden;
        ``smooth`` as in :func:`ompl_terrain.run.plan.plan`.
        """
        from ompl_terrain.scenario.compare import plan_case

        return plan_case(self, self.case(variant), planner, seed=seed,
                         time_limit_s=time_limit_s, smooth=smooth)

    def compare(self, *, planners: list[str] | None = None, runs: int | None = None,
                time_limit_s: float | None = None, variants: list[str] | None = None,
                smooth: bool = True, progress: RunProgressFn | None = None) -> Comparison:
        """Every planner on every variant, ``runs`` seeded runs each -> ``Comparison``;
        ``progress(done, total, label)`` is called after each run."""
        from ompl_terrain.scenario.compare import compare

        return compare(self, planners=planners, runs=runs, time_limit_s=time_limit_s,
                       variants=variants, smooth=smooth, progress=progress)

    def _in_crs(self, case: Case) -> str:
        """For a scenario in map coordinates, where its start and goal are in them (errors
        about them speak local metres)."""
        if self.raw.get("frame", "local") != "crs":
            return ""
        t = self.terrain()
        (sx, sy), (gx, gy) = case.start[:2], case.goal[:2]
        return (f" (local metres from the map's south-west corner: in map coordinates the "
                f"start is ({t.origin_x_m + sx:.2f}, {t.origin_y_m + sy:.2f}), the goal "
                f"({t.origin_x_m + gx:.2f}, {t.origin_y_m + gy:.2f}))")

    def _where(self, variant: str) -> str:
        return str(self.source) if variant == "default" and not self.raw.get("variants") \
            else f"{self.source}: variants[{variant}]"

    def planner_tables(self, variant: str | None = None) -> dict[str, dict[str, Any]]:
        """Every ``[planners.NAME]`` table with a variant's overrides (``time_limit_s`` kept)."""
        tables = copy.deepcopy(self.raw.get("planners", {}))
        for v in self.raw.get("variants", []):
            if v["name"] == variant:
                for pname, over in v.get("planners", {}).items():
                    tables.setdefault(pname, {}).update(over)
        return tables

    def check_planner_params(self, case: Case, problem: TerrainProblem) -> None:
        """Apply every ``[planners.NAME]`` table of ``case`` (with its variant's overrides) to
        a throw-away planner allocated for ``problem``, so an unknown or ill-typed parameter is
        a :class:`ScenarioError` naming the file and the table before anything is planned —
        also for tables of planners the run does not use. Unavailable planners are skipped."""
        from ompl_terrain.planners.params import apply_planner_params
        from ompl_terrain.planners.registry import get_planner_info, make_planner

        overridden = {p for v in self.raw.get("variants", []) if v["name"] == case.variant
                      for p in v.get("planners", {})}
        for pname, table in self.planner_tables(case.variant).items():
            params = {k: v for k, v in table.items() if k not in ("time_limit_s", MARGIN_KEY)}
            key = f"planners.{pname}" + (f" (with variants[{case.variant}] overrides)"
                                         if pname in overridden else "")
            try:
                info = get_planner_info(pname)
                if not info.available or not params:
                    continue
                planner = make_planner(info.name, problem.space_information, problem)
                apply_planner_params(planner, params, info.name)
            except OmplTerrainError as exc:
                raise ScenarioError(f"{self.source}: {key}: {exc}") from exc
            except (TypeError, ValueError) as exc:  # a value of the wrong type: find which
                for name, value in params.items():
                    try:
                        apply_planner_params(
                            make_planner(info.name, problem.space_information, problem),
                            {name: value}, info.name)
                    except (TypeError, ValueError):
                        raise ScenarioError(f"{self.source}: {key}: {name} = {value!r} is not "
                                            f"a valid value ({exc})") from exc
                    except OmplTerrainError:
                        pass
                raise ScenarioError(f"{self.source}: {key}: invalid value in {params!r} "
                                    f"({exc})") from exc


def _expand(path_text: str, base: Path, key: str = "") -> Path:
    """A scenario's path with ``${VAR}`` (or ``$VAR``) and ``~`` expanded, relative to the
    scenario's folder; a variable that is not set is an error naming it (and ``key``)."""
    expanded = os.path.expandvars(path_text)
    unset = re.findall(r"\$\{?([A-Za-z_][A-Za-z0-9_]*)\}?", expanded)
    if unset:
        raise ScenarioError(f"{base}: {key or 'path'} = {path_text!r}: environment "
                            f"variable {', '.join(unset)} is not set")
    if not expanded.strip():
        raise ScenarioError(f"{base}: {key or 'path'} is empty; give a file")
    p = Path(expanded).expanduser()
    return p if p.is_absolute() else (base.parent / p)


_TERRAIN_COMMON = ("obstacle_tolerance_m", "min_obstacle_area_m2", "inflation_radius_m")


def _check_terrain(cfg: dict[str, Any], source: Path, frame: str) -> None:
    """The checks of a terrain table that need no loading: one source, keys that apply to
    it, a known generator with known parameters, existing files, an ordered crop window."""
    sources = [k for k in ("synthetic", "dtm", "points") if k in cfg]
    if len(sources) != 1:
        raise ScenarioError(f"{source}: terrain needs exactly one of synthetic, dtm, points; "
                            f"got {sources or 'none'}")
    if "synthetic" in cfg:
        from ompl_terrain.terrain import synthetic

        extra = set(cfg) - {"synthetic", "params"}
        if extra:
            raise ScenarioError(f"{source}: terrain keys {sorted(extra)} do not apply to a "
                                "synthetic terrain (put generator options in terrain.params)")
        try:
            synthetic.lookup(cfg["synthetic"], synthetic.GENERATORS, cfg.get("params", {}))
        except OmplTerrainError as exc:
            key = "terrain.synthetic" if cfg["synthetic"] not in synthetic.GENERATORS \
                else "terrain.params"
            raise ScenarioError(f"{source}: {key}: {exc}") from exc
        return
    if "params" in cfg:
        raise ScenarioError(f"{source}: terrain.params only applies to synthetic terrains")
    if "dtm" in cfg:
        if "resolution_m" in cfg:
            raise ScenarioError(f"{source}: terrain.resolution_m applies to point sources only "
                                "(a raster keeps its own grid)")
        if "crop" in cfg and frame != "crs":
            raise ScenarioError(f"{source}: terrain.crop on a raster needs frame = \"crs\"")
    elif "dsm" in cfg or "resample_dsm" in cfg or "crop" in cfg:
        raise ScenarioError(f"{source}: terrain.dsm, resample_dsm and crop apply to raster "
                            "sources only")
    if "crop" in cfg:
        xmin, ymin, xmax, ymax = cfg["crop"]
        if not (xmin < xmax and ymin < ymax):
            raise ScenarioError(f"{source}: terrain.crop = {cfg['crop']!r} must be "
                                "[xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
    from ompl_terrain.terrain.mosaic import source_exists

    for key in ("dtm", "dsm", "points"):
        if key not in cfg:
            continue
        path = _expand(cfg[key], source, f"terrain.{key}")
        # (a raster may be a mosaic: a directory or a glob of tiles)
        if not (path.is_file() if key == "points" else source_exists(path)):
            raise ScenarioError(f"{source}: terrain.{key}: no such file {path}")


CROP_MARGIN_M = 500.0
"""The margin (m) around the start and goal of the crop a too-large mosaic's error suggests
(at least; a quarter of their distance when that is more)."""


def _suggested_crop(near: tuple[tuple[float, float], ...]) -> str:
    """``terrain.crop = [...]``: the box of ``near`` (map coordinates, m) widened by
    :data:`CROP_MARGIN_M` or a quarter of its diagonal, in whole metres."""
    xs, ys = [p[0] for p in near], [p[1] for p in near]
    margin = max(CROP_MARGIN_M, 0.25 * math.hypot(max(xs) - min(xs), max(ys) - min(ys)))
    box = (math.floor(min(xs) - margin), math.floor(min(ys) - margin),
           math.ceil(max(xs) + margin), math.ceil(max(ys) + margin))
    return f"terrain.crop = [{', '.join(str(v) for v in box)}]"


def _build_terrain(cfg: dict[str, Any], source: Path, frame: str,
                   near: tuple[tuple[float, float], ...] = ()) -> TerrainMap:
    """The scenario's map; ``near`` are the start and goal (map coordinates, frame crs), for
    the crop a map beyond the cell budget's error suggests."""
    _check_terrain(cfg, source, frame)
    common = {k: cfg[k] for k in _TERRAIN_COMMON if k in cfg}
    try:
        if "synthetic" in cfg:
            from ompl_terrain.terrain import synthetic

            return synthetic.generate(cfg["synthetic"], **cfg.get("params", {}))
        crop = cfg.get("crop")
        if "dtm" in cfg:
            from ompl_terrain.terrain.mosaic import is_mosaic_source
            from ompl_terrain.terrain.raster import load_geotiff
            from ompl_terrain.terrain.tile_grids import with_tile_grids

            dsm = _expand(cfg["dsm"], source) if "dsm" in cfg else None
            dtm = _expand(cfg["dtm"], source)
            terrain = load_geotiff(dtm, dsm,
                                   resample_dsm=cfg.get("resample_dsm", False),
                                   window=tuple(crop) if crop else None,
                                   obstacle_tolerance_m=common.get("obstacle_tolerance_m", 0.5),
                                   min_obstacle_area_m2=common.get("min_obstacle_area_m2", 0.0),
                                   inflation_radius_m=common.get("inflation_radius_m", 0.0))
            # (a mosaic's gradient bounds from what `prepare` cached: the same arrays)
            return with_tile_grids(terrain, dtm) if is_mosaic_source(dtm) else terrain
        from ompl_terrain.terrain.points import load_points

        return load_points(_expand(cfg["points"], source),
                           resolution_m=cfg.get("resolution_m", 1.0), **common)
    except ScenarioError:
        raise
    except CellBudgetError as exc:
        hint = f"; e.g. {_suggested_crop(near)} around the start and goal" \
            if near and "crop" not in cfg and frame == "crs" else ""
        raise ScenarioError(f"{source}: terrain: {exc}{hint}") from exc
    except OmplTerrainError as exc:
        raise ScenarioError(f"{source}: terrain: {exc}") from exc
    except TypeError as exc:
        raise ScenarioError(f"{source}: terrain.params: {exc}") from exc


def _apply_surfaces(terrain: TerrainMap, cfg: dict[str, Any], terrain_cfg: dict[str, Any],
                    source: Path) -> TerrainMap:
    """The map with the ``[surfaces]`` table applied: a layer from ``source`` (its open
    water made obstacles) or the map's own layer, and the class overrides."""
    from ompl_terrain.terrain.surfaces import load_surfaces

    try:
        mapping = None
        if "mapping" in cfg:
            mapping = {}
            for code, name in cfg["mapping"].items():
                try:
                    key = int(code)
                except ValueError:
                    raise ScenarioError(f"{source}: surfaces.mapping: key {code!r} is not an "
                                        "integer code") from None
                if key in mapping:
                    raise ScenarioError(f"{source}: surfaces.mapping: code {key} is given "
                                        f"twice ({mapping[key]}, {name})")
                mapping[key] = name
        if "source" in cfg:
            text = cfg["source"]
            where = text if text == "heights" else _expand(text, source, "surfaces.source")
            if text == "heights" and mapping is not None:
                raise ScenarioError(f"{source}: surfaces.mapping applies to a .las/.laz or "
                                    "a .tif source, not to 'heights'")
            if text != "heights" and "low_vegetation_m" in cfg:
                raise ScenarioError(f"{source}: surfaces.low_vegetation_m applies to "
                                    "source = 'heights' only")
            if where != "heights" and not Path(where).is_file():
                raise ScenarioError(f"{source}: surfaces.source: no such file {where}")
            layer, water = load_surfaces(
                where, terrain, mapping=mapping,
                obstacle_tolerance_m=terrain_cfg.get("obstacle_tolerance_m", 0.5),
                low_vegetation_m=cfg.get("low_vegetation_m", 0.1))
            if water.any():
                terrain = TerrainMap(terrain.elevation_m, terrain.obstacle | water,
                                     terrain.valid, terrain.resolution_m, terrain.origin_x_m,
                                     terrain.origin_y_m, terrain.crs, terrain.surface_m,
                                     terrain.name)
        elif terrain.surfaces is not None:
            if mapping is not None or "low_vegetation_m" in cfg:
                raise ScenarioError(f"{source}: surfaces.mapping and low_vegetation_m need a "
                                    "surfaces.source")
            layer = terrain.surfaces
        else:
            raise ScenarioError(f"{source}: surfaces: this terrain has no surface layer of "
                                "its own; give surfaces.source ('heights', a .las/.laz or a "
                                ".tif land-cover file)")
        if "classes" in cfg:
            layer = layer.with_overrides(cfg["classes"])
    except ScenarioError:
        raise
    except OmplTerrainError as exc:
        raise ScenarioError(f"{source}: surfaces: {exc}") from exc
    return terrain.with_surfaces(layer)


def _check_finite(value: Any, source: Path, key: str = "") -> None:
    """TOML allows nan and inf, which slip past the schema's range checks: reject them."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f"{source}: {key or '(top level)'} = {value!r}: must be a finite "
                            "number")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, source, f"{key}.{k}" if key else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(v, source, f"{key}[{i}]")


def _check_planner_names(raw: dict[str, Any], source: Path) -> None:
    """Every planner a scenario names (planning.planners, [planners.NAME] tables, variants'
    planner tables) must be registered (available or not), and every time_limit_s > 0."""
    from ompl_terrain.planners.registry import get_planner_info

    named = [(f"planning.planners[{i}]", n)
             for i, n in enumerate(raw.get("planning", {}).get("planners", []))]
    tables = [(f"planners.{n}", n, t) for n, t in raw.get("planners", {}).items()]
    for v in raw.get("variants", []):
        tables += [(f"variants[{v['name']}].planners.{n}", n, t)
                   for n, t in v.get("planners", {}).items()]
    named += [(key, n) for key, n, _ in tables]
    for key, name in named:
        try:
            get_planner_info(name)
        except OmplTerrainError as exc:
            raise ScenarioError(f"{source}: {key}: {exc}") from exc
    for key, _, table in tables:
        limit = table.get("time_limit_s")
        if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float))
                                  or not 0 < limit <= MAX_TIME_LIMIT_S):
            raise ScenarioError(f"{source}: {key}.time_limit_s must be a number in (0, "
                                f"{MAX_TIME_LIMIT_S:g}] s, got {limit!r}")
    planning = raw.get("planning", {})
    seed, runs = planning.get("seed", 1), planning.get("runs", 1)
    if seed + runs - 1 > MAX_SEED:
        raise ScenarioError(f"{source}: planning.seed = {seed} with planning.runs = {runs}: the "
                            f"last run's seed (seed + runs - 1) must be at most {MAX_SEED}")


def _check_variants(raw: dict[str, Any], source: Path) -> None:
    """Variant names unique; each variant's vehicle and goal valid once merged."""
    names = [v["name"] for v in raw.get("variants", [])]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ScenarioError(f"{source}: variants: duplicate name(s) {dup} in {names}")
    goal_schema = {k: v for k, v in _schema()["properties"]["goal"].items() if k != "required"}
    goal_validator = jsonschema.Draft202012Validator(goal_schema)
    if "yaw_tolerance_deg" in raw["goal"] and "yaw_deg" not in raw["goal"]:
        raise ScenarioError(f"{source}: goal.yaw_tolerance_deg needs goal.yaw_deg")
    _check_goal_heading(source, "goal", raw["goal"])
    for v in raw.get("variants", []):
        where = f"variants[{v['name']}]"
        errors = sorted(goal_validator.iter_errors(v.get("goal", {})),
                        key=lambda e: list(e.absolute_path))
        if errors:
            raise ScenarioError(_format_schema_error(source, errors[0], f"{where}.goal"))
        goal = {**raw["goal"], **v.get("goal", {})}
        if "yaw_tolerance_deg" in goal and "yaw_deg" not in goal:
            raise ScenarioError(f"{source}: {where}.goal.yaw_tolerance_deg needs goal.yaw_deg")
        _check_goal_heading(source, f"{where}.goal", goal)
        try:
            VehicleParams().replace(**{**raw.get("vehicle", {}), **v.get("vehicle", {})})
        except OmplTerrainError as exc:
            raise ScenarioError(f"{source}: {where}.vehicle: {exc}") from exc


def _check_goal_heading(source: Path, where: str, goal: dict) -> None:
    """A goal heading alone used to be ignored (any heading was accepted): ask for the
    tolerance that makes it a constraint."""
    if "yaw_deg" in goal and "yaw_tolerance_deg" not in goal:
        raise ScenarioError(
            f"{source}: {where}.yaw_deg needs goal.yaw_tolerance_deg (deg, in (0, 180]): "
            f"without it the heading would not constrain the goal")


def _format_schema_error(source: Path, err: jsonschema.ValidationError,
                         prefix: str = "") -> str:
    key = ".".join([prefix] * bool(prefix) + [str(p) for p in err.absolute_path]) \
        or "(top level)"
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
    if not isinstance(path, (str, os.PathLike)):
        raise ScenarioError(f"load_scenario expects a path or a bundled scenario's name, "
                            f"got {type(path).__name__} {path!r}")
    p: Path | Traversable = Path(path)
    if not p.is_file() and not Path(path).suffix:  # (a folder "smoke" does not hide the bundled)
        p = bundled_file(str(path)) or p
    if not p.is_file():
        names = ", ".join(bundled_scenarios()) or "none"
        raise ScenarioError(f"{path}: no such scenario file, nor a bundled scenario's name "
                            f"(bundled: {names})")
    try:
        raw = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read: {exc}") from exc
    return scenario_from_dict(raw, Path(str(p)))


def scenario_from_dict(raw: dict[str, Any], source: str | os.PathLike[str]) -> Scenario:
    """A scenario from its parsed tables (what a TOML file holds), validated as
    :func:`load_scenario` validates a file; ``source`` names it in errors, and relative
    paths in it resolve against ``source``'s folder."""
    p = Path(source)
    validator = jsonschema.Draft202012Validator(_schema())
    errors = sorted(validator.iter_errors(raw), key=lambda e: list(e.absolute_path))
    if errors:
        raise ScenarioError(_format_schema_error(p, errors[0]))
    planning = raw.get("planning", {})
    scenario = Scenario(raw["name"], raw.get("description", ""), p.resolve(), raw,
                        int(planning.get("runs", 1)), int(planning.get("seed", 1)))
    # Everything that needs no terrain is checked now, not at planning time.
    _check_finite(raw, p)
    try:
        VehicleParams().replace(**raw.get("vehicle", {}))
    except OmplTerrainError as exc:
        raise ScenarioError(f"{p}: vehicle: {exc}") from exc
    _check_variants(raw, p)
    _check_terrain(raw["terrain"], p, raw.get("frame", "local"))
    _check_planner_names(raw, p)
    return scenario


def bundled_scenarios(folder: str = "") -> dict[str, str]:
    """Bundled scenario names with their one-line descriptions: the top level's, or those in
    the bundled ``folder`` (``"examples"``: the real-data examples, named ``examples/NAME``)."""
    out = {}
    where = bundled_dir().joinpath(folder) if folder else bundled_dir()
    if not where.is_dir():
        return out
    files = [f for f in where.iterdir() if f.name.endswith(".toml") and f.is_file()]
    prefix = f"{folder}/" if folder else ""
    for f in sorted(files, key=lambda f: f.name):
        try:
            raw = tomllib.loads(f.read_text())
        except (tomllib.TOMLDecodeError, OSError):
            continue
        if "terrain" in raw:
            out[prefix + f.name.removesuffix(".toml")] = raw.get("description", "")
    return out
