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


@pytest.fixture
def read_only():
    """``read_only(folder) -> Path``: a read-only view of ``folder``. Root ignores mode bits,
    so as root it is a read-only bind mount beside the folder (the test skips where mounting
    is not allowed); otherwise the folder itself with its write bits cleared. Undone after
    the test."""
    import subprocess

    mounts: list[Path] = []
    chmods: list[Path] = []

    def make(folder: Path) -> Path:
        if os.geteuid() != 0:
            folder.chmod(0o555)
            chmods.append(folder)
            return folder
        view = folder.with_name(folder.name + "-read-only")
        view.mkdir()
        for args in (["mount", "--bind", str(folder), str(view)],
                     ["mount", "-o", "remount,ro,bind", str(view)]):
            proc = subprocess.run(args, capture_output=True, text=True)
            if proc.returncode:  # (a bind already made is undone below, skip or not)
                pytest.skip(f"no read-only view as root: {' '.join(args)}: "
                            f"{proc.stderr.strip()}")
            if view not in mounts:
                mounts.append(view)
        return view

    yield make
    for view in mounts:
        subprocess.run(["umount", str(view)], capture_output=True)
    for folder in chmods:
        folder.chmod(0o755)
