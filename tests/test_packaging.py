"""What a user of an installed package relies on: the bundled scenarios found through the
package (from any folder), the version from the installed metadata, ``python -m``, and
everything but ``bench`` working without Dask. (`.ci/package-check` builds the wheel itself
and runs it from an empty folder.)"""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import ompl_terrain
from ompl_terrain.errors import ScenarioError
from ompl_terrain.scenario.files import bundled_dir, bundled_file, bundled_scenarios, load_scenario

ROOT = Path(__file__).resolve().parent.parent


def run_cli(*args: str, cwd: Path,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ompl_terrain", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, **(env or {})})


def test_the_scenarios_are_package_data():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = pyproject["tool"]["setuptools"]["package-data"]["ompl_terrain"]
    assert "scenarios/*.toml" in data and "scenarios/examples/*.toml" in data
    here = Path(str(bundled_dir())).resolve()
    assert here == (Path(ompl_terrain.__file__).parent / "scenarios").resolve()
    assert {"smoke", "quarry-floor-to-rim", "two-pits-passage", "hill-torque-sweep",
            "road-or-mud"} <= set(bundled_scenarios())
    assert set(bundled_scenarios("examples")) == {
        f"examples/{p.stem}" for p in (here / "examples").glob("*.toml")}
    assert not list((ROOT / "scenarios").glob("*.toml")), "scenario files left outside"


def test_bundled_names_resolve_and_nothing_escapes_the_folder():
    assert bundled_file("smoke") is not None and bundled_file("smoke.toml") is not None
    assert bundled_file("examples/slovenia-hill-climb") is not None
    for bad in ("../pyproject", "/etc/passwd", "", "nope", "examples"):
        assert bundled_file(bad) is None, bad
    assert load_scenario("smoke").name == "smoke"


def test_scenarios_list_from_any_folder(tmp_path):
    proc = run_cli("scenarios", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    names = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert "smoke" in names and "examples/isprs-samp53-floor-to-rim" in names


def test_an_unknown_scenario_lists_the_bundled_ones(tmp_path):
    proc = run_cli("plan", "no-such-scenario", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert proc.returncode == 2
    assert "no-such-scenario" in proc.stderr and "smoke" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_missing_scenarios_folder_is_named(tmp_path, monkeypatch):
    missing = tmp_path / "not-here"
    proc = run_cli("scenarios", cwd=tmp_path, env={"OMPL_TERRAIN_SCENARIOS": str(missing)})
    assert proc.returncode == 2
    assert "OMPL_TERRAIN_SCENARIOS" in proc.stderr and str(missing) in proc.stderr
    monkeypatch.setenv("OMPL_TERRAIN_SCENARIOS", str(missing))
    with pytest.raises(ScenarioError, match="OMPL_TERRAIN_SCENARIOS"):
        load_scenario("smoke")


def test_a_scenarios_folder_replaces_the_bundled_ones(tmp_path, monkeypatch):
    (tmp_path / "mine.toml").write_text(
        (Path(str(bundled_dir())) / "smoke.toml").read_text().replace('name = "smoke"',
                                                                     'name = "mine"'))
    monkeypatch.setenv("OMPL_TERRAIN_SCENARIOS", str(tmp_path))
    assert list(bundled_scenarios()) == ["mine"]
    assert load_scenario("mine").name == "mine"


def test_version_comes_from_the_installed_metadata(tmp_path):
    version = importlib.metadata.version("ompl_terrain")
    assert ompl_terrain.__version__ == version
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert version == pyproject["project"]["version"]
    proc = run_cli("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == f"ompl-terrain {version}"


def test_python_dash_m_is_the_cli(tmp_path):
    proc = run_cli("--help", cwd=tmp_path)
    assert proc.returncode == 0 and "usage: ompl-terrain" in proc.stdout


def test_py_typed_is_shipped():
    assert (Path(ompl_terrain.__file__).parent / "py.typed").is_file()


# Every module but the bench's runner imports without Dask, and ``bench`` without it says
# what to install (exit 2, nothing written).
NO_DASK = """
import sys, pkgutil, importlib
sys.modules["dask"] = None
sys.modules["distributed"] = None
import ompl_terrain
for m in pkgutil.walk_packages(ompl_terrain.__path__, "ompl_terrain."):
    if m.name != "ompl_terrain.__main__":
        importlib.import_module(m.name)
from ompl_terrain.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_everything_imports_and_bench_says_what_to_install_without_dask(tmp_path):
    out = tmp_path / "bench-out"
    proc = subprocess.run([sys.executable, "-c", NO_DASK, "bench", "smoke", "--out", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'ompl_terrain[cluster]'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    scenarios = subprocess.run([sys.executable, "-c", NO_DASK, "scenarios"], cwd=tmp_path,
                               capture_output=True, text=True, timeout=120)
    assert scenarios.returncode == 0 and "smoke" in scenarios.stdout


COLD_CHECK = """
from ompl_terrain.run.precompile import kernels_cached
print("CACHED", kernels_cached())
"""


def test_kernels_cached_tells_an_empty_cache(tmp_path):
    """With numba's cache pointed at an empty folder, the search kernel is not cached (the
    first plan then says it will compile); in the test run's own cache it is."""
    cold = subprocess.run([sys.executable, "-c", COLD_CHECK], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert cold.returncode == 0, cold.stderr
    assert "CACHED False" in cold.stdout


def test_a_plan_on_an_empty_cache_says_it_compiles_first(monkeypatch, capsys):
    from ompl_terrain.cli.console import Console
    from ompl_terrain.cli.options import announce_cold_cache
    from ompl_terrain.run import precompile

    monkeypatch.setattr(precompile, "kernels_cached", lambda: False)
    announce_cold_cache(Console(quiet=False, verbose=False))
    err = capsys.readouterr().err
    assert "compiling the planning kernels, once, about" in err and err.count("\n") == 1
    announce_cold_cache(Console(quiet=True, verbose=False))
    assert capsys.readouterr().err == ""


def test_compile_refuses_a_bad_jobs_count(tmp_path):
    proc = run_cli("compile", "--jobs", "0", cwd=tmp_path)
    assert proc.returncode == 2 and "--jobs must be >= 1" in proc.stderr
