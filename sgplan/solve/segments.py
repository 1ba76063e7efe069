"""The motion queries of one refinement (`sgplan.solve.refine`): each move's segment planned
around the obstacles of its moment, a blocked one's blockers found, every query cached for the
solve and counted."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from shapely.geometry import LineString, Point

from sgplan.motion import MotionPlanner, MotionResult, placed_obstacles
from sgplan.problem import Problem
from sgplan.solve.binding import XY, Move, World
from sgplan.space import Obstacle, hazard_obstacles, object_obstacle


@dataclass
class SegmentMotion:
    problem: Problem
    planner: MotionPlanner
    forbidden: frozenset[str]
    # Motions already planned in this solve, failed ones included: like a called stream instance
    # in PDDLStream, a query is never planned twice.
    cache: dict[tuple, MotionResult]
    calls: int = 0
    ompl_calls: int = 0
    time_mid: float = 0.0
    time_low: float = 0.0

    def query(self, move: Move, cand: XY) -> MotionResult:
        w = move.world
        key = (move.here, cand, frozenset(move.hazards.items()), self.forbidden, w.carried, w.placed)
        res = self.cache.get(key)
        if res is None:
            res = self._plan(move.here, cand, move.hazards, w, w.carried)
            if not res.ok and not res.blockers and res.reason == "blocked":
                res = self._joint_blockers(move.here, cand, move.hazards, w, res)
            self.cache[key] = res
        return res

    def _plan(self, a: XY, b: XY, hazards: Mapping[str, float], w: World, carried: frozenset[str]) -> MotionResult:
        """One motion query. The objects put down so far are planned around only when the path
        without them meets one: each new spot cuts the pieces of every place it touches again,
        and most paths pass none. A failure then comes from a spot the skeleton chose, not from
        the scene: no fact to learn from it."""
        res = self._ask(a, b, hazards, carried, {})
        placed = placed_obstacles(self.problem.scene, self.problem.robot, w.placed_at)
        if res.ok and touches(placed, res.path):
            res = self._ask(a, b, hazards, carried, w.placed_at)
            if not res.ok:
                res = replace(res, reason="closed by an object put down earlier", blockers=frozenset())
        return res

    def _ask(self, a: XY, b: XY, hazards: Mapping[str, float], carried: frozenset[str], placed: Mapping[str, XY]) -> MotionResult:
        self.calls += 1
        res = self.planner.plan(a, b, hazards=hazards, forbidden=self.forbidden, carried=carried, placed=placed)
        self.time_mid += res.time_mid
        self.time_low += res.time_low
        self.ompl_calls += int(res.used_ompl)
        return res

    def _joint_blockers(self, a: XY, b: XY, hazards: Mapping[str, float], w: World, failed: MotionResult) -> MotionResult:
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
        removed = {ob.id for ob in obs if touches([ob], res.path)}
        for o in sorted(removed):
            if len(removed) > 1 and self._clears(a, b, hazards, w, unmoved, removed - {o}):
                removed.discard(o)
        return replace(failed, blockers=frozenset(removed)) if removed else failed

    def _clears(self, a: XY, b: XY, hazards: Mapping[str, float], w: World, unmoved: frozenset[str], removed: set[str]) -> bool:
        """Whether the motion passes with only the `removed` objects moved or inspected."""
        left = {o: r for o, r in hazards.items() if o not in removed}
        return self._plan(a, b, left, w, w.carried | (unmoved & removed)).ok


def touches(obstacles: list[Obstacle], path: tuple[XY, ...]) -> bool:
    """Whether the path comes too close to one of the obstacles (`Obstacle.touches`: the planning margin)."""
    line = LineString(path) if len(path) > 1 else Point(path[0])
    return any(ob.touches(line) for ob in obstacles)
