"""Tables of a results database: per suite, the numbers the paper reports.

Times are the solver's own (`time_total`: every Fast Downward call, refinement and
verification; not the scene loading nor the process start-up). A trial that did not solve
counts at its time limit where a time is needed (panel A, the auto ratio)."""

from __future__ import annotations

import csv
import io
import statistics
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

from sgplan.bench.db import iter_csv_rows

Row = Mapping[str, Any]


def solve_time(r: Row) -> float:
    """The trial's time; its time limit when it did not solve."""
    if r["status"] == "solved" and r["time_total"] is not None:
        return float(r["time_total"])
    return float(r["time_limit"] or 0.0)


def _median(xs: Iterable[float]) -> float | None:
    xs = list(xs)
    return statistics.median(xs) if xs else None


def _group(rows: Iterable[Row], key: Callable[[Row], Any]) -> dict[Any, list[Row]]:
    out: dict[Any, list[Row]] = defaultdict(list)
    for r in rows:
        out[key(r)].append(r)
    return dict(out)


def encoding_table(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """scale / real: per map, setting and encoding — solved, median solve time and peak."""
    out = []
    for (m, s, e), rs in sorted(_group(rows, lambda r: (r["map"], r["setting"], r["encoding"])).items()):
        solved = [r for r in rs if r["status"] == "solved"]
        out.append({"map": m, "setting": s, "encoding": e, "trials": len(rs), "solved": len(solved),
                    "timeouts": sum(r["status"] == "timeout" for r in rs),
                    "median_s": _median(r["time_total"] for r in solved),
                    "peak_mb": max((r["peak_mb"] for r in rs if r["peak_mb"] is not None), default=None)})
    return out


def paired_times(rows: Sequence[Row], a: str = "relaxed", b: str = "direct") -> list[tuple[Row, Row]]:
    """Trials of encodings `a` and `b` on the same map, setting, seed and goal."""
    by = _group(rows, lambda r: (r["map"], r["setting"], r["seed"], r["goal"]))
    pairs = []
    for rs in by.values():
        ea = [r for r in rs if r["encoding"] == a]
        eb = [r for r in rs if r["encoding"] == b]
        if ea and eb:
            pairs.append((ea[0], eb[0]))
    return pairs


def complexity_table(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """Per (N, K): median time (time limit for a failure) of each encoding, and auto / best."""
    out = []
    cells = _group(rows, lambda r: (r["clauses"], r["literals"]))
    for (n, k), rs in sorted(cells.items()):
        med = {e: _median(solve_time(r) for r in rs if r["encoding"] == e) for e in ("relaxed", "direct", "auto")}
        best = min((v for e, v in med.items() if e != "auto" and v is not None), default=None)
        chosen = [r["chosen_encoding"] for r in rs if r["encoding"] == "auto" and r["chosen_encoding"]]
        choice = _median(_time_of_choice(rs))
        out.append({"N": n, "K": k, "symbols": _median(r["goal_symbols"] for r in rs), "trials": len(rs),
                    "solved": sum(r["status"] == "solved" for r in rs), **{f"{e}_s": v for e, v in med.items()},
                    "auto_over_best": (med["auto"] / best) if med["auto"] is not None and best else None,
                    "choice_over_best": (choice / best) if choice is not None and best else None,
                    "auto_chose": ",".join(f"{c}:{chosen.count(c)}" for c in sorted(set(chosen)))})
    return out


def _time_of_choice(rs: Sequence[Row]) -> list[float]:
    """Per auto trial, the time of the trial of the encoding it chose on the same goal: the
    choice's cost measured in the same run as the alternative (auto's own time is one more
    solve, at another moment of a shared machine)."""
    by = {(r["seed"], r["goal"], r["encoding"]): r for r in rs}
    return [solve_time(by[(r["seed"], r["goal"], r["chosen_encoding"])]) for r in rs
            if r["encoding"] == "auto" and (r["seed"], r["goal"], r["chosen_encoding"]) in by]


def crossover(rows: Sequence[Row]) -> float | None:
    """Unique goal symbols from which the relaxed median exceeds the direct median for good."""
    curve = symbol_curves(rows)
    rel, dire = curve.get("relaxed", {}), curve.get("direct", {})
    xs = sorted(set(rel) & set(dire))
    below = [x for x in xs if rel[x] <= dire[x]]
    above = [x for x in xs if x > max(below, default=-1) and rel[x] > dire[x]]
    return float(above[0]) if above and below else None


SYMBOL_BIN = 5  # goals are binned by unique symbols (nearest multiple) so that each point has several trials


def symbol_curves(rows: Sequence[Row]) -> dict[str, dict[int, float]]:
    """encoding -> {unique goal symbols, binned: median time}."""
    out: dict[str, dict[int, float]] = {}
    binned = _group(rows, lambda r: (r["encoding"], SYMBOL_BIN * round(r["goal_symbols"] / SYMBOL_BIN)))
    for (e, n), rs in binned.items():
        out.setdefault(e, {})[int(n)] = statistics.median(solve_time(r) for r in rs)
    return out


def obstruction_table(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """Per setting: solved of all trials, how many plans inspect, objects added per trial."""
    order = {"none": 0, "all": 1, "incremental": 2}
    out = []
    for s, rs in sorted(_group(rows, lambda r: r["setting"]).items(), key=lambda kv: order.get(kv[0], 9)):
        solved = [r for r in rs if r["status"] == "solved"]
        added = [r["objects_added"] for r in rs if r["objects_added"] is not None]
        out.append({"setting": s, "trials": len(rs), "solved": len(solved),
                    "with_inspection": sum((r["inspections"] or 0) > 0 for r in solved),
                    "objects_added_mean": statistics.fmean(added) if added else None,
                    "objects_added_max": max(added, default=None),
                    "median_s": _median(r["time_total"] for r in solved),
                    "statuses": ", ".join(f"{k} {len(v)}" for k, v in sorted(_group(rs, lambda r: r["status"]).items()))})
    return out


FORMATS = ("table", "markdown", "csv")


@dataclass(frozen=True)
class Table:
    title: str
    rows: tuple[Mapping[str, Any], ...]


Item = Union[str, Table]  # a line of text, or a table


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def summary(rows: Sequence[Row]) -> list[Item]:
    """The lines and tables of every suite present in `rows`, in the order they are printed."""
    by_suite = _group(rows, lambda r: r["suite"])
    out: list[Item] = [f"{len(rs)} rows measured on {m[0]} with sgplan {m[1]}"
                       for m, rs in sorted(_group(rows, lambda r: (r["machine"], r["sgplan_version"])).items())]
    for suite in ("scale", "real"):
        if suite in by_suite:
            out.append(Table(f"{suite}: relaxed vs direct", tuple(encoding_table(by_suite[suite]))))
    if "complexity" in by_suite:
        out.append(Table("complexity: median time per (N clauses, K literals); failures at the time limit",
                         tuple(complexity_table(by_suite["complexity"]))))
        out.append(f"crossover (relaxed slower than direct from): {_fmt(crossover(by_suite['complexity']))} unique goal symbols")
    if "obstruction" in by_suite:
        out.append(Table("obstruction: 13 barrels that close roads", tuple(obstruction_table(by_suite["obstruction"]))))
    if "replan" in by_suite:
        out += _replan(by_suite["replan"])
    if "components" in by_suite:
        out.append(f"components: {len(by_suite['components'])} measurements (in the CSV)")
    return [i for i in out if not isinstance(i, Table) or i.rows]


def _replan(rows: Sequence[Row]) -> list[Item]:
    from sgplan.bench.replan_report import acceptance, episode_table, event_table, split

    events, episodes = split(rows)
    return [Table("replan: episodes (executed steps checked on the world in force when they ran)", tuple(episode_table(episodes))),
            Table("replan: events, repair against a fresh solve of the same problem (warm, side by side)", tuple(event_table(events))),
            *(f"replan: {line}" for line in acceptance(events, episodes))]


def _rich_table(t: Table) -> Any:
    """Columns as wide as their widest cell and folded rather than cut: rich shortens a cell
    with an ellipsis when the console is narrow, which would cut a number."""
    from rich.table import Table as RichTable

    out = RichTable(title=t.title)
    for col in t.rows[0]:
        width = max(len(col), *(len(_fmt(d[col])) for d in t.rows))
        out.add_column(col, justify="right", overflow="fold", min_width=width)
    for d in t.rows:
        out.add_row(*(_fmt(v) for v in d.values()))
    return out


def print_summary(console: Any, rows: Sequence[Row]) -> None:
    """The rich tables of every suite present in `rows`."""
    for item in summary(rows):
        console.print(_rich_table(item) if isinstance(item, Table) else item, crop=False)


def to_markdown(items: Sequence[Item]) -> str:
    """Text lines as paragraphs, each table under its title as a Markdown table."""
    out: list[str] = []
    for item in items:
        if isinstance(item, str):
            out += [item, ""]
            continue
        cols = list(item.rows[0])
        out += [f"### {item.title}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        out += ["| " + " | ".join(_fmt(d[c]) for c in cols) + " |" for d in item.rows] + [""]
    return "\n".join(out)


def to_csv(items: Sequence[Item]) -> str:
    """One block per table (a `table` column with its title, then its columns, values unrounded),
    a blank line between blocks; each text line a one-cell `note` row."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    notes = [i for i in items if isinstance(i, str)]
    if notes:
        w.writerows([["note"], *([n] for n in notes)])
    for t in (i for i in items if isinstance(i, Table)):
        if buf.tell():
            buf.write("\n")
        w.writerow(["table", *t.rows[0]])
        w.writerows([t.title, *("" if v is None else v for v in d.values())] for d in t.rows)
    return buf.getvalue()


def csv_bytes(rows: Sequence[Row]) -> bytes:
    """One row per trial, as a CSV file's contents."""
    buf = io.StringIO()
    w = csv.writer(buf)
    for line in iter_csv_rows(rows):
        w.writerow(line)
    return buf.getvalue().encode("utf-8")
