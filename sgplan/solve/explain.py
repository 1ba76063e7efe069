"""Finding the reasons a solve ends without a plan, before planning: goal places that fixed
objects cover, and goal clauses whose places the avoided places cut off from the start.

The reason types are the plan format's (`sgplan.explanation`); they are re-exported here for the
solver's stages. A clause number is a position in the DNF of the goal (regions expanded).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping

from sgplan.compile import CompiledTask, Feedback
from sgplan.explanation import (
    Blocked,
    Covered,
    Cut,
    NoPose,
    Reason,
    Timeout,
    UnsolvableTask,
    Violated,
)
from sgplan.goals import (
    Atom,
    Clauses,
    Formula,
    Lit,
    NormalFormTooLarge,
    atoms_of,
    to_dnf,
    visited,
)
from sgplan.space import obstacles_near
from sgplan.motion.streams import free_part
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph
from sgplan.solve.consistency import DNF_LIMIT

__all__ = ["Blocked", "Covered", "Cut", "NoPose", "Reason", "Timeout", "UnsolvableTask", "Violated",
           "clause_of", "clause_places", "covered_places", "cut_between", "dnf", "learnt_facts", "unreachable_reasons"]


def visit_target(atom: Atom) -> str | None:
    """The place a `VisitedPlace` atom names; None for every other atom."""
    return atom.args[0] if len(atom.args) == 1 and atom == visited(atom.args[0]) else None


def dnf(goal: Formula) -> Clauses | None:
    """The goal's DNF terms, numbered as reasons number clauses; None when too large to build."""
    try:
        return to_dnf(goal, limit=DNF_LIMIT)
    except NormalFormTooLarge:
        return None


def clause_places(term: Iterable[Lit]) -> tuple[set[str], set[str]]:
    """The places a DNF term asks to visit, and those it asks to avoid."""
    lits = [(lit.positive, p) for lit in term if (p := visit_target(lit.atom)) is not None]
    return {p for pos, p in lits if pos}, {p for pos, p in lits if not pos}


def covered_places(problem: Problem, goal: Formula) -> dict[str, Covered]:
    """The goal's places that fixed objects (and the mesh) cover entirely, with what covers them:
    the robot's centre can never enter them (movable objects can be moved away, so they do not
    count)."""
    scene, robot = problem.scene, problem.robot
    out: dict[str, Covered] = {}
    for place in sorted({p for a in atoms_of(goal) if (p := visit_target(a)) is not None}):
        poly = scene.place_index[place].polygon
        if not (scene.objects_intersecting(poly, robot.radius) or len(scene.mesh_obstacles)):
            continue
        movable = frozenset(problem.movable)
        if free_part(scene, robot, poly, carried=movable).is_empty:
            obs = obstacles_near(scene, robot, poly, movable)
            objects = tuple(sorted({o.id for o in obs if not o.fixed}))
            mesh = any(o.fixed for o in obs)
            what = " and ".join(x for x in (", ".join(objects), "the mesh" if mesh else "") if x)
            out[place] = Covered(place, objects, mesh, f"{place} is covered by {what}: no free spot for the robot")
    return out


def _border(scene: SceneGraph, source: str, target: str, avoid: Collection[str]) -> set[str]:
    """Avoided places that border the part of the place graph `source` reaches without them and
    from which `target` is reachable without re-entering that part. Every path from the source
    to the target enters one of them right after its last step in that part: they are a cut."""
    pos = scene.place_position
    inside = scene.reach(source, avoid=avoid)  # a mask over the places
    near = scene.next_to(inside)  # traversable places only
    border = {a for a in avoid if a in pos and near[pos[a]]}
    if inside[pos[target]] or not border:
        return set()
    far = scene.reach(target, avoid=inside)
    return {a for a in border if far[pos[a]]}


def cut_between(scene: SceneGraph, start: str, target: str, avoid: Collection[str]) -> tuple[str, ...]:
    """Avoided places that separate `start` from `target`: the smaller of the cuts on the
    start's side and on the target's side; empty when no path exists even through them."""
    if start in avoid:
        return (start,)
    if target in avoid:
        return (target,)
    if not scene.place_index[target].traversable:
        return ()
    cuts = [_border(scene, start, target, avoid), _border(scene, target, start, avoid)]
    return tuple(sorted(min(cuts, key=lambda c: (len(c), sorted(c)))))


