"""ompl_terrain: near time-optimal kinodynamic planning over LiDAR terrain, as an OMPL plugin.

The names most scripts need are importable from here; see the README for a tour.
"""

from ompl_terrain.errors import (
    OmplTerrainError,
    ProblemError,
    ScenarioError,
    TerrainError,
    VehicleParamsError,
)
from ompl_terrain.planners.hybrid_astar import HybridAStar
from ompl_terrain.planners.registry import available_planners, register_planner
from ompl_terrain.planning import plan
from ompl_terrain.problem import TerrainProblem
from ompl_terrain.result import PlanResult
from ompl_terrain.scenario import Scenario, load_scenario
from ompl_terrain.terrain import TerrainMap, load_terrain
from ompl_terrain.vehicle.params import VehicleParams

__version__ = "0.1.0"

__all__ = [
    "HybridAStar",
    "OmplTerrainError",
    "PlanResult",
    "ProblemError",
    "Scenario",
    "ScenarioError",
    "TerrainError",
    "TerrainMap",
    "TerrainProblem",
    "VehicleParams",
    "VehicleParamsError",
    "available_planners",
    "load_scenario",
    "load_terrain",
    "plan",
    "register_planner",
]
