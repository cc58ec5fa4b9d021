"""The campaign report: a self-contained HTML page and a Markdown summary, from ``results.db``.

For each scenario variant: a table per planner (runs, success rate — drivable runs, with the
found rate beside it, each with its 95 % Wilson interval —, median and interquartile
range of the re-simulated travel time — successful runs — and of the compute time — all
runs —, median path length, expanded nodes and peak memory, failure reasons), box plots of
travel and compute time, a success-rate bar chart, and the best path of every planner over
the hillshade; then a cross-scenario ranking of the planners. Images are PNGs embedded as
``data:`` URIs and the page has no external reference, so it opens offline. A small script
sets ``data-report-ready="ok"`` on ``<body>`` once every image has decoded (what the
headless-browser test checks).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ompl_terrain.bench.campaign import RunSpec, experiment_name
from ompl_terrain.bench.store import ResultStore
from ompl_terrain.run.drivable import rate_with_interval

HTML_FILE = "report.html"
MD_FILE = "report.md"


# --- statistics -------------------------------------------------------------------------------
def _quartiles(values: list[float]) -> tuple[float, float, float] | None:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not vals:
        return None
    q1, med, q3 = np.percentile(vals, [25, 50, 75])
    return float(med), float(q1), float(q3)


def _median(values: list[Any]) -> float | None:
    q = _quartiles([v for v in values if v is not None])
    return None if q is None else q[0]


@dataclass
class PlannerRow:
    """One planner on one scenario variant."""

    planner: str
    planned: int
    records: list[dict[str, Any]]

    @property
    def runs(self) -> int:
        return len(self.records)

    @property
    def ok(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r.get("success")]

    @property
    def success_rate(self) -> float | None:
        """Drivable runs / runs (a record's ``success``, :mod:`ompl_terrain.run.drivable`)."""
        return len(self.ok) / self.runs if self.runs else None

    @property
    def found(self) -> list[dict[str, Any]]:
        """Runs whose path re-simulated into the goal (drivable or not)."""
        return [r for r in self.records if r.get("found", r.get("success"))]

    @property
    def trajectory_time(self) -> tuple[float, float, float] | None:
        return _quartiles([r.get("trajectory_travel_time_s") for r in self.ok])

    @property
    def margins(self) -> str:
        """The planning margin(s) the runs planned with (``off`` by default)."""
        names = sorted({str((r.get("planner_settings") or {}).get("planning_margin", "off"))
                        for r in self.records})
        return ", ".join(names) or "–"

    @property
    def travel(self) -> tuple[float, float, float] | None:
        return _quartiles([r.get("travel_time_s") for r in self.ok])

    @property
    def compute(self) -> tuple[float, float, float] | None:
        return _quartiles([r.get("compute_time_s") for r in self.records])

    @property
    def path_length(self) -> float | None:
        return _median([r.get("path_length_2d_m") for r in self.ok])

    @property
    def expanded(self) -> float | None:
        return _median([r.get("expanded_nodes") for r in self.records])

    @property
    def memory(self) -> float | None:
        return _median([r.get("peak_memory_mb") for r in self.records])

    @property
    def errors(self) -> int:
        return sum(1 for r in self.records if r.get("status") == "error")

    def failures(self) -> list[tuple[str, int]]:
        """Failure reasons (shortened) with their counts, most frequent first."""
        c = Counter(_short_reason(r) for r in self.records if not r.get("success"))
        return c.most_common()

    def best(self) -> dict[str, Any] | None:
        """The successful run with the lowest travel time."""
        ok = [r for r in self.ok if r.get("travel_time_s") is not None and r.get("path")]
        return min(ok, key=lambda r: r["travel_time_s"]) if ok else None

    def sort_key(self) -> tuple[float, float, float]:
        t = self.travel
        c = self.compute
        return (-(self.success_rate or 0.0), t[0] if t else math.inf,
                c[0] if c else math.inf)


def _short_reason(r: dict[str, Any]) -> str:
    status = r.get("status", "?")
    reason = str(r.get("reason") or "")
    if status == "none" and reason.startswith("time limit reached"):
        return "time limit"
    if status == "none" and reason.startswith("search space exhausted"):
        return "exhausted"
    if status == "invalid":
        return "invalid on re-simulation"
    if status == "error":
        return "error: " + reason[:80]
    if r.get("found") and r.get("drivable") is False:
        return "not drivable: " + str(r.get("drivable_reason") or "")[:60]
    return f"{status}: {reason[:60]}" if reason else status


@dataclass
class Experiment:
    """One scenario variant of the campaign, with its planners' rows."""

    scenario: str
    variant: str
    specs: list[RunSpec]
    rows: list[PlannerRow] = field(default_factory=list)

    @property
    def name(self) -> str:
        return experiment_name(self.scenario, self.variant)

    @property
    def title(self) -> str:
        return self.scenario if self.variant == "default" else f"{self.scenario} [{self.variant}]"

    def ranked(self) -> list[PlannerRow]:
        return sorted(self.rows, key=lambda r: r.sort_key())


@dataclass
class CampaignData:
    meta: dict[str, str]
    specs: list[RunSpec]
    records: list[dict[str, Any]]
    experiments: list[Experiment]

    @property
    def planners(self) -> list[str]:
        out: list[str] = []
        for s in self.specs:
            if s.planner not in out:
                out.append(s.planner)
        return out


def load_campaign(out_dir: str | Path) -> CampaignData:
    """Everything the report needs from ``DIR/results.db``."""
    with ResultStore(out_dir) as store:
        meta, specs, records = store.meta(), store.specs(), store.records()
    by_id = {r["run_id"]: r for r in records}
    experiments: dict[tuple[str, str], Experiment] = {}
    for s in specs:
        exp = experiments.setdefault((s.scenario, s.variant),
                                     Experiment(s.scenario, s.variant, []))
        exp.specs.append(s)
    for exp in experiments.values():
        planners: list[str] = []
        for s in exp.specs:
            if s.planner not in planners:
                planners.append(s.planner)
        for p in planners:
            ps = [s for s in exp.specs if s.planner == p]
            exp.rows.append(PlannerRow(p, len(ps), [by_id[s.run_id] for s in ps
                                                    if s.run_id in by_id]))
    return CampaignData(meta, specs, records, list(experiments.values()))


def _places(rows: list[PlannerRow]) -> dict[str, float]:
    """Place of each planner in one variant (1 = best); ties share their average place."""
    def key(r: PlannerRow) -> tuple[float, float]:
        t = r.travel
        return (-(r.success_rate or 0.0), t[0] if t else math.inf)

    ordered = sorted(rows, key=key)
    places: dict[str, float] = {}
    i = 0
    while i < len(ordered):
        j = i
        while j + 1 < len(ordered) and key(ordered[j + 1]) == key(ordered[i]):
            j += 1
        for r in ordered[i:j + 1]:
            places[r.planner] = (i + j) / 2 + 1
        i = j + 1
    return places


def ranking(data: CampaignData) -> list[dict[str, Any]]:
    """Planners ranked across every scenario variant.

    In each variant the planners are placed by success rate (higher first), then median
    travel time of successful runs; planners tied on both (e.g. all failing) share the
    average of their places. ``mean_rank`` averages the place over the variants.
    ``fastest_in`` counts the variants where the planner's median travel time is the lowest;
    ``travel_vs_best`` is the median, over the variants it solved, of its median travel time
    divided by the lowest one.
    """
    stats: dict[str, dict[str, Any]] = {p: {"planner": p, "ranks": [], "ratios": [],
                                            "fastest_in": 0, "runs": 0, "successes": 0,
                                            "compute": [], "experiments": 0}
                                        for p in data.planners}
    for exp in data.experiments:
        rows = [r for r in exp.rows if r.runs]
        if not rows:
            continue
        places = _places(rows)
        travels = {r.planner: r.travel[0] for r in rows if r.travel}
        best = min(travels.values()) if travels else None
        for row in rows:
            s = stats[row.planner]
            s["experiments"] += 1
            s["ranks"].append(places[row.planner])
            s["runs"] += row.runs
            s["successes"] += len(row.ok)
            s["compute"] += [r.get("compute_time_s") for r in row.records]
            if row.planner in travels and best:
                s["ratios"].append(travels[row.planner] / best)
                if travels[row.planner] == best:
                    s["fastest_in"] += 1
    out = []
    for s in stats.values():
        if not s["experiments"]:
            continue
        out.append({
            "planner": s["planner"], "experiments": s["experiments"],
            "success_rate": s["successes"] / s["runs"] if s["runs"] else None,
            "successes": s["successes"], "runs": s["runs"],
            "mean_rank": float(np.mean(s["ranks"])), "fastest_in": s["fastest_in"],
            "travel_vs_best": _median(s["ratios"]),
            "median_compute_s": _median(s["compute"]),
        })
    out.sort(key=lambda d: (d["mean_rank"], -(d["success_rate"] or 0.0)))
    return out


# --- formatting -------------------------------------------------------------------------------
def _num(v: float | None, digits: int = 1, unit: str = "") -> str:
    if v is None:
        return "–"
    return f"{v:.{digits}f}{unit}"


def _qtext(q: tuple[float, float, float] | None, digits: int = 1) -> str:
    if q is None:
        return "–"
    return f"{q[0]:.{digits}f} [{q[1]:.{digits}f}–{q[2]:.{digits}f}]"


def _int(v: float | None) -> str:
    return "–" if v is None else f"{v:,.0f}"


def _rate(row: PlannerRow, found: bool = False) -> str:
    """A row's success (drivable) or found rate: share, 95 % Wilson interval, counts."""
    if not row.runs:
        return f"– (0/{row.planned} recorded)"
    text = rate_with_interval(len(row.found if found else row.ok), row.runs).text()
    if row.runs < row.planned:
        text += f" of {row.planned} planned"
    return text


TABLE_HEAD = ("planner", "success", "found", "travel time s, median [IQR]",
              "trajectory time s, median [IQR]", "planning margin",
              "compute time s, median [IQR]", "path length m", "expanded nodes",
              "peak memory MB", "failures")


def _row_cells(row: PlannerRow) -> list[str]:
    fails = ", ".join(f"{why} ×{n}" for why, n in row.failures()) or "–"
    return [row.planner, _rate(row), _rate(row, found=True), _qtext(row.travel),
            _qtext(row.trajectory_time), row.margins, _qtext(row.compute, 2),
            _num(row.path_length), _int(row.expanded), _num(row.memory, 0), fails]


RANK_HEAD = ("rank", "planner", "success", "mean place", "fastest in",
             "travel time vs best", "median compute time s")


def _rank_cells(i: int, d: dict[str, Any]) -> list[str]:
    return [str(i), d["planner"],
            rate_with_interval(d["successes"], d["runs"]).text(),
            f"{d['mean_rank']:.2f}", f"{d['fastest_in']} of {d['experiments']}",
            "–" if d["travel_vs_best"] is None else f"{d['travel_vs_best']:.2f}×",
            _num(d["median_compute_s"], 2)]


def _md_table(head: tuple[str, ...] | list[str], rows: list[list[str]]) -> str:
    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    lines = ["| " + " | ".join(esc(h) for h in head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def headline_markdown(data: CampaignData) -> str:
    """The headline: success and median travel / compute time per scenario variant and
    planner, then the cross-scenario ranking (Markdown)."""
    planners = data.planners
    rows = []
    for exp in data.experiments:
        cells = [exp.title]
        by = {r.planner: r for r in exp.rows}
        for p in planners:
            r = by.get(p)
            if r is None or not r.runs:
                cells.append("–")
                continue
            t, c = r.travel, r.compute
            cells.append(f"{len(r.ok)}/{r.runs} · {_num(t[0] if t else None)} s · "
                         f"{_num(c[0] if c else None, 1)} s")
        rows.append(cells)
    head = ["scenario [variant]"] + planners
    out = ["Each cell: successful (drivable) runs / runs · median re-simulated travel time "
           "of the successful runs · median compute time.", "", _md_table(head, rows), "",
           _md_table(RANK_HEAD, [_rank_cells(i, d) for i, d in
                                 enumerate(ranking(data), start=1)])]
    return "\n".join(out)


def _meta_line(data: CampaignData) -> str:
    meta = data.meta
    versions = json.loads(meta.get("versions", "{}"))
    created = float(meta.get("created_at", "0") or 0)
    finished = [r.get("finished_at") for r in data.records if r.get("finished_at")]
    last = max(finished) if finished else created
    errors = sum(1 for r in data.records if r.get("status") == "error")
    cpu = _cpu_model(meta.get("cpu_info", ""))
    return (f"campaign id {meta.get('fingerprint', '?')[:16]} · {len(data.records)} of "
            f"{len(data.specs)} runs recorded{f' ({errors} errored)' if errors else ''} · "
            f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(created))} to "
            f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(last))} · host "
            f"{meta.get('host', '?')}{f' ({cpu})' if cpu else ''} · ompl_terrain "
            f"{versions.get('ompl_terrain', '?')}"
            f"{' (git ' + versions['git'] + ')' if versions.get('git') else ''}, OMPL "
            f"{versions.get('ompl', '?')}")