def unreachable_reasons(terms: Clauses, problem: Problem, covered: Mapping[str, Covered],
                        at_start: Collection[str]) -> tuple[Reason, ...]:
    """Why each DNF term cannot hold: an avoided place the progress visited (`violated`) or the
    robot starts in, a goal place that is covered, or a goal place the avoided places cut off
    (terms that can hold give no reason)."""
    scene, start = problem.scene, problem.start_place.id
    out: dict[Reason, None] = {}
    before = set(problem.progress.visited)
    for i, term in enumerate(terms):
        visit, avoid = clause_places(term)
        if avoid & before:
            for p in sorted(avoid & before):
                out[Violated(i, p, f"clause {i} avoids {p}, which the robot has already visited")] = None
            continue
        if avoid & set(at_start):
            places = tuple(sorted(avoid & set(at_start)))
            out[Cut(i, None, places, f"clause {i}: the robot starts in the avoided {', '.join(places)}")] = None
            continue
        hidden = [covered[p] for p in sorted(visit) if p in covered]
        out.update(dict.fromkeys(hidden))
        if hidden:
            continue
        reached = scene.reach(start, avoid=avoid, until=visit)  # a mask over the places
        for p in sorted(p for p in visit if not reached[scene.place_position[p]]):
            cut = cut_between(scene, start, p, avoid)
            why = (f"the avoided {', '.join(cut)} separate the start from {p}" if cut
                   else f"no place-graph path leads from the start to {p}")
            out[Cut(i, p, cut, f"clause {i}: {why}")] = None
    return tuple(out)


def clause_of(terms: Clauses | None, true: Collection[Atom]) -> int | None:
    """The first DNF term that holds in the symbolic state `true` (the clause a skeleton works on)."""
    for i, term in enumerate(terms or ()):
        if all((lit.atom in true) == lit.positive for lit in term):
            return i
    return None



def _pose_words(task: CompiledTask, name: str) -> str:
    """A pose symbol in scene ids: `P3`, `start`, `inspect O1`, `grasp O1`, `put O1 in P3`."""
    p = task.poses.get(name.lower())
    if p is None:
        return name
    if p.kind == "start":
        return "start"
    if p.kind == "place":
        return str(p.place)
    return f"{p.kind} {p.object}" + (f" in {p.place}" if p.kind == "put" else "")


MAX_FACTS = 20  # single facts listed per kind; the rest are counted


def _listed(facts: list[str], what: str) -> list[str]:
    return facts if len(facts) <= MAX_FACTS else [*facts[:MAX_FACTS], f"... and {len(facts) - MAX_FACTS} more {what}"]


def learnt_facts(feedback: Feedback, task: CompiledTask, message: str, proofs: Collection[tuple[str, str]] = ()) -> UnsolvableTask:
    """The task planner found no plan for the task that `feedback` made: the learnt facts in
    scene ids, the objects they and the task's extra objects name, and the places of the poses.
    A class of failed motions (`proofs`: the moves shown impossible with only the fixed
    obstacles, each standing for every pose pair across the same parts of free space) is given
    as the move that proved it; a blocker's class as its count."""
    w = lambda q: _pose_words(task, q)  # noqa: E731
    facts = [f"no free spot at {w(q)}" for q in sorted(feedback.dead_poses)]
    facts += [f"{o} occupies {w(q)}" for o, q in sorted(feedback.pose_blockers)]
    shown = sorted((a, b) for a, b in proofs if a < b or (b, a) not in proofs)
    facts += [f"no motion {w(a)} -> {w(b)}, nor between any poses on the two sides" for a, b in shown]
    if not proofs:
        facts += _listed([f"no motion {w(a)} -> {w(b)}" for a, b in sorted(feedback.failed_motions)], "failed motions")
    for o in sorted({o for o, _a, _b in feedback.blocks}):
        mine = sorted((a, b) for oo, a, b in feedback.blocks if oo == o)
        facts += _listed([f"{o} blocks {w(a)} -> {w(b)}" for a, b in mine], f"pose pairs {o} blocks")
    objects = sorted(feedback.objects | {o for o, _a, _b in feedback.blocks} | {o for o, _q in feedback.pose_blockers})
    poses = {q for _o, a, b in feedback.blocks for q in (a, b)} | {q for m in (*shown, *feedback.failed_motions) for q in m}
    poses |= set(feedback.dead_poses) | {q for _o, q in feedback.pose_blockers}
    places = sorted({p.place for q in poses if (p := task.poses.get(q.lower())) is not None and p.place is not None})
    return UnsolvableTask(tuple(facts), objects=tuple(objects), places=tuple(places), message=message)
