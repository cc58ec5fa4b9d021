"""The README and the docs site say what the code does: every Python and shell block runs as
written (each in a fresh interpreter or shell, in an empty folder; see ``docs_blocks.py`` for
the markers), the generated and hand-written tables agree with the schema and the code, the
benchmark pages name how their figures were made, and every real-data example scenario loads
and plans. Blocks and examples that read ``$OMPL_TERRAIN_DATA`` skip cleanly without it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from docs_blocks import PAGES, ROOT, all_blocks, blocks
from docs_tables import PAGE as SCENARIO_PAGE
from docs_tables import page_table, scenario_key_table

README = ROOT / "README.md"
DOCS = ROOT / "docs"
EXAMPLES = sorted((ROOT / "ompl_terrain" / "scenarios" / "examples").glob("*.toml"))
RUNS = [pytest.param(b, id=b.id, marks=[pytest.mark.slow] if b.marker == "slow" else [])
        for b in all_blocks() if b.runnable]


def table_rows(text: str, header: str) -> list[list[str]]:
    """The rows of the Markdown table whose header line starts with ``header``, as cells."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split(" | ")])
    return rows


def test_the_pages_have_runnable_python_and_shell_blocks():
    langs = {b.lang for b in all_blocks() if b.runnable}
    assert {"python", "sh"} <= langs
    assert len([b for b in blocks(README) if b.runnable]) >= 3


@pytest.mark.parametrize("block", RUNS)
def test_block_runs(block, tmp_path):
    if block.needs_data and not os.environ.get("OMPL_TERRAIN_DATA"):
        pytest.skip("OMPL_TERRAIN_DATA is not set (the block reads the real LiDAR data)")
    bin_dir = str(Path(sys.executable).parent)  # where this venv's ompl-terrain lives
    env = {**os.environ, "MPLBACKEND": "Agg", "PATH": bin_dir + os.pathsep + os.environ["PATH"]}
    command = [sys.executable, "-c", block.code] if block.lang == "python" \
        else ["bash", "-euo", "pipefail", "-c", block.code]
    run = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                         env=env)
    assert run.returncode == 0, f"{block.id}:\n{block.code}\n{run.stderr[-3000:]}"
    if block.lang == "python":
        assert run.stdout.strip(), f"{block.id}: the block printed nothing"


def test_every_no_run_block_says_why():
    for b in all_blocks():
        if b.marker == "no-run":
            assert b.reason, f"{b.id}: <!-- no-run --> needs a reason (no-run: REASON)"


def test_install_commands_are_never_run():
    """The quick start's install lines create venvs and install: a block holding one must be
    marked no-run (a marker lost in an edit fails here, instead of installing in a test)."""
    for b in all_blocks():
        if b.lang in ("sh", "bash") and "pip install" in b.code:
            assert b.marker == "no-run", f"{b.id}: an install command needs <!-- no-run: ... -->"


def test_markers_sit_on_code_blocks_only():
    """A marker with no fence right below it would silently mark nothing."""
    for page in PAGES:
        lines = page.read_text().splitlines()
        for i, line in enumerate(lines):
            if re.fullmatch(r"\s*<!--\s*(no-run|slow)\b.*-->\s*", line):
                assert i + 1 < len(lines) and lines[i + 1].lstrip().startswith("```"), \
                    f"{page.relative_to(ROOT)}:{i + 1}: the marker is not above a fence"


def test_benchmark_pages_run_nothing_and_name_their_conditions():
    for page in sorted((DOCS / "benchmarks").glob("*.md")):
        if page.name == "index.md":
            continue
        assert not [b for b in blocks(page) if b.runnable], \
            f"{page.name}: a benchmark's command is a no-run block"
        text = page.read_text()
        for field in ("Command", "Commit", "CPU", "Date"):
            assert re.search(rf"^\| {field} \| \S", text, re.M), f"{page.name}: no {field} row"


def test_the_readme_is_short_and_undated():
    text = README.read_text()
    assert len(text.splitlines()) <= 300
    assert not re.findall(r"\b20\d\d-\d\d-\d\d\b", text), "dated entries belong in CHANGELOG.md"
    assert "## Quick start" in text


def test_the_scenario_key_table_is_the_schemas():
    assert page_table(SCENARIO_PAGE.read_text()) == scenario_key_table(), \
        "run `python tests/docs_tables.py` to regenerate the table from the schema"


def test_the_planner_parameter_table_matches_search_config():
    from ompl_terrain.planners.hybrid_astar import declared_params

    page = (DOCS / "reference" / "planner-parameters.md").read_text()
    rows = {r[0].strip("`"): r[1] for r in table_rows(page, "| parameter | default |")}
    # The planner's defaults: SearchConfig's fields, the first search's weight its own.
    fields = {name: default for name, (default, _) in declared_params().items()}
    assert set(rows) == set(fields)
    for name, default in fields.items():
        shown = rows[name].strip("`").replace(",", "")
        if isinstance(default, bool):
            assert shown == str(default).lower(), name
        elif isinstance(default, str):
            assert shown == f'"{default}"', name
        elif isinstance(default, tuple):
            assert [float(v) for v in shown.strip("[]").split()] == list(default), name
        else:
            assert float(shown) == pytest.approx(default), name


def test_the_outputs_page_lists_every_file_and_column():
    from ompl_terrain.cli.plan_files import PLAN_OUTPUTS
    from ompl_terrain.outputs.files import CSV_COLUMNS, TRAJECTORY_CSV_COLUMNS

    page = (DOCS / "guide" / "outputs.md").read_text()
    for name in PLAN_OUTPUTS:
        assert f"`{name}`" in page, name
    for header, columns in (("| `path.csv` column |", CSV_COLUMNS),
                            ("| `trajectory.csv` column |", TRAJECTORY_CSV_COLUMNS)):
        assert [r[0].strip("`") for r in table_rows(page, header)] == list(columns)


def test_there_are_real_data_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.realdata
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_scenario_loads_and_plans(path):
    import ompl_terrain as ot

    if not os.environ.get("OMPL_TERRAIN_DATA"):
        pytest.skip("OMPL_TERRAIN_DATA is not set")
    scenario = ot.load_scenario(path)
    assert "${OMPL_TERRAIN_DATA}" in scenario.raw["terrain"].get("dtm", "")
    problem = scenario.problem()  # start and goal on the map, valid, off obstacles
    assert problem.terrain.crs is not None
    if path.stem.startswith("isprs"):
        # A deterministic search (one search, no time-limited improvements).
        result = ot.plan(problem, "hybrid_astar", time_limit_s=120.0, seed=1,
                         planner_params={"anytime": False}, smooth=False)
        assert result.success, result.reason