def _cpu_model(cpu_info: str) -> str:
    model = cpus = ""
    for line in cpu_info.splitlines():
        if ":" not in line:
            continue
        k, v = (s.strip() for s in line.split(":", 1))
        if k in ("Model name", "model name") and not model:
            model = v
        if k == "CPU(s)" and not cpus:
            cpus = v
    return f"{model}, {cpus} CPUs" if model and cpus else model


# --- figures ----------------------------------------------------------------------------------
def _png(fig: Figure, dpi: int = 90) -> str:
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def metrics_figure(exp: Experiment) -> Figure:
    """Box plots of travel time (successful runs) and compute time (all runs), and the
    success rate of every planner."""
    rows = exp.rows
    names = [r.planner for r in rows]
    fig = Figure(figsize=(12.0, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    for ax, title, data in (
            (axes[0], "travel time of successful runs (s)",
             [[r["travel_time_s"] for r in row.ok if r.get("travel_time_s") is not None]
              for row in rows]),
            (axes[1], "compute time (s)",
             [[r["compute_time_s"] for r in row.records
               if r.get("compute_time_s") is not None] for row in rows])):
        ax.boxplot([d if d else [math.nan] for d in data], tick_labels=names)
        for i, d in enumerate(data, start=1):
            if d:
                ax.plot(np.full(len(d), float(i)), d, ".", color="tab:blue", alpha=0.5)
            else:
                ax.text(i, 0.5, "no data", transform=ax.get_xaxis_transform(),
                        ha="center", va="center", color="grey", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
        ax.tick_params(axis="x", labelrotation=20, labelsize=8)
    rates = [(r.success_rate or 0.0) * 100 for r in rows]
    bars = axes[2].bar(names, rates, color="tab:green")
    axes[2].bar_label(bars, labels=[f"{len(r.ok)}/{r.runs}" for r in rows], fontsize=8)
    axes[2].set_ylim(0, 110)
    axes[2].set_title("success rate (%)", fontsize=10)
    axes[2].tick_params(axis="x", labelrotation=20, labelsize=8)
    axes[2].grid(alpha=0.3, axis="y")
    fig.suptitle(exp.title, fontsize=11)
    return fig


def paths_figure(exp: Experiment) -> tuple[Figure | None, str]:
    """The best path of every planner over the hillshade, and a caption (the figure is None
    when the terrain cannot be built here)."""
    from ompl_terrain.bench.worker import scenario_from_text
    from ompl_terrain.outputs.figures import path_figure
    from ompl_terrain.run.result import PlanResult

    spec = exp.specs[0]
    try:
        scenario = scenario_from_text(spec.scenario_text, spec.scenario_path)
        case = scenario.case(exp.variant)
        terrain = scenario.terrain()
    except Exception as exc:
        return None, f"paths not drawn: the terrain cannot be built here ({exc})"
    results = []
    missing = []
    for row in exp.rows:
        best = row.best()
        if best is None:
            missing.append(row.planner)
            continue
        p = best["path"]
        results.append(PlanResult(
            planner=row.planner, seed=best.get("seed"), status=best.get("status", "?"),
            reason=best.get("reason", ""), planner_status=best.get("planner_status", ""),
            compute_time_s=best.get("compute_time_s") or 0.0,
            time_limit_s=best.get("time_limit_s") or 0.0,
            x=np.asarray(p["x"], dtype=float), y=np.asarray(p["y"], dtype=float),
            v=np.asarray(p.get("v") or [0.0] * len(p["x"]), dtype=float)))
    fig = path_figure(terrain, results, start=case.start, goal=case.goal[:2],
                      colour_by_speed=False, title=f"{exp.title}: fastest path of each planner")
    caption = "Fastest successful run of each planner (" + ", ".join(
        f"{r.planner}: seed {r.seed}" for r in results) + ")"
    if missing:
        caption += f"; no successful path: {', '.join(missing)}"
    return fig, caption + "."


# --- documents --------------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:2em auto;
max-width:1250px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}
th,td{border:1px solid #bbb;padding:.3em .6em;text-align:right;vertical-align:top}
th{background:#eef}td:first-child,th:first-child{text-align:left}
td.fail{text-align:left;font-size:.85em;color:#555;max-width:24em}
.meta{color:#555;font-size:.9em}figure{margin:1em 0}figcaption{color:#555;font-size:.85em}
img{max-width:100%;height:auto;border:1px solid #ddd}
"""
_JS = """
(function () {
  function check() {
    var imgs = Array.prototype.slice.call(document.images);
    var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; });
    document.body.setAttribute('data-images-total', String(imgs.length));
    document.body.setAttribute('data-images-decoded', String(ok.length));
    document.body.setAttribute('data-report-ready',
                               ok.length === imgs.length ? 'ok' : 'broken');
  }
  if (document.readyState === 'complete') { check(); }
  else { window.addEventListener('load', check); }
})();
"""


def _html_table(head: tuple[str, ...] | list[str], rows: list[list[str]], cls: str,
                fail_col: int | None = None) -> str:
    e = html.escape
    out = [f'<table class="{cls}"><thead><tr>' + "".join(f"<th>{e(h)}</th>" for h in head)
           + "</tr></thead><tbody>"]
    for r in rows:
        cells = []
        for i, c in enumerate(r):
            attr = ' class="fail"' if i == fail_col else ""
            cells.append(f"<td{attr}>{e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _img(b64: str, alt: str, caption: str) -> str:
    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def render(data: CampaignData, *, figures: bool = True) -> tuple[str, str]:
    """(HTML, Markdown) of the report."""
    e = html.escape
    name = data.meta.get("name", "campaign")
    meta_line = _meta_line(data)
    rank = ranking(data)
    rank_rows = [_rank_cells(i, d) for i, d in enumerate(rank, start=1)]
    h = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
         '<meta name="viewport" content="width=device-width, initial-scale=1">',
         f"<title>ompl_terrain benchmark: {e(name)}</title><style>{_CSS}</style></head>",
         '<body data-report-ready="pending">',
         f"<h1>Benchmark campaign {e(name)}</h1>", f'<p class="meta">{e(meta_line)}</p>',
         "<h2 id=\"summary\">Planners across scenarios</h2>",
         "<p>Success is a drivable run: its path found and re-simulated into the goal, and its "
         "trajectory through the closed-loop check (reached the goal within the cross-track "
         "and envelope limits); the found rate is beside it. Rates carry a 95 % Wilson "
         "interval. In each scenario variant planners are placed by success rate, then median "
         "re-simulated travel time of their successful runs (ties share the average place); "
         "<em>mean place</em> averages that over the variants, <em>fastest in</em> counts "
         "the variants where a planner's median travel time is the lowest, <em>travel time "
         "vs best</em> is the median ratio to the lowest median travel time over the "
         "variants it solved.</p>",
         _html_table(RANK_HEAD, rank_rows, "ranking")]
    md = [f"# Benchmark campaign {name}", "", meta_line, "", "## Headline", "",
          headline_markdown(data), ""]
    for exp in data.experiments:
        anchor = "exp-" + "".join(ch if ch.isalnum() else "-" for ch in exp.name)
        rows = [_row_cells(r) for r in exp.ranked()]
        limits = sorted({s.time_limit_s for s in exp.specs})
        info = (f"{len(exp.specs)} runs planned; time limit "
                f"{', '.join(f'{t:g}' for t in limits)} s per run; seeds "
                f"{min(s.seed for s in exp.specs)}–{max(s.seed for s in exp.specs)}")
        h += [f'<h2 id="{e(anchor)}">{e(exp.title)}</h2>', f'<p class="meta">{e(info)}</p>',
              _html_table(TABLE_HEAD, rows, "planners", fail_col=len(TABLE_HEAD) - 1)]
        md += [f"## {exp.title}", "", info, "", _md_table(TABLE_HEAD, rows), ""]
        if figures and any(r.runs for r in exp.rows):
            h.append(_img(_png(metrics_figure(exp)), f"{exp.title}: metrics",
                          "Travel time (successful runs) and compute time (all runs) per "
                          "planner, and success rate."))
            fig, caption = paths_figure(exp)
            if fig is not None:
                h.append(_img(_png(fig), f"{exp.title}: paths", caption))
            else:
                h.append(f"<p class=\"meta\">{e(caption)}</p>")
    h += ["<h2>Files</h2>", "<p>results.db (every run, SQLite), ompl/*.log (OMPL benchmark "
          "logs), planner_arena.db (load in Planner Arena), report.md.</p>",
          f"<script>{_JS}</script>", "</body></html>"]
    md += ["Files: `results.db` (every run), `ompl/*.log` (OMPL benchmark logs), "
           "`planner_arena.db` (Planner Arena), `report.html` (figures).", ""]
    return "\n".join(h) + "\n", "\n".join(md)


def write_report(out_dir: str | Path, *, figures: bool = True) -> tuple[Path, Path]:
    """Write ``DIR/report.html`` and ``DIR/report.md`` from ``DIR/results.db``."""
    out_dir = Path(out_dir)
    data = load_campaign(out_dir)
    page, md = render(data, figures=figures)
    html_path, md_path = out_dir / HTML_FILE, out_dir / MD_FILE
    for path, text in ((html_path, page), (md_path, md)):
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    return html_path, md_path
