"""Refinement: bind a task skeleton's optimistic poses and motions to concrete values.

Walks the skeleton in order with the obstacles of each moment (every suspicious object not yet
inspected is a hazard, including objects the task level does not know about), tries a few samples
per optimistic pose, and backtracks over earlier choices within a budget of motion queries. A
failed skeleton reports what it learnt, for the incremental object solver: blocking objects outside
the task, blocking objects inside it that were not yet safe, and motions that failed outright.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Mapping
from typing import Any
from dataclasses import dataclass, field, replace

import shapely
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry

from sgplan.compile import CompiledTask, PoseSymbol
from sgplan.compile.costs import pose_anchors
from sgplan.goals import OBJECT_AT_PLACE, atoms_of
from sgplan.motion import (
    MotionPlanner, MotionResult, clear_of_placed, grasp_poses, inspection_poses, placed_obstacles,
    placements, sample_poses_in_place,
)
from sgplan.space import Obstacle, hazard_obstacles, object_obstacle
from sgplan.motion.streams import PoseCover, free_part, pose_cover, pose_region, put_region_of
from sgplan.plan import FollowPath, InspectObject, MotionStep, Pick, PlaceObject, Report
from sgplan.problem import Problem
from sgplan.solve.together import Together
from sgplan.task import GroundAction

XY = tuple[float, float]
CERTAIN_FAILURES = frozenset({"blocked", "no place path"})


@dataclass(frozen=True)
class RefineOptions:
    samples: int = 3  # candidate values per optimistic pose occurrence
    budget: int = 60  # motion queries per skeleton beyond one per move, before it is given up
    seed: int = 0
    deadline: float = math.inf  # time.perf_counter() value; no motion query starts after it
    last: bool = False  # the largest sample count: a pose stream that gives nothing now is given up
    firm: frozenset[str] = frozenset()  # poses whose guesses were given up (they proved nothing): no more guesses on them


@dataclass(frozen=True)
class RefineOutcome:
    motion: tuple[MotionStep, ...] | None
    place_path: tuple[str, ...]
    new_objects: frozenset[str]  # blockers outside the task
    blocks: frozenset[tuple[str, str, str]]  # (blocker, q1, q2), blockers inside or outside the task
    failed_motions: frozenset[tuple[str, str]]
    blocked_outside: frozenset[tuple[str, str]]
    dead_poses: frozenset[str]  # poses no spot of which is free with only the fixed obstacles
    pose_blockers: frozenset[tuple[str, str]]  # (object, pose): it occupies every spot of the pose
    no_pose: tuple[tuple[str, PoseCover], ...]  # (pose, what covers it) for the two above
    failed_ends: tuple[tuple[tuple[str, str], tuple[XY, XY]], ...]  # a failed motion's last query's end points
    uncertain: bool  # a failure came from sampling or the motion planner's time, not geometry
    crowded: bool  # some pose had no candidate where objects the skeleton put down stand
    reason: str
    motion_calls: int
    ompl_calls: int
    time_mid: float
    time_low: float
    time_total: float


@dataclass(frozen=True)
class _World:
    """What the actions so far changed: inspected objects, the held one, the ones put down."""

    safe: frozenset[str] = frozenset()
    held: str | None = None
    placed: tuple[tuple[str, XY], ...] = ()  # moved objects at their new positions

    @property
    def carried(self) -> frozenset[str]:
        """Objects no longer at their scene position (the motion planner ignores them there)."""
        return frozenset([o for o, _ in self.placed] + ([self.held] if self.held else []))

    @property
    def placed_at(self) -> dict[str, XY]:
        return dict(self.placed)

    @property
    def held_set(self) -> frozenset[str]:
        return frozenset([self.held] if self.held else [])


@dataclass
class _Move:
    """One move of the skeleton being bound: the state before it and the candidates left."""

    index: int
    here: XY
    world: _World
    steps: tuple[MotionStep, ...]
    places: tuple[str, ...]
    action: GroundAction
    target: PoseSymbol
    hazards: Mapping[str, float]
    candidates: list[XY]
    tried: int = 0
    moved: bool = False  # some candidate motion succeeded (the failure, if any, came later)
    blockers: set[str] = field(default_factory=set)


@dataclass
class _Refiner:
    # Mutable state of one refinement; its results are frozen into a RefineOutcome.
    skeleton: tuple[GroundAction, ...]
    task: CompiledTask
    problem: Problem
    planner: MotionPlanner
    forbidden: frozenset[str]
    samples: int
    budget: int
    rng: random.Random
    # Motions already planned in this solve, failed ones included: like a called stream instance
    # in PDDLStream, a query is never planned twice.
    cache: dict[tuple, MotionResult]
    spots: dict[tuple[str, XY], XY] = field(default_factory=dict)  # (object, robot xy) -> where it is put
    regions: dict[tuple, Any] = field(default_factory=dict)  # pose regions per scene state (`streams`), kept across skeletons
    together: dict[str, dict[str, XY]] = field(default_factory=dict)  # place -> the spots chosen together for its objects
    deadline: float = math.inf  # time.perf_counter() value; no motion query starts after it
    last: bool = False  # see RefineOptions.last
    firm: frozenset[str] = frozenset()  # see RefineOptions.firm
    new_objects: set[str] = field(default_factory=set)
    blocks: set[tuple[str, str, str]] = field(default_factory=set)
    failed: set[tuple[str, str]] = field(default_factory=set)
    outside: set[tuple[str, str]] = field(default_factory=set)  # motions blocked by objects not in the task
    no_pose: dict[str, PoseCover] = field(default_factory=dict)
    ends: dict[tuple[str, str], tuple[XY, XY]] = field(default_factory=dict)  # a failed motion's last query
    calls: int = 0
    ompl_calls: int = 0
    time_mid: float = 0.0
    time_low: float = 0.0
    reason: str = ""
    uncertain: bool = False
    crowded: bool = False  # a pose had no candidate where objects put down earlier stand
    clash: bool = False  # objects the skeleton puts into one place do not all fit (`Together.choose`): stop
    clash_why: str = ""

    def run(self) -> tuple[tuple[MotionStep, ...], tuple[str, ...]] | None:
        # Depth-first over candidate poses with an explicit stack: direct-encoding skeletons
        # can have more moves than Python's recursion limit.
        pr = self.problem.progress  # the world as the progress left it
        start = _World(safe=frozenset(pr.inspected), held=pr.holding, placed=tuple(pr.placed.items()))
        first = self._enter(0, self.problem.robot.start_xy, start, (), ())
        if not isinstance(first, _Move):
            return first
        stack = [first]
        while stack:
            move = stack[-1]
            if move.tried == len(move.candidates):
                if self._conclude(move):
                    return None
                if not move.moved and move.blockers & set(self.problem.movable):
                    # Moving an object is a task-level decision: no other earlier pose makes
                    # the way through it free, so hand the Blocks fact to the solver now.
                    return None
                del stack[self._back_to(stack):]
                continue
            cand = move.candidates[move.tried]
            move.tried += 1
            if self.calls >= self.budget:
                self.uncertain = True
                self.reason = self.reason or f"motion budget of {self.budget} queries spent"
                return None
            if time.perf_counter() >= self.deadline:
                self.uncertain = True
                self.reason = "time limit reached during refinement"
                return None
            res = self._query(move, cand)
            if not res.ok:
                self.reason = f"step {move.index + 1} {move.action}: {res.reason}"
                # "blocked" and "no place path" are facts of the geometry, unless only the sampled
                # poses are cut off from the rest of their places; the rest may be luck.
                self.uncertain |= res.reason not in CERTAIN_FAILURES or res.cut_off
                # An object cannot be made safe or moved before reaching the pose that serves it.
                own = {move.target.object} if move.target.kind in ("inspect", "grasp") else set()
                move.blockers |= set(res.blockers) - own
                continue
            move.moved = True
            step = (FollowPath(res.path),) if len(res.path) > 1 else ()
            places = move.places + res.places[1:] if move.places else res.places
            nxt = self._enter(move.index + 1, cand, move.world, move.steps + step, places)
            if not isinstance(nxt, _Move):
                return nxt
            stack.append(nxt)
        return None

    def _query(self, move: _Move, cand: XY) -> MotionResult:
        w = move.world
        key = (move.here, cand, frozenset(move.hazards.items()), self.forbidden, w.carried, w.placed)
        res = self.cache.get(key)
        if res is None:
            res = self._plan(move.here, cand, move.hazards, w, w.carried)
            if not res.ok and not res.blockers and res.reason == "blocked":
                res = self._joint_blockers(move.here, cand, move.hazards, w, res)
            self.cache[key] = res
        return res

    def _plan(self, a: XY, b: XY, hazards: Mapping[str, float], w: _World, carried: frozenset[str]) -> MotionResult:
        """One motion query. The objects put down so far are planned around only when the path
        without them meets one: each new spot cuts the pieces of every place it touches again,
        and most paths pass none. A failure then comes from a spot the skeleton chose, not from
        the scene: no fact to learn from it."""
        res = self._query_planner(a, b, hazards, carried, {})
        placed = placed_obstacles(self.problem.scene, self.problem.robot, w.placed_at)
        if res.ok and _touches(placed, res.path):
            res = self._query_planner(a, b, hazards, carried, w.placed_at)
            if not res.ok:
                res = replace(res, reason="closed by an object put down earlier", blockers=frozenset())
        return res

    def _query_planner(self, a: XY, b: XY, hazards: Mapping[str, float], carried: frozenset[str], placed: Mapping[str, XY]) -> MotionResult:
        self.calls += 1
        res = self.planner.plan(a, b, hazards=hazards, forbidden=self.forbidden, carried=carried, placed=placed)
        self.time_mid += res.time_mid
        self.time_low += res.time_low
        self.ompl_calls += int(res.used_ompl)
        return res

    def _joint_blockers(self, a: XY, b: XY, hazards: Mapping[str, float], w: _World, failed: MotionResult) -> MotionResult:
        """A motion the fixed scene blocks: would it pass with the movable objects out of the way
        and the suspicious ones inspected? Then a small set of the objects on that path are its
        blockers, which the solver learns, all of them together (a box and a barrel that each close
        the way; greedy, as for hazards: put each one back and keep it when the way stays open).
        Only objects the trajectory passes through are named."""
        p = self.problem
        unmoved = frozenset(p.movable) - w.carried
        if not unmoved and not hazards:
            return failed
        res = self._plan(a, b, {}, w, w.carried | unmoved)
        if not res.ok:
            return failed
        obs = [ob for ob in (object_obstacle(p.scene.object(o), p.robot) for o in sorted(unmoved)) if ob is not None]
        obs += hazard_obstacles(p.scene, hazards)
        removed = {ob.id for ob in obs if _touches([ob], res.path)}
        for o in sorted(removed):
            if len(removed) > 1 and self._clears(a, b, hazards, w, unmoved, removed - {o}):
                removed.discard(o)
        return replace(failed, blockers=frozenset(removed)) if removed else failed

    def _clears(self, a: XY, b: XY, hazards: Mapping[str, float], w: _World, unmoved: frozenset[str], removed: set[str]) -> bool:
        """Whether the motion passes with only the `removed` objects moved or inspected."""
        left = {o: r for o, r in hazards.items() if o not in removed}
        return self._plan(a, b, left, w, w.carried | (unmoved & removed)).ok

    def _enter(
        self, i: int, here: XY, world: _World, steps: tuple[MotionStep, ...], places: tuple[str, ...]
    ) -> _Move | tuple[tuple[MotionStep, ...], tuple[str, ...]]:
        """Apply the actions without choices from step i on; stop at the next move or the end."""
        while i < len(self.skeleton) and not self.task.action(self.skeleton[i].name).is_move:
            world, step = self._act(self.skeleton[i], here, world)
            steps = steps + step
            i += 1
        if i == len(self.skeleton):
            return steps, places
        act = self.skeleton[i]
        target = self.task.poses[_arg(act, self.task.action(act.name).target)]
        hazards = {o: r for o, r in self.problem.suspicious.items() if o not in world.safe}
        cands = self._candidates(target, here, hazards, world, self._toward(i), i)
        return _Move(i, here, world, steps, places, act, target, hazards, cands)

    def _act(self, act: GroundAction, here: XY, world: _World) -> tuple[_World, tuple[MotionStep, ...]]:
        """A non-move action's motion step (the kind the action table says it yields) and the
        world after it."""
        spec = self.task.action(act.name)
        if spec.yields is None:
            return world, ()
        obj = "" if spec.object is None else self.task.symbols.scene_id(_arg(act, spec.object))
        make = {Report: self._report, InspectObject: self._inspect, Pick: self._pick, PlaceObject: self._put}
        return make[spec.yields](obj, here, world)

    def _report(self, obj: str, here: XY, world: _World) -> tuple[_World, tuple[MotionStep, ...]]:
        return world, (Report(),)  # the robot is at a home pose: report from there

    def _inspect(self, obj: str, here: XY, world: _World) -> tuple[_World, tuple[MotionStep, ...]]:
        return replace(world, safe=world.safe | {obj}), (InspectObject(obj),)

    def _pick(self, obj: str, here: XY, world: _World) -> tuple[_World, tuple[MotionStep, ...]]:
        return replace(world, held=obj), (Pick(obj, here),)

    def _put(self, obj: str, here: XY, world: _World) -> tuple[_World, tuple[MotionStep, ...]]:
        spot = self.spots[(obj, here)]  # the robot stands at a placement pose, whose stream chose the spot
        return replace(world, held=None, placed=world.placed + ((obj, spot),)), (PlaceObject(obj, spot, here),)

    def _toward(self, i: int) -> XY | None:
        """Where the skeleton drives after the move at step i: the next move's target as the
        task's costs estimate it (an inspection or grasp pose at its object)."""
        for act in self.skeleton[i + 1:]:
            spec = self.task.action(act.name)
            if spec.is_move:
                name = _arg(act, spec.target)
                return pose_anchors(self.problem, {name: self.task.poses[name]})[name].xy
        return None

    def _later_spots(self, i: int, sym: PoseSymbol, w: _World) -> BaseGeometry | None:
        """What the objects the skeleton puts down after step i may cover (their spot regions
        grown by their outlines' reach): a spot chosen now should leave them room."""
        p, later = self.problem, []
        for act in self.skeleton[i + 1:]:
            spec = self.task.action(act.name)
            t = self.task.poses[_arg(act, spec.target)] if spec.is_move else None
            if t is not None and t.kind == "put" and t.object not in (None, sym.object):
                obj = p.scene.object(t.object)  # type: ignore[arg-type]
                spots = put_region_of(p.scene, p.robot, obj.id, t.place, hazards={}, held=w.carried | {obj.id, sym.object},  # type: ignore[arg-type]
                                      placed={}, cache=self.regions).spots
                later.append(spots.buffer(Point(obj.xy).hausdorff_distance(obj.outline_at())))
        return shapely.union_all(later) if later else None

    def _candidates(self, sym: PoseSymbol, here: XY, hazards: Mapping[str, float], w: _World, toward: XY | None, i: int) -> list[XY]:
        p = self.problem
        common = dict(hazards=hazards, rng=self.rng, n=self.samples, forbidden=self.forbidden)
        if sym.kind == "grasp":
            assert sym.object is not None
            return grasp_poses(p.scene, p.robot, sym.object, held=w.held_set, placed=w.placed_at, from_xy=here, toward=toward,
                               cache=self.regions, **common)  # type: ignore[arg-type]
        if sym.kind == "put":
            return self._puts(sym, here, w, i, common)
        if sym.kind == "start":
            cands = [p.robot.start_xy]
        elif sym.kind == "place":
            assert sym.place is not None
            cands = sample_poses_in_place(p.scene, p.robot, sym.place, held=w.held_set, placed=w.placed_at, **common)  # type: ignore[arg-type]
        else:
            assert sym.object is not None
            cands = inspection_poses(p.scene, p.robot, sym.object, p.suspicious.get(sym.object, 0.0), from_xy=here,
                                     toward=toward, held=w.held_set, placed=w.placed_at, **common)  # type: ignore[arg-type]
        return [c for c in cands if clear_of_placed(p.scene, p.robot, c, w.placed_at)]

    def _puts(self, sym: PoseSymbol, here: XY, w: _World, i: int, common: dict[str, Any]) -> list[XY]:
        """Stand poses for a put, the spots they serve kept in `spots`. When the skeleton puts
        several objects into one place, the first of them chooses all their spots together
        (`sgplan.solve.together`); each then prefers its own and keeps off those put later."""
        p = self.problem
        assert sym.object is not None and sym.place is not None
        plan = Together(p, self.task, self.skeleton, self.forbidden, self.regions, self.firm)
        group = plan.group(i, sym.place)
        if len(group) > 1 and group[0] == sym.object:
            chosen = plan.choose(group, sym.place, w.held_set, w.placed_at, common)
            if not isinstance(chosen, dict):
                self.no_pose.setdefault(*chosen)
                self.clash, self.clash_why = True, chosen[1].crowded
                return []
            self.together[sym.place] = chosen
        chosen = self.together.get(sym.place, {}) if len(group) > 1 else {}
        later = group[group.index(sym.object) + 1:]
        reserved = tuple((o, chosen[o]) for o in later if o in chosen)
        later_near = plan.later_near(i, sym)
        more = {**common, "n": 2 * common["n"]} if later_near else common
        pairs = placements(p.scene, p.robot, sym.object, sym.place, held=w.held_set, placed=w.placed_at, leave=self._later_spots(i, sym, w),
                           reserved=reserved, prefer=chosen.get(sym.object), cache=self.regions, from_xy=here, **more)
        if later_near:  # spots that leave the later puts nearby some room first
            room = [plan.leaves_room(later_near, sym.object, spot, w.placed_at) for _stand, spot in pairs]
            taken = plan.takes_room(later_near, sym, pairs, room)
            if taken is not None:  # every spot takes a later put's room: that is the clash
                self.no_pose.setdefault(*taken)
                if taken[0] == plan.put_name(sym):
                    self._guess_elsewhere(plan, i, sym, w, common)
                self.clash, self.clash_why = True, taken[1].crowded
                return []
            pairs = [ps for _r, ps in sorted(zip(room, pairs), key=lambda t: not t[0])][:common["n"]]
        self.spots.update({(sym.object, stand): spot for stand, spot in pairs})
        return [stand for stand, _spot in pairs]

    def _conclude(self, move: _Move) -> bool:
        """Learn from a move whose candidates are all spent; True when what it learnt holds
        whatever the earlier choices (a pose no spot of which is free): stop refining.

        Only a move with no successful candidate says something about its own motion.
        """
        if self.clash:
            self.reason, self.crowded = f"step {move.index + 1} {move.action}: {self.clash_why}", True
            return True
        if move.moved:
            return False
        spec = self.task.action(move.action.name)
        q1, q2 = _arg(move.action, spec.source), _arg(move.action, spec.target)
        if not move.candidates:
            self.reason = f"step {move.index + 1} {move.action}: no free pose for {q2}"
            cover = self._cover(move)
            if cover is not None and not (cover.dead or cover.blockers) and self.last and not self._near_placed(move):
                # The adaptive retries are spent: the pose is gone for every move into it. (Not
                # when an object put down earlier stands there: where it went was a choice.)
                cover = replace(cover, dead=True, sampled=True)
            if cover is not None and cover.blockers and not cover.dead:
                cover = self._park_elsewhere(move, q2, cover)
                if cover.sampled:
                    plan = Together(self.problem, self.task, self.skeleton, self.forbidden, self.regions, self.firm)
                    self._guess_elsewhere(plan, move.index, move.target, move.world, {"rng": self.rng, "n": self.samples, "forbidden": self.forbidden, "hazards": {}})
            if cover is not None and (cover.dead or cover.blockers):
                self.no_pose[q2] = cover
                self.new_objects |= cover.blockers - set(self.task.objects)
                return True
            self.uncertain = True
        for b in move.blockers:
            # Objects outside the task join it with the fact of what they block.
            self.blocks.add((b, q1, q2))
            if b not in self.task.objects:
                self.new_objects.add(b)
                self.outside.add((q1, q2))
        if not move.blockers:
            self.failed.add((q1, q2))
            if move.candidates:
                self.ends[(q1, q2)] = (move.here, move.candidates[-1])
        return False

    def _guess_elsewhere(self, plan: Together, i: int, sym: PoseSymbol, w: _World, common: dict[str, Any]) -> None:
        """The object's other put poses that fail the same way join the guess (`Together.elsewhere`)."""
        for q, cover in plan.elsewhere(i, sym, w.held_set, w.placed_at, common).items():
            self.no_pose.setdefault(q, cover)

    def _park_elsewhere(self, move: _Move, q: str, cover: PoseCover) -> PoseCover:
        """A put pose the goal does not ask for (an object set aside) that movable objects fill:
        the object goes elsewhere rather than those objects joining the task to make room (each
        then needed a place of its own: chains of 10 objects and Fast Downward's whole limit on
        mp3d). A guess, given up, as the others, when it would prove the task unsolvable."""
        sym = move.target
        goal_puts = {a.args for a in atoms_of(self.task.goal) if a.pred == OBJECT_AT_PLACE}
        if sym.kind != "put" or (sym.object, sym.place) in goal_puts or q in self.firm:
            return cover
        who = ", ".join(sorted(cover.blockers))
        return replace(cover, dead=True, sampled=True, blockers=frozenset(), crowded=f"{who} occupy it: set {sym.object} down elsewhere")

    def _back_to(self, stack: list[_Move]) -> int:
        """Where to resume after the last move's candidates are spent: the move before it, or,
        when it never had a candidate and objects put down earlier meet its pose's region, the
        latest move that chose where one of them stands (the moves between cannot change that
        the region is taken: only the stand poses and spots of other objects are theirs)."""
        move = stack[-1]
        near = self._near_placed(move) if not move.candidates else frozenset()
        self.crowded |= bool(near)
        for i in range(len(stack) - 2, -1, -1):
            if not near or (stack[i].target.kind == "put" and stack[i].target.object in near):
                if near:
                    self._crowded_by(stack[i], move)
                return i + 1
        return len(stack) - 1

    def _crowded_by(self, put: _Move, later: _Move) -> None:
        """A later pose found no room where the object of an earlier put stands now: that put
        pose (or, when it is one the goal asks for, the later pose) is dead for the next tasks
        unless a candidate still works. A guess (`sampled`), given up when it would prove the
        task unsolvable. (The task level set a box aside in the very place the goal object had
        to go, skeleton after skeleton; or drove back to its start over the object it had put.)"""
        goal_puts = {a.args for a in atoms_of(self.task.goal) if a.pred == OBJECT_AT_PLACE}
        obj, t = put.target.object, later.target
        if (obj, put.target.place) in goal_puts:
            q, why = _arg(later.action, self.task.action(later.action.name).target), f"{obj}, put down before, takes its room"
        else:
            who = f"object {t.object}'s {t.kind} pose" if t.object else f"the robot's {t.kind} pose in {t.place}"
            q, why = _arg(put.action, self.task.action(put.action.name).target), f"it would take the room {who} needs"
        self.no_pose.setdefault(q, PoseCover(True, objects=(obj,) if obj else (), sampled=True, crowded=why))

    def _near_placed(self, move: _Move) -> frozenset[str]:
        """The objects put down earlier in the skeleton that meet the target pose's region."""
        p, sym = self.problem, move.target
        placed = placed_obstacles(p.scene, p.robot, move.world.placed_at)
        if not placed:
            return frozenset()
        radius = p.suspicious.get(sym.object, 0.0) if sym.object else 0.0
        region = pose_region(p.scene, p.robot, sym.kind, sym.place, sym.object, radius)
        return frozenset(ob.id for ob in placed if region is None or ob.polygon.intersects(region))

    def _cover(self, move: _Move) -> PoseCover | None:
        """What leaves the target pose of a move without a free spot (None: not known)."""
        p, sym = self.problem, move.target
        own = frozenset([sym.object]) if sym.kind in ("grasp", "inspect") and sym.object else frozenset()
        if sym.kind == "put" and sym.object is not None and sym.place is not None:
            obj, place, held = sym.object, sym.place, p.scene.object(sym.object)
            # What to blame: every object the outline may meet with its centre in the place, and
            # every one that may take the robot's room within reach of such a centre.
            extent = Point(held.xy).hausdorff_distance(held.outline_at())
            region: BaseGeometry | None = p.scene.place(place).polygon.buffer(extent + p.robot.reach)
            free_of = lambda removed, h: not put_region_of(p.scene, p.robot, obj, place, hazards=h, held=removed, placed={},  # noqa: E731
                                                           cache=self.regions).region.is_empty
        else:
            radius = p.suspicious.get(sym.object, 0.0) if sym.object else 0.0
            region = pose_region(p.scene, p.robot, sym.kind, sym.place, sym.object, radius)
            free_of = lambda removed, h: not free_part(p.scene, p.robot, region, hazards=h, carried=removed).is_empty  # noqa: E731
        if region is None:
            return None
        every = frozenset(p.movable) - own
        hazards = {o: r for o, r in move.hazards.items() if o not in own}
        return pose_cover(p.scene, p.robot, free_of, region, every, every - move.world.carried, hazards)


