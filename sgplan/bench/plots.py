"""The paper's figures from a results database, as PNG images (the command writes them as one set).

- panel A (scale suite): direct against relaxed solve time per trial, log-log, the y = x line,
  one colour per map, hollow markers for the Inspection variant; a failure sits at its limit.
- panel B (complexity suite): median time against unique goal symbols, one line per encoding,
  the crossover marked.
- the obstruction table (obstruction suite).
- scale-xl: median time per goal against places, log-log, cold and warm.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from sgplan.bench.canvas import figure, plain_log_ticks, png
from sgplan.bench.report import SYMBOL_BIN, crossover, obstruction_table, paired_times, solve_time, symbol_curves

Row = Mapping[str, Any]


def panel_a(rows: Sequence[Row]) -> bytes:
    fig = figure((5.5, 5))
    ax = fig.add_subplot()
    pairs = paired_times(rows)
    maps = sorted({a["map"] for a, _ in pairs})
    colours = {m: f"C{i}" for i, m in enumerate(maps)}
    for a, b in pairs:
        hollow = a["setting"] == "inspection"
        ax.scatter(solve_time(a), solve_time(b), s=30, marker="o" if b["status"] == "solved" else "x",
                   facecolors="none" if hollow else colours[a["map"]], edgecolors=colours[a["map"]])
    for m in maps:
        ax.scatter([], [], color=colours[m], label=m)
    ax.scatter([], [], facecolors="none", edgecolors="k", label="Inspection goals")
    ax.scatter([], [], marker="x", color="k", label="direct failed (at limit)")
    times = [t for a, b in pairs for t in (solve_time(a), solve_time(b)) if t > 0] or [0.1, 1.0]
    lo, hi = min(times) / 2, max(times) * 2
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="y = x")
    ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi), xlabel="relaxed: solve time [s]",
           ylabel="direct: solve time [s]", title="A: direct vs relaxed, per trial")
    plain_log_ticks(ax.xaxis, ax.yaxis)
    ax.legend(fontsize=7, loc="upper left")
    return png(fig)


def panel_b(rows: Sequence[Row]) -> bytes:
    fig = figure((5.5, 4))
    ax = fig.add_subplot()
    for i, (enc, curve) in enumerate(sorted(symbol_curves(rows).items())):
        xs = sorted(curve)
        ax.plot(xs, [curve[x] for x in xs], marker="o", ms=3, label=enc, color=f"C{i}", ls="--" if enc == "auto" else "-")
    x = crossover(rows)
    if x is not None:
        ax.axvline(x, color="grey", ls=":", lw=1)
        ax.annotate(f"crossover ≈ {x:g}", (x, ax.get_ylim()[1]), textcoords="offset points", xytext=(4, -12), fontsize=8)
    ax.set(yscale="log", xlabel=f"unique symbols in the goal (nearest multiple of {SYMBOL_BIN})", ylabel="median solve time [s]",
           title="B: time against goal complexity (10x10 grid)")
    from matplotlib.ticker import FuncFormatter

    for fmt in (ax.yaxis.set_major_formatter, ax.yaxis.set_minor_formatter):
        fmt(FuncFormatter(lambda v, _pos: f"{v:g}"))  # the range is within a decade or two
    ax.legend(fontsize=8)
    return png(fig)


def obstruction_figure(rows: Sequence[Row]) -> bytes:
    data = obstruction_table(rows)
    fig = figure((6.5, 1.2 + 0.35 * len(data)))
    ax = fig.add_subplot()
    ax.axis("off")
    cells = [[d["setting"], f"{d['solved']}/{d['trials']}", str(d["with_inspection"]),
              "-" if d["objects_added_mean"] is None else f"{d['objects_added_mean']:.1f} (max {d['objects_added_max']})",
              "-" if d["median_s"] is None else f"{d['median_s']:.2f}"] for d in data]
    table = ax.table(cellText=cells, colLabels=["setting", "solved", "with inspection", "objects added", "median s"], loc="center")
    table.scale(1, 1.4)
    ax.set_title("Obstruction: 13 suspicious barrels, each closing a road")
    return png(fig)


def _xl_points(rows: Sequence[Row], setting: str, kitti: bool) -> list[tuple[int, float, str]]:
    """(places, median seconds, map) per map: cold is the whole fresh process (as `sgplan solve`),
    warm the solve alone with the scene's structures held."""
    from statistics import median

    times: dict[tuple[int, str], list[float]] = {}
    for r in rows:
        metrics = r.get("metrics") or {}
        places = (json.loads(metrics) if isinstance(metrics, str) else metrics).get("places")  # stored as JSON text
        if r["setting"] == setting and r["status"] == "solved" and places and r["map"].startswith("kitti") == kitti:
            times.setdefault((int(places), r["map"]), []).append(float(r["wall_s"]) if setting == "cold" else solve_time(r))
    return [(n, median(ts), m) for (n, m), ts in sorted(times.items())]


def scale_xl_figure(rows: Sequence[Row]) -> bytes:
    """Median solve time against places, log-log: kitti maps as lines, real graphs as markers."""
    fig = figure((6.5, 4.8))
    ax = fig.add_subplot()
    for setting, colour in (("cold", "C0"), ("warm", "C1")):
        line = _xl_points(rows, setting, kitti=True)
        ax.plot([n for n, _t, _m in line], [t for _n, t, _m in line], "o-", color=colour, label=f"kitti, {setting}")
        real = _xl_points(rows, setting, kitti=False)
        ax.scatter([n for n, _t, _m in real], [t for _n, t, _m in real], marker="s", facecolors="none", edgecolors=colour,
                   label=f"real graphs, {setting}")
        for n, t, m in real if setting == "cold" else ():
            ax.annotate(m, (n, t), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xscale="log", yscale="log", xlabel="places", ylabel="median time per goal [s]",
           title="scale-xl: (2,2) visit/avoid goals, cold process vs warm solve")
    plain_log_ticks(ax.xaxis, ax.yaxis)
    ax.legend(fontsize=7, loc="lower right")
    return png(fig)


def _replan_figure(rows: Sequence[Row]) -> bytes:
    from sgplan.bench.replan_report import replan_figure

    return replan_figure(rows)


def figures(rows: Sequence[Row]) -> dict[str, bytes]:
    """File name -> PNG of every figure whose suite has rows."""
    by_suite: dict[str, list[Row]] = {}
    for r in rows:
        by_suite.setdefault(r["suite"], []).append(r)
    draw = {"panel_a_scale.png": ("scale", panel_a), "panel_a_real.png": ("real", panel_a),
            "panel_b_complexity.png": ("complexity", panel_b), "obstruction.png": ("obstruction", obstruction_figure),
            "scale_xl.png": ("scale-xl", scale_xl_figure), "replan.png": ("replan", _replan_figure)}
    return {name: fn(by_suite[suite]) for name, (suite, fn) in draw.items() if by_suite.get(suite)}
