"""The kernels the search calls are compiled as the search is (docs/development/kernels.md).

A numba flag belongs to the function compiled, not to its caller: a vehicle kernel that
``search_batch`` calls (rather than inlines) with numba's defaults wraps every array it
passes on in reference-count calls, which spilled ``wheel_heights``' floats around eight of
them per call (issue 38, round four: the quarry plan's search ran 1.32x without them). This
checks the flags on the kernels of that path, so that one dropped in an edit shows here
rather than as a slower benchmark.
"""

from __future__ import annotations

import pytest

from ompl_terrain.planners import search_core
from ompl_terrain.vehicle import (
    brake_targets,
    braking,
    cells,
    envelope,
    envelope_piece,
    footprint,
    longitudinal,
    motion_envelope,
    motion_paper,
    primitive,
    surface_ahead,
)

# The search's called (not inlined) kernels: the primitive's chain, its cell and body checks,
# the surface look-ahead and the brakings.
_CALLED_BY_THE_SEARCH = [
    search_core.search_batch,
    motion_envelope._env_arc,
    motion_paper._env_arc_paper,
    motion_paper.arc_geometry_status,
    motion_paper._paper_motion,
    motion_paper._paper_motion_mixed,
    motion_paper._primitive_ground,
    envelope.wheel_heights,
    envelope_piece._env_piece,
    envelope_piece._grip_motion,
    envelope_piece.governed_motion,
    cells._substep_status,
    footprint.body_status,
    footprint.sweep_status,
    surface_ahead.ceiling_ahead,
    surface_ahead.cap_within,
    primitive._integrated_arc,
    brake_targets.simulate_brake_targets,
    braking.simulate_brake_stepped,
    braking.simulate_stop_stepped,
]


@pytest.mark.parametrize("kernel", _CALLED_BY_THE_SEARCH, ids=lambda k: k.py_func.__name__)
def test_the_searchs_kernels_run_without_numbas_runtime(kernel) -> None:  # noqa: ANN001
    assert kernel.targetoptions.get("_nrt") is False, kernel.py_func.__qualname__
    assert kernel.targetoptions.get("error_model") == "numpy", kernel.py_func.__qualname__


def test_the_closed_forms_take_the_numpy_error_model() -> None:
    # Scalars only (no runtime to drop), but called at every substep: no zero-check branch.
    for kernel in (longitudinal.advance_distance, longitudinal.time_over_distance,
                   longitudinal.braking_distance_m):
        assert kernel.targetoptions.get("error_model") == "numpy", kernel.py_func.__name__
