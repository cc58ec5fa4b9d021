"""The bounded retry of a search whose path its own replay refused: once, with a margin.

Re-timing replays the found path with the one simulator from the true speeds
(:func:`~ompl_terrain.planners.search.retime`), and repairs what braking can
(:mod:`~ompl_terrain.planners.replay_repair`). What it cannot (a stall the paper model did not
see, a side force at the search's own limit after a long drift) used to end the plan with
"no path" although the map has one. The retry searches again, integrated, with a vehicle a
little weaker than the true one (less grip, a higher stall margin), so that its path keeps
off the knife edges where the search and the replay can disagree; its path is then re-timed
and re-simulated with the true vehicle, as every path is (the planning-margin pattern of
:mod:`ompl_terrain.vehicle.planning_margin`).
"""

from __future__ import annotations

import dataclasses

from ompl_terrain.planners.search import SearchConfig
from ompl_terrain.vehicle.params import VehicleParams

FRICTION_SHARE = 0.95
"""The friction coefficient the retry plans with, as a share of the vehicle's: 5 % of
grip left beside every side force and braking the search accepts."""

STALL_MARGIN_M_S = 0.3
"""Added to the search's ``min_speed_m_s`` (m/s) in the retry: primitives that end slower
count as stalls."""


def margin_vehicle(vehicle: VehicleParams) -> VehicleParams:
    """``vehicle`` with its friction coefficient scaled by :data:`FRICTION_SHARE`. (A
    surface layer's classes bring their own μ, which this leaves alone.)"""
    return vehicle.replace(friction_coeff=vehicle.friction_coeff * FRICTION_SHARE)


def margin_config(config: SearchConfig) -> SearchConfig:
    """The retry's search settings: integrated dynamics (the replay's own), the stall margin
    raised by :data:`STALL_MARGIN_M_S`, no further fallback."""
    return dataclasses.replace(config, dynamics="integrated", fallback_integrated=False,
                               min_speed_m_s=config.min_speed_m_s + STALL_MARGIN_M_S)
