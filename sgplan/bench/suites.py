"""The paper's experiments as suites of trials, each in a quick and a full size.

- scale: relaxed vs direct over maps of growing size, (3,3) visit/avoid goals from several
  starts, and an Inspection variant whose goals may ask for `Safe` (panel A).
- complexity: the 10x10 grid, goals of N clauses of K literals, relaxed, direct and auto; time
  against the number of unique goal symbols (panel B).
- obstruction: the KITTI-like road network with 13 barrels that each close a road, 20 goals
  each `(VisitedPlace P)` or `(Safe O)`; object settings none (no object is suspicious), all
  (every suspicious object in the task from the start) and incremental.
- real: scene graphs built from perception (tests/data/real), sampled goals, both encodings.
- scale-xl: kitti maps up to 179,512 places and the real graphs, cold and warm solves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sgplan.bench.maps import prepare, start_points
from sgplan.bench.trial import Trial
from sgplan.errors import InputError
from sgplan.goals import SAFE, Formula, format_goal, visited
from sgplan.bench.sampler import KINDS, sample_goal
from sgplan.problem import Problem, load_problem

ENCODINGS = ("relaxed", "direct")
VISIT_AVOID = ("visit", "avoid")


@dataclass(frozen=True)
class Context:
    maps_dir: Path  # where map problem files are written
    real_dir: Path  # the real scene graphs
    time_limit: float
    quick: bool


def _sampled(ctx: Context, suite: str, map_name: str, setting: str, encodings: Sequence[str], seeds: int,
             clauses: int, literals: int, kinds: Sequence[str] = VISIT_AVOID) -> list[Trial]:
    """Trials of sampled goals: seed s picks the start (among clear places) and the goal."""
    path = prepare(map_name, ctx.maps_dir, ctx.real_dir)
    prob = load_problem(path)
    starts = start_points(prob.scene, dict(prob.suspicious), seeds, seed=0)
    out = []
    for seed, start in enumerate(starts):
        place = prob.scene.place_at(*start)
        assert place is not None
        goal = format_goal(sample_goal(prob.scene, prob.suspicious, place.id, clauses, literals, seed, kinds=kinds))
        out += [Trial(suite, map_name, enc, setting, seed, goal, str(path), tuple(start), clauses=clauses, literals=literals,
                      time_limit=ctx.time_limit) for enc in encodings]
    return out


def scale(ctx: Context) -> list[Trial]:
    maps = ("alley", "grid10", "office") if ctx.quick else ("alley", "grid10", "office", "city")
    inspect_maps = ("office",) if ctx.quick else ("alley", "office", "city")
    seeds = 1 if ctx.quick else 5
    trials = [t for m in maps for t in _sampled(ctx, "scale", m, "visit-avoid", ENCODINGS, seeds, 3, 3)]
    trials += [t for m in inspect_maps for t in _sampled(ctx, "scale", m, "inspection", ENCODINGS, seeds, 3, 3, KINDS)]
    return trials


def complexity(ctx: Context) -> list[Trial]:
    ks = (5,) if ctx.quick else (5, 10)
    ns = (1, 3) if ctx.quick else (1, 2, 3, 4, 5)
    seeds = 1 if ctx.quick else 3
    return [t for k in ks for n in ns
            for t in _sampled(ctx, "complexity", "grid10", f"N={n},K={k}", (*ENCODINGS, "auto"), seeds, n, k)]


def obstruction_goals(prob: Problem, count: int, seed: int = 0) -> list[Formula]:
    """`count` goals, each one literal: (Safe O) for a barrel every fourth goal, else
    (VisitedPlace P) for a road place other than the start's."""
    from sgplan.goals import safe

    rng = np.random.default_rng(seed)
    places = [p for p in prob.scene.reachable(prob.start_place.id) if p != prob.start_place.id]
    barrels = sorted(prob.suspicious)
    return [safe(barrels[int(rng.integers(len(barrels)))]) if i % 4 == 3 else visited(places[int(rng.integers(len(places)))])
            for i in range(count)]


# setting -> (solver object mode, whether the barrels are suspicious)
OBSTRUCTION_SETTINGS = {"none": ("incremental", False), "all": ("all", True), "incremental": ("incremental", True)}


def obstruction(ctx: Context) -> list[Trial]:
    map_name = "kitti-small" if ctx.quick else "kitti"
    path = prepare(map_name, ctx.maps_dir, ctx.real_dir)
    prob = load_problem(path)
    trials = []
    for seed, goal in enumerate(obstruction_goals(prob, 3 if ctx.quick else 20)):
        for setting, (objects, suspicious) in OBSTRUCTION_SETTINGS.items():
            g = goal
            if not suspicious and goal.pred == SAFE:  # type: ignore[union-attr]
                # nothing is suspicious, so nothing can be inspected: go to the barrel instead
                g = visited(prob.scene.object_index[goal.args[0]].place)  # type: ignore[union-attr, arg-type]
            trials.append(Trial("obstruction", map_name, "relaxed", setting, seed, format_goal(g), str(path), None,
                                objects=objects, suspicious=suspicious, clauses=1, literals=1, time_limit=ctx.time_limit))
    return trials


def real(ctx: Context) -> list[Trial]:
    maps = ("apartment",) if ctx.quick else ("apartment", "mp3d", "b45", "uhumans2")
    seeds = 1 if ctx.quick else 5
    return [t for m in maps for t in _sampled(ctx, "real", m, "visit-avoid", ENCODINGS, seeds, 2 if ctx.quick else 3, 3)]


SCALE_XL_MAPS = ("kitti10", "kitti25", "kitti50", "kitti100", "kitti160", "apartment", "mp3d", "b45", "uhumans2")
XL_SETTINGS = ("cold", "warm")  # warm: the scene's SceneContext is built before the solve (trial.py)


def scale_xl(ctx: Context) -> list[Trial]:
    """Beyond the paper: kitti maps of 10 to 160 junctions a side (712 to 179,512 places) and the
    real graphs, (2,2) visit/avoid goals from two clear starts, barrels plain obstacles; each goal
    solved cold (a fresh process, as `sgplan solve`) and warm (the scene's structures built)."""
    maps = ("kitti10", "kitti25", "apartment") if ctx.quick else SCALE_XL_MAPS
    seeds = 1 if ctx.quick else 2
    return [replace(t, suspicious=False) for m in maps for setting in XL_SETTINGS
            for t in _sampled(ctx, "scale-xl", m, setting, ("relaxed",), seeds, 2, 2)]


SUITES: dict[str, Callable[[Context], list[Trial]]] = {
    "scale": scale, "complexity": complexity, "obstruction": obstruction, "real": real, "scale-xl": scale_xl,
}


def trials_of(suite: str, ctx: Context) -> list[Trial]:
    if suite not in SUITES:
        raise InputError(f"unknown suite {suite!r} (known: {', '.join(SUITES)})")
    return SUITES[suite](ctx)
