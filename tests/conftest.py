"""Shared fixtures: the real-data folder named by ``OMPL_TERRAIN_DATA``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The real LiDAR data folder (env ``OMPL_TERRAIN_DATA``); skips the test without it."""
    value = os.environ.get("OMPL_TERRAIN_DATA")
    if not value:
        pytest.skip("real terrain data not configured: set OMPL_TERRAIN_DATA to the data folder")
    path = Path(value)
    if not path.is_dir():
        pytest.skip(f"OMPL_TERRAIN_DATA={value} is not an existing folder")
    return path
