"""What the solver learns from a failed refinement: the most general facts that are still sound.

A failure is one move between two sampled poses, but what made it fail usually holds for a whole
class of moves, and learning one pose pair per skeleton took dozens of skeletons (kitti `Safe`
goals, far-object city retrievals). So each failure becomes a class:
- a pose with no free spot: dead for every move into it when fixed obstacles cover it, or closed
  to every move into it until the movable / suspicious objects covering it are moved / inspected
  (`Feedback.dead_poses`, `Feedback.pose_blockers`; the refinement finds them);
- a move between poses in different components of the free space with only the fixed obstacles
  (every movable object moved, every suspicious one inspected) fails for every pose pair across
  those components (`MotionFailed`, or no `Motion` fact), and is a proof;
- an object that blocks one move blocks every pose pair of the task that it alone separates:
  connected with only the fixed obstacles, cut off with the object added (`Blocks`).
Both tests are one labelling of the free-piece graph's components per obstacle set (the fixed
one, and the fixed one plus each blamed object), not one motion query per pose pair.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field

import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.compile import CompiledTask, Feedback, PoseSymbol
from sgplan.motion.blocking import FreeComponents, separated
from sgplan.space import hazard_obstacles, object_obstacle, scene_obstacles
from sgplan.motion.streams import PoseCover, pose_region
from sgplan.problem import Problem
from sgplan.scene import searches
from sgplan.solve.explain import Blocked, NoPose
from sgplan.solve.refine import RefineOutcome

Pair = tuple[str, str]


# Scenes with more places learn single pairs only: the free space of the fixed obstacles is one
# union of every place, paid by a solve's first failure (its cost: docs/performance.md).
MAX_PLACES = 4000


@dataclass
class Classes:
    """The free space of one solve with only the fixed obstacles (key None), and with each blamed
    object added, split into connected parts; built on first use and kept for later failures."""

    problem: Problem
    graphs: dict[str | None, FreeComponents] = field(default_factory=dict)
    regions: dict[tuple, BaseGeometry | None] = field(default_factory=dict)

    @property
    def usable(self) -> bool:
        return len(self.problem.scene.places) <= MAX_PLACES

    def graph(self, obj: str | None) -> FreeComponents:
        got = self.graphs.get(obj)
        if got is None:
            p = self.problem
            if obj is None:
                movable = set(p.movable)
                fixed = [o for o in scene_obstacles(p.scene, p.robot) if o.id not in movable]
                ground = shapely.union_all([pl.polygon for pl in p.scene.places if pl.traversable])
                got = FreeComponents.of(ground, fixed)
            else:
                own = object_obstacle(p.scene.object(obj), p.robot) if obj in p.movable else None
                hz = hazard_obstacles(p.scene, {obj: p.suspicious[obj]}) if obj in p.suspicious else []
                got = self.graph(None).minus([*([own] if own else []), *hz])
            self.graphs[obj] = got
        return got

    def region(self, sym: PoseSymbol) -> BaseGeometry | None:
        key = (sym.kind, sym.place, sym.object)
        if key not in self.regions:
            p = self.problem
            radius = p.suspicious.get(sym.object, 0.0) if sym.object else 0.0
            start = Point(p.robot.start_xy) if sym.kind == "start" else None
            self.regions[key] = start or pose_region(p.scene, p.robot, sym.kind, sym.place, sym.object, radius)
        return self.regions[key]

    def labels(self, task: CompiledTask, obj: str | None) -> dict[str, frozenset[int]]:
        """Per pose of the task, the parts its region meets (empty: none free)."""
        g = self.graph(obj)
        out: dict[str, frozenset[int]] = {}
        for name, sym in task.poses.items():
            reg = self.region(sym)
            out[name] = frozenset() if reg is None or reg.is_empty else g.of_region(reg)
        return out


def failed_classes(classes: Classes, task: CompiledTask, failed: frozenset[Pair]) -> tuple[set[Pair], set[Pair]]:
    """(every pose pair that a failed move proves impossible, the failed moves that are proofs):
    a failed move whose poses lie in different fixed parts extends to all pairs across."""
    if not failed or not classes.usable:
        return set(failed), set()
    cut = separated(classes.labels(task, None))
    proofs = {pair for pair in failed if pair in cut}
    return (set(failed) | cut) if proofs else set(failed), proofs


def block_classes(classes: Classes, task: CompiledTask, blocks: set[tuple[str, str, str]]) -> set[tuple[str, str, str]]:
    """The Blocks facts plus, for each blamed object, every pose pair it alone separates."""
    out = set(blocks)
    if blocks and classes.usable:
        fixed = classes.labels(task, None)
        for o in sorted({b[0] for b in blocks}):
            out |= {(o, a, b) for a, b in separated(classes.labels(task, o), fixed)}
    return out


@dataclass(frozen=True)
class Learnt:
    feedback: Feedback  # the new facts only
    proofs: frozenset[Pair]  # failed moves shown impossible with every movable / suspicious object out of the way
    guessed: frozenset[str] = frozenset()  # dead poses that are guesses (`PoseCover.sampled`), not proofs

    def counts(self) -> dict[str, int]:
        """Facts by kind; `no_pose` counts the proved dead poses, `no_pose_guessed` the guesses."""
        f = self.feedback
        guessed = len(f.dead_poses & self.guessed)
        return {"objects": len(f.objects), "blocks": len(f.blocks), "motion_failed": len(f.failed_motions),
                "no_pose": len(f.dead_poses) - guessed, "no_pose_guessed": guessed, "pose_blocked": len(f.pose_blockers)}


def learn(feedback: Feedback, outcome: RefineOutcome, task: CompiledTask, mode: str, classes: Classes) -> Learnt | None:
    """New facts for the next task, or None when the motion level taught nothing new."""
    add: frozenset[str] = frozenset()
    if mode == "incremental":
        add = outcome.new_objects - set(task.objects) - feedback.objects
    allowed = set(task.objects) | add  # a Blocks fact brings its object into the task
    # Free space is the same in both directions at one step, so a hazard that blocks q1 -> q2
    # blocks q2 -> q1 too.
    blocks = {(o, a, b) for o, a, b in outcome.blocks if o in allowed}
    blocks = block_classes(classes, task, blocks | {(o, b, a) for o, a, b in blocks}) - feedback.blocks
    failed = outcome.failed_motions
    if mode != "incremental":
        # Objects may not join the task: a motion they block is simply not available.
        failed = failed | outcome.blocked_outside
    failed, proofs = failed_classes(classes, task, failed)
    failed -= feedback.failed_motions
    # An object that may not join the task leaves the pose it occupies dead for this task.
    pose_blockers = {(o, q) for o, q in outcome.pose_blockers if o in allowed} - feedback.pose_blockers
    dead = (outcome.dead_poses | {q for o, q in outcome.pose_blockers if o not in allowed}) - feedback.dead_poses
    if not (add or blocks or failed or dead or pose_blockers):
        return None
    new = Feedback(objects=add, blocks=frozenset(blocks), failed_motions=frozenset(failed), dead_poses=frozenset(dead),
                   pose_blockers=frozenset(pose_blockers))
    return Learnt(new, frozenset(proofs), frozenset(q for q, c in outcome.no_pose if c.sampled))


def add_counts(total: Mapping[str, int], learnt: Learnt) -> dict[str, int]:
    out = dict(total)
    for kind, n in learnt.counts().items():
        if n:
            out[kind] = out.get(kind, 0) + n
    return out


# --- reasons for a plan that is not solved ------------------------------------------------------
def pose_place(problem: Problem, sym: PoseSymbol) -> str:
    """The scene place a pose is about: its own, or where the object it serves stands."""
    if sym.kind == "start":
        return problem.start_place.id
    if sym.place is not None:
        return sym.place
    assert sym.object is not None
    xy = problem.scene.object(sym.object).xy
    here = problem.scene.place_at(*xy) or min(problem.scene.places, key=lambda p: p.polygon.distance(Point(xy)))
    return here.id


def no_pose_reasons(problem: Problem, task: CompiledTask, covers: Mapping[str, PoseCover]) -> list[NoPose]:
    out = []
    for name, cover in sorted(covers.items()):
        sym = task.poses.get(name)
        if sym is None:
            continue
        who = f"object {sym.object}" if sym.kind == "put" else "the robot"
        what = _dead_why(sym, cover) if cover.dead else f"{', '.join(sorted(cover.blockers))} occupy it until moved or inspected"
        if cover.sampled:
            what = cover.crowded or "none found at the largest sample count"
        others = tuple(o for o in cover.objects if o != sym.object)
        note = " (a guess: planned again should it prove the task unsolvable)" if cover.sampled else ""
        out.append(NoPose(pose_place(problem, sym), others, cover.mesh, f"no free spot for {who} ({sym.kind} pose): {what}{note}",
                          object=sym.object if sym.kind == "put" else None, proved=not cover.sampled))
    return out


def _dead_why(sym: PoseSymbol, cover: PoseCover) -> str:
    """What leaves a dead pose no free spot: the fixed obstacles, and the movable objects that
    nothing can pick (they stay where they stand)."""
    if sym.kind == "grasp" and sym.object in cover.stays:
        return f"{sym.object}'s footprint and the fixed obstacles leave no free robot position within reach of its centre: nothing can pick it"
    others = [o for o in cover.stays if o != sym.object]
    return f"fixed obstacles and {', '.join(others)}, which nothing can pick, occupy it" if others else "fixed obstacles occupy it"


def blocked_reasons(classes: Classes, task: CompiledTask, proofs: set[Pair],
                    ends: Mapping[Pair, tuple[tuple[float, float], tuple[float, float]]] = {}) -> list[Blocked]:
    """One reason per proved move (one direction): the places where the free space of its
    source ends, along a shortest place-graph path to its target; `ends`: the end points of the
    move's last query, where known."""
    p = classes.problem
    out = []
    for a, b in sorted(proofs):
        if (b, a) in proofs and b < a:
            continue
        sa, sb = task.poses[a], task.poses[b]
        src, dst = pose_place(p, sa), pose_place(p, sb)
        out.append(Blocked(src, dst, _free_space_ends(classes, sa, src, dst), ends.get((a, b), tuple(reversed(ends.get((b, a), ())))),
                           message=f"no trajectory from {src} to {dst} with every movable object moved and every suspicious one inspected"))
    return out


def _free_space_ends(classes: Classes, sym: PoseSymbol, src: str, dst: str) -> tuple[str, ...]:
    scene, fixed = classes.problem.scene, classes.graph(None)
    reg = classes.region(sym)
    mine = fixed.of_region(reg) if reg is not None and not reg.is_empty else frozenset()
    g = scene.place_graph
    if not (scene.place(src).traversable and scene.place(dst).traversable):
        return (src, dst)
    found = searches.fewest_steps(g.walk, g.pos[src], g.pos[dst])
    if found is None:
        return (src, dst)
    for prev, here in itertools.pairwise(g.ids[i] for i in found):
        if not fixed.of_region(scene.place(here).polygon) & mine:
            return (prev, here)
    return (src, dst)