def _touches(obstacles: list[Obstacle], path: tuple[XY, ...]) -> bool:
    """Whether the path comes too close to one of the obstacles (`Obstacle.touches`: the planning margin)."""
    line = LineString(path) if len(path) > 1 else Point(path[0])
    return any(ob.touches(line) for ob in obstacles)


def _arg(act: GroundAction, position: int | None) -> str:
    assert position is not None, f"{act.name} has no such argument"
    return act.args[position]


def refine(
    skeleton: tuple[GroundAction, ...],
    task: CompiledTask,
    problem: Problem,
    planner: MotionPlanner,
    forbidden: frozenset[str],
    options: RefineOptions = RefineOptions(),
    cache: dict[tuple, MotionResult] | None = None,
    regions: dict[tuple, Any] | None = None,
) -> RefineOutcome:
    """Bind `skeleton`; `cache` carries planned motions from one call to the next, `regions` the
    pose regions computed (one per pose and scene state)."""
    t0 = time.perf_counter()
    # Long skeletons (the direct encoding moves place by place) need one query per move at least.
    moves = sum(1 for a in skeleton if task.action(a.name).is_move)
    r = _Refiner(skeleton, task, problem, planner, forbidden, options.samples, options.budget + moves, random.Random(options.seed), {} if cache is None else cache,
                 deadline=options.deadline, last=options.last, regions={} if regions is None else regions, firm=options.firm)
    found = r.run()
    steps, places = found if found is not None else (None, ())
    return RefineOutcome(
        motion=steps,
        place_path=places,
        new_objects=frozenset(r.new_objects),
        blocks=frozenset(r.blocks),
        failed_motions=frozenset(r.failed),
        blocked_outside=frozenset(r.outside),
        dead_poses=frozenset(q for q, c in r.no_pose.items() if c.dead),
        pose_blockers=frozenset((o, q) for q, c in r.no_pose.items() for o in c.blockers),
        no_pose=tuple(sorted(r.no_pose.items())),
        failed_ends=tuple(sorted(r.ends.items())),
        uncertain=r.uncertain,
        crowded=r.crowded,
        reason="" if steps is not None else (r.reason or "refinement budget spent"),
        motion_calls=r.calls,
        ompl_calls=r.ompl_calls,
        time_mid=r.time_mid,
        time_low=r.time_low,
        time_total=time.perf_counter() - t0,
    )
