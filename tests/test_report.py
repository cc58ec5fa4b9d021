"""The campaign report: self-contained HTML (tables, embedded images) and Markdown, and a real
browser (headless Chromium) renders it with every image decoded."""

from __future__ import annotations

import base64
import contextlib
import io
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from ompl_terrain.bench.campaign import Campaign
from ompl_terrain.bench.report import load_campaign, ranking, write_report
from ompl_terrain.bench.store import ResultStore
from ompl_terrain.bench.worker import run_task
from ompl_terrain.cli.main import main

PLANNERS = ("hybrid_astar", "rrt")


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A smoke campaign run in this process (no cluster): 2 planners x 2 runs.

    The tables below need every run to succeed. RRT stops at its first path (0.1-0.5 s of
    CPU) and Hybrid-A*'s improvements end by themselves (0.05 s): the limit is a safety net
    (2 s was 4-14 times RRT's need, too little on a busy machine)."""
    out = tmp_path_factory.mktemp("report") / "smoke"
    plan = Campaign(["smoke"], planners=list(PLANNERS), runs=2, time_limit_s=600.0).build()
    with ResultStore.create(out, plan) as store:
        for spec in plan.specs:
            assert store.record(run_task(spec.to_task()))
    write_report(out)
    return out


def test_report_html_is_self_contained(campaign_dir: Path) -> None:
    page = (campaign_dir / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    # No external reference of any kind: every src/href is a data: URI or an anchor.
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page)
    assert refs and all(r.startswith(("data:", "#")) for r in refs), refs
    assert not re.search(r"https?://", page)
    assert "<link" not in page and "@import" not in page and "url(" not in page
    images = re.findall(r'<img [^>]*src="data:image/png;base64,([^"]+)"', page)
    assert len(images) == 2  # metrics (box plots + success bars) and paths
    for b64 in images:
        assert base64.b64decode(b64).startswith(b"\x89PNG\r\n\x1a\n")
    assert page.count('<img ') == len(images)


def test_report_has_the_tables(campaign_dir: Path) -> None:
    page = (campaign_dir / "report.html").read_text()
    assert page.count('<table class="planners">') == 1
    assert page.count('<table class="ranking">') == 1
    table = page[page.index('<table class="planners">'):]
    table = table[:table.index("</table>")]
    for head in ("success", "travel time s, median [IQR]", "compute time s, median [IQR]",
                 "path length m", "expanded nodes"):
        assert f"<th>{head}</th>" in table
    for planner in PLANNERS:
        assert f"<td>{planner}</td>" in table
    # Both planners solve the smoke field and their trajectories drive it: success (drivable)
    # and found, each 2 of 2 with the 95 % Wilson interval, here by its formula:
    # p̂ = 1, z = 1.96: low = n / (n + z²) = 2 / 5.84 = 34 %, high = 100 %.
    z2 = 1.959964 ** 2
    assert f"100% [{100 * 2 / (2 + z2):.0f}-100] 2/2" == "100% [34-100] 2/2"
    assert table.count("<td>100% [34-100] 2/2</td>") == 2 * len(PLANNERS)
    assert "<th>found</th>" in table and "<th>trajectory time s, median [IQR]</th>" in table
    assert table.count("<td>off</td>") == len(PLANNERS)  # the margin is off by default
    md = (campaign_dir / "report.md").read_text()
    assert "| scenario [variant] | hybrid_astar | rrt |" in md
    assert "| smoke | 2/2 · " in md
    assert "## smoke" in md and "| planner | success |" in md


def test_ranking_puts_the_fastest_first(campaign_dir: Path) -> None:
    data = load_campaign(campaign_dir)
    ranked = ranking(data)
    assert [d["planner"] for d in ranked][0] == "hybrid_astar"
    assert ranked[0]["fastest_in"] == 1 and ranked[0]["travel_vs_best"] == 1.0
    assert ranked[1]["travel_vs_best"] > 1.0


def test_report_command_rewrites_everything(campaign_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy"
    shutil.copytree(campaign_dir, out)
    (out / "report.html").unlink()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["report", str(out)]) == 0
    for name in ("report.html", "report.md", "planner_arena.db", "ompl/smoke.log"):
        assert (out / name).is_file(), name
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["report", str(tmp_path / "nothing-here")]) == 2
    assert "no campaign results" in err.getvalue()
    assert len(err.getvalue().strip().splitlines()) == 1


def test_report_of_a_partial_campaign(tmp_path: Path) -> None:
    """Runs not recorded yet (an interrupted campaign) show as such; nothing breaks."""
    plan = Campaign(["smoke"], planners=["rrt", "kpiece"], runs=2, time_limit_s=1.0).build()
    with ResultStore.create(tmp_path, plan) as store:
        store.record(run_task(plan.specs[0].to_task()))
    html_path, md_path = write_report(tmp_path)
    page = html_path.read_text()
    assert "1 of 4 runs recorded" in page
    assert "(0/2 recorded)" in page


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.skipif(_chromium() is None,
                    reason="headless-browser check needs Debian's chromium package "
                           "(apt-get install -y chromium); chromium is not on PATH")
def test_report_renders_in_headless_chromium(campaign_dir: Path, tmp_path: Path) -> None:
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}",
           "--run-all-compositor-stages-before-draw", "--virtual-time-budget=10000",
           "--dump-dom", (campaign_dir / "report.html").as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    assert proc.returncode == 0 and dom, proc.stderr[-2000:]
    body = re.search(r"<body[^>]*>", dom).group(0)
    total = int(re.search(r'data-images-total="(\d+)"', body).group(1))
    decoded = int(re.search(r'data-images-decoded="(\d+)"', body).group(1))
    assert total == 2 and decoded == total, body
    assert 'data-report-ready="ok"' in body
    assert dom.count('<table class="planners">') == 1
    assert dom.count('<table class="ranking">') == 1
    assert "<td>hybrid_astar</td>" in dom
