"""The on-disk cache's files (terrain/cache_files.py, ``ompl-terrain cache``): counted by
kind, cleared by age, other files never touched, and a cleared cache rebuilt to the same
view."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from tile_sets import cut_tiles, rough_dtm

from ompl_terrain.cli import main as cli
from ompl_terrain.terrain.cache_files import cache_usage, clear_cache, kind_of
from ompl_terrain.terrain.overview import CACHE_ENV, decimated_view

HEX = "0123456789abcdef" * 2
CACHE_NAMES = {  # a file of each kind the cache writes, at its place in the layout
    f"{HEX}.npz": "tile statistics",
    f"view-{HEX}.npz": "decimated views",
    f"grids/{HEX}.bound.npy": "gradient bounds",
    f"grids/{HEX}.valid.npy": "gradient bounds",
    f"hashes/{HEX}.json": "content hashes",
    f"grids/hashes/{HEX}.json": "content hashes",
    f".{HEX}.npz.123.89abcdef.tmp": "unfinished writes",
}
OTHER_NAMES = ("notes.txt", "dtm.npz", f"{HEX[:-1]}.npz", f"view-{HEX}.npz.bak",
               f"grids/{HEX}.npy", f"{HEX}.json", f"grids/{HEX}.npz", f"hashes/{HEX}.npz")
OUTSIDE_NAMES = (f"photos/{HEX}.npz", f"decimated/old/{HEX}.npz")
"""Cache-like names in folders the cache never writes (another program's files)."""


def fill(root, names, size=100):
    for name in names:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x" * size)


def test_each_cache_file_is_of_its_kind_and_no_other_file_is():
    for name, kind in CACHE_NAMES.items():
        assert kind_of(Path(name)) == kind, name
    for name in OTHER_NAMES:
        assert kind_of(Path(name)) is None, name


def test_usage_counts_the_cache_files_by_kind(tmp_path):
    fill(tmp_path, CACHE_NAMES, size=100)
    fill(tmp_path, OTHER_NAMES + OUTSIDE_NAMES, size=7)
    usage = {k.kind: (k.files, k.size_bytes) for k in cache_usage(tmp_path)}
    expected = {}
    for kind in CACHE_NAMES.values():
        files, _ = expected.get(kind, (0, 0))
        expected[kind] = (files + 1, 100 * (files + 1))
    assert usage == expected
    assert cache_usage(tmp_path / "missing") == []


def test_clear_removes_old_cache_files_only_and_the_folders_it_empties(tmp_path):
    fill(tmp_path, CACHE_NAMES)
    fill(tmp_path, OTHER_NAMES[:1] + OUTSIDE_NAMES)  # the user's files beside the cache
    now = 1_000_000.0
    day = 86400.0
    old = {f"grids/{HEX}.bound.npy", f"grids/{HEX}.valid.npy", f"grids/hashes/{HEX}.json",
           f"{HEX}.npz"}
    for name in CACHE_NAMES:
        age = 10 * day if name in old else day
        os.utime(tmp_path / name, (now - age, now - age))
    removed = clear_cache(tmp_path, older_than_s=5 * day, now_s=now)
    assert (removed.files, removed.size_bytes) == (len(old), 100 * len(old))
    left = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()}
    assert left == (set(CACHE_NAMES) - old) | {OTHER_NAMES[0], *OUTSIDE_NAMES}
    assert not (tmp_path / "grids").exists()  # emptied, so removed
    everything = clear_cache(tmp_path)
    assert everything.files == len(CACHE_NAMES) - len(old)
    assert {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()} \
        == {OTHER_NAMES[0], *OUTSIDE_NAMES}
    with pytest.raises(ValueError, match="older_than_s"):
        clear_cache(tmp_path, older_than_s=-1.0)


def test_a_cleared_cache_gives_the_same_view_again(tmp_path, monkeypatch):
    cut_tiles(tmp_path / "dtm", rough_dtm(37, 53), (0, 20, 37), (0, 11, 40, 53))
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    first = decimated_view(tmp_path / "dtm")
    assert cli.main(["cache", "--clear"]) == 0
    assert cache_usage(tmp_path / "cache") == []
    again = decimated_view(tmp_path / "dtm")
    assert again.tiles_computed == 6  # rebuilt from the tiles ...
    np.testing.assert_array_equal(again.elevation_m, first.elevation_m)  # ... to the same view


def test_cache_command_lists_clears_and_names_bad_input(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    fill(tmp_path, CACHE_NAMES)
    assert cli.main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path) in out
    assert "gradient bounds" in out and "in all" in out and f"{len(CACHE_NAMES)} files" in out
    assert cli.main(["cache", "--clear", "--older-than", "1"]) == 0  # all written just now
    assert "removed 0 cache files" in capsys.readouterr().out
    assert cli.main(["cache", "--clear"]) == 0
    assert f"removed {len(CACHE_NAMES)} cache files" in capsys.readouterr().out
    for argv, message in ((["cache", "--clear", "--older-than", "-2"], "--older-than"),
                          (["cache", "--clear", "--older-than", "nan"], "--older-than"),
                          (["cache", "--older-than", "3"], "--clear")):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("ompl-terrain: error: ") and message in err, err
