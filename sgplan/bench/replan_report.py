"""The replan suite's tables and figure: events (repair against a fresh solve, side by side) and
episodes (executed steps valid, goal met), with the issue's acceptance figures as text lines."""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from sgplan.bench.replan_events import KINDS, TASK_KEPT

Row = Mapping[str, Any]
FAST_MAPS = ("city", "kitti100")  # where a repair that keeps the plan must answer in 20 ms


def metrics(r: Row) -> dict[str, Any]:
    m = r.get("metrics") or {}
    return json.loads(m) if isinstance(m, str) else dict(m)


def _median(xs: Iterable[float]) -> float | None:
    xs = list(xs)
    return statistics.median(xs) if xs else None


def _ms(v: float | None) -> float | None:
    return None if v is None else 1000.0 * v


def split(rows: Sequence[Row]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(events, episodes), each a row's columns with its metrics merged in."""
    events, episodes = [], []
    for r in rows:
        d = {**r, **metrics(r)}
        (episodes if r["setting"] == "episode" else events).append(d)
    return events, episodes


def kept_plan(e: Mapping[str, Any]) -> bool:
    """A repair that kept the remaining steps as they were: every remaining action kept, none
    refined, no planner call."""
    return e["repair_status"] == "solved" and not e.get("replanned") and not e.get("refined") and not e.get("planner_calls") \
        and e.get("kept") == e.get("remaining_actions")


def _stable(es: Sequence[Mapping[str, Any]]) -> float | None:
    """Remaining actions kept or refined, over all the remaining actions of these events."""
    total = sum(e.get("remaining_actions") or 0 for e in es if e["repair_status"] == "solved")
    kept = sum((e.get("kept") or 0) + (e.get("refined") or 0) for e in es if e["repair_status"] == "solved")
    return kept / total if total else None


def event_table(events: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per map and event kind: how repair and a fresh solve of the same problem compare."""
    by: dict[tuple[str, str], list[Mapping[str, Any]]] = defaultdict(list)
    for e in events:
        by[(e["map"], e["setting"])].append(e)
    order = {k: i for i, k in enumerate(KINDS)}
    out = []
    for (m, kind), es in sorted(by.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99))):
        rep, fresh = _median(e["repair_s"] for e in es), _median(e["fresh_s"] for e in es)
        out.append({"map": m, "event": kind, "events": len(es),
                    "repair_solved": sum(e["repair_status"] == "solved" for e in es),
                    "fresh_solved": sum(e["fresh_status"] == "solved" for e in es),
                    "kept_plan": sum(kept_plan(e) for e in es), "kept_plan_ms": _ms(_median(e["repair_s"] for e in es if kept_plan(e))),
                    "repair_ms": _ms(rep), "fresh_ms": _ms(fresh), "repair/fresh": rep / fresh if rep is not None and fresh else None,
                    "kept+refined": _stable(es), "replanned": sum(bool(e.get("replanned")) for e in es),
                    "repair_calls": sum(e.get("planner_calls") or 0 for e in es), "fresh_calls": sum(e.get("fresh_calls") or 0 for e in es),
                    "update_ms": _ms(_median(e["update_s"] for e in es))})
    return out


def episode_table(episodes: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per map: episodes run, steps executed and valid, goal met."""
    by: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for e in episodes:
        by[e["map"]].append(e)
    out = []
    for m, es in sorted(by.items()):
        ran = [e for e in es if e["status"] in ("goal-met", "goal-missed", "stopped")]
        fair = [e for e in ran if e.get("fresh_solved_every_event")]
        out.append({"map": m, "episodes": len(ran), "not_run": len(es) - len(ran), "events": sum(e.get("events") or 0 for e in ran),
                    "steps": sum(e.get("steps") or 0 for e in ran), "invalid_steps": sum(e.get("invalid_steps") or 0 for e in ran),
                    "goal_met": sum(e["status"] == "goal-met" for e in ran), "fresh_always_solved": len(fair),
                    "met_there": sum(e["status"] == "goal-met" for e in fair), "stopped": sum(e["status"] == "stopped" for e in ran),
                    "invalid_plans": sum(e.get("invalid_plans") or 0 for e in ran)})
    return out


def acceptance(events: Sequence[Mapping[str, Any]], episodes: Sequence[Mapping[str, Any]]) -> list[str]:
    """The issue's acceptance figures, one line each."""
    ran = [e for e in episodes if e["status"] in ("goal-met", "goal-missed", "stopped")]
    fair = [e for e in ran if e.get("fresh_solved_every_event")]
    lost = [e for e in events if e["repair_status"] != "solved" and e["fresh_status"] == "solved"]
    rep, fresh = _median(e["repair_s"] for e in events), _median(e["fresh_s"] for e in events)
    skipped = defaultdict(int)
    for e in episodes:
        if e not in ran:
            skipped[e["status"]] += 1
    out = [f"episodes: {len(ran)} run (not run: {', '.join(f'{k} {v}' for k, v in sorted(skipped.items())) or 'none'}); "
           f"executed steps invalid: {sum(e.get('invalid_steps') or 0 for e in ran)} of {sum(e.get('steps') or 0 for e in ran)}",
           f"goal met in {sum(e['status'] == 'goal-met' for e in fair)} of the {len(fair)} episodes whose fresh solve solved at every event",
           f"repair not solved where the fresh solve solved: {len(lost)} of {len(events)} events; "
           f"invalid plans: {sum(e.get('invalid_plans') or 0 for e in ran)}",
           f"median repair {_fmt_ms(rep)} against fresh {_fmt_ms(fresh)} over all events: "
           f"ratio {rep / fresh:.3f}" if rep is not None and fresh else "no events"]
    for m in FAST_MAPS:
        kept = [e["repair_s"] for e in events if e["map"] == m and kept_plan(e)]
        out.append(f"{m}: repair that keeps the plan (no planner call), median {_fmt_ms(_median(kept))} over {len(kept)} events")
    stable = [e for e in events if e["setting"] in TASK_KEPT]
    share = _stable(stable)
    out.append(f"{', '.join(TASK_KEPT)}: remaining actions kept or refined "
               f"{'-' if share is None else f'{100 * share:.1f}%'} over {len(stable)} events")
    return out


def _fmt_ms(v: float | None) -> str:
    return "-" if v is None else f"{1000 * v:.1f} ms"


def replan_figure(rows: Sequence[Row]) -> bytes:
    """Repair against fresh-solve time per event, log-log, one colour per event kind, y = x."""
    from sgplan.bench.canvas import figure, plain_log_ticks, png

    events, _ = split(rows)
    fig = figure((6.0, 5.2))
    ax = fig.add_subplot()
    for i, kind in enumerate(KINDS):
        es = [e for e in events if e["setting"] == kind]
        if es:
            ax.scatter([e["fresh_s"] for e in es], [e["repair_s"] for e in es], s=14, alpha=0.7, color=f"C{i}",
                       marker="o" if kind in TASK_KEPT else "^", label=f"{kind} ({len(es)})")
    ts = [t for e in events for t in (e["fresh_s"], e["repair_s"]) if t and t > 0] or [1e-3, 1.0]
    lo, hi = min(ts) / 2, max(ts) * 2
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="repair = fresh")
    ax.plot([lo, hi], [0.25 * lo, 0.25 * hi], "k:", lw=1, label="repair = fresh / 4")
    ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi), xlabel="fresh solve [s]", ylabel="repair [s]",
           title="replan: repair vs fresh solve of the same problem, per event")
    plain_log_ticks(ax.xaxis, ax.yaxis)
    ax.legend(fontsize=7, loc="upper left")
    return png(fig)
