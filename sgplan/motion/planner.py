"""MotionPlanner: mid level (place A*) and blockers; the low level (shortcut polyline, OMPL
repair) is `sgplan.motion.low`.

Everything that depends only on the scene and the robot (integer place graph, which places
meet, which objects cut them, pieces and crossings already computed) lives in a SceneContext,
so repeated queries stay cheap; pass one in to share it with other planners (other solves).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace

from sgplan.motion.blocking import find_blockers
from sgplan.motion.context import SceneContext
from sgplan.motion.low import LowLevel, Query, Settings, places_of
from sgplan.motion.ompl_plan import check_state_space
from sgplan.motion.pieces import Cuts, FreePieces, Node
from sgplan.motion.places import PlaceIndex
from sgplan.motion.streams import placed_obstacles
from sgplan.scene.model import SceneGraph
from sgplan.space import Robot, hazard_obstacles, minus, point_free

XY = tuple[float, float]


MAX_EXCLUSIONS = 8  # pieces the low level may give up per query before the query fails


@dataclass(frozen=True)
class MotionResult:
    ok: bool
    path: tuple[XY, ...] = ()
    places: tuple[str, ...] = ()  # the mid-level place sequence
    reason: str = ""  # "" when ok
    blockers: frozenset[str] = frozenset()  # hazard ids whose removal makes the motion feasible
    used_ompl: bool = False
    # Place sequences given up, in order. After "blocked" none of them admits a trajectory
    # under the query's obstacles; after a low-level failure OMPL found none in its time.
    tried: tuple[tuple[str, ...], ...] = ()
    # The failure is the poses': other points of the same places are connected (resample).
    cut_off: bool = False
    time_mid: float = 0.0
    time_low: float = 0.0


class MotionPlanner:
    def __init__(
        self,
        scene: SceneGraph,
        robot: Robot,
        *,
        seed: int = 0,
        ompl_time: float = 1.0,
        state_space: str = "rv2",
        turning_radius: float = 1.0,
        context: SceneContext | None = None,
    ) -> None:
        check_state_space(state_space)
        self.scene = scene
        self.robot = robot
        self.seed = seed
        self.ompl_time = ompl_time
        self.state_space = state_space
        self.turning_radius = turning_radius
        self.context = SceneContext(scene, robot) if context is None else context.check(scene, robot)
        self.low = LowLevel(scene, robot, self.context, Settings(seed, ompl_time, state_space, turning_radius))

    # --- cached scene structures ---------------------------------------------------------
    @property
    def index(self) -> PlaceIndex:
        return self.context.index

    @property
    def pieces(self) -> FreePieces:
        return self.context.pieces

    # --- queries -------------------------------------------------------------------------
    def free_at(
        self,
        xy: XY,
        *,
        hazards: Mapping[str, float] = {},
        carried: frozenset[str] = frozenset(),
        forbidden: frozenset[str] = frozenset(),
    ) -> bool:
        return point_free(self.scene, self.robot, xy, hazards=hazards, carried=carried, forbidden=forbidden)

    def _places_at(self, xy: XY, forbidden: frozenset[str]) -> list[int]:
        pos = self.index.pos
        return [pos[p.id] for p in self.scene.places_at(*xy) if p.traversable and p.id not in forbidden]

    def plan(
        self,
        start: XY,
        goal: XY,
        *,
        hazards: Mapping[str, float] = {},
        forbidden: frozenset[str] = frozenset(),
        carried: frozenset[str] = frozenset(),
        placed: Mapping[str, XY] = {},
    ) -> MotionResult:
        """A trajectory from start to goal in free space, or why there is none; `placed`: objects
        put down earlier (they should be in `carried` too), planned around where they stand now.

        Complete over the place graph: a piece chain (places cut by the obstacles of this query)
        exists exactly when a free trajectory does; a chain whose trajectory the low level cannot
        build loses the piece where it failed and the search runs again.
        """
        t0 = time.perf_counter()
        start = (float(start[0]), float(start[1]))
        goal = (float(goal[0]), float(goal[1]))
        hazards = {k: float(v) for k, v in hazards.items() if k not in carried}
        hz = tuple(hazard_obstacles(self.scene, hazards)) + tuple(placed_obstacles(self.scene, self.robot, placed))
        for what, xy in (("start", start), ("goal", goal)):
            if not point_free(self.scene, self.robot, xy, hazards=hazards, carried=carried, forbidden=forbidden, moved=placed):
                inside = frozenset(h.id for h in hz if h.hazard and h.hits(xy))
                free_wo = point_free(self.scene, self.robot, xy, hazards={}, carried=carried, forbidden=forbidden, moved=placed)
                return MotionResult(
                    False,
                    reason=f"{what} not in free space",
                    blockers=inside if free_wo else frozenset(),
                    time_mid=time.perf_counter() - t0,
                )
        q = Query(start, goal, self.pieces.cuts(hz, forbidden, carried), self._places_at(start, forbidden), self._places_at(goal, forbidden),
                   {self.index.pos[p] for p in forbidden if p in self.index.pos})
        chain = self._chain(q, q.cuts)
        if chain is None:
            return replace(self._why_not(q), time_mid=time.perf_counter() - t0)
        return self._follow(q, chain, t0)

    def _chain(self, q: Query, cuts: Cuts, excluded: frozenset[Node] = frozenset()) -> list[Node] | None:
        """Cheapest piece chain from the start's pieces to the goal's under `cuts`."""
        fp = self.pieces
        return fp.chain(fp.ends(q.start, q.src, cuts), fp.ends(q.goal, q.dst, cuts), q.goal, cuts, q.banned, excluded)

    def _why_not(self, q: Query) -> MotionResult:
        """No piece chain: name the hazards that close the way, or say what else does.

        Every place path reported in `tried` admits no trajectory under the query's obstacles
        (no place path does)."""
        fp, idx = self.pieces, self.index
        bare = q.cuts.without_hazards()
        chain = self._chain(q, bare)
        if chain is not None:
            seq = places_of(chain)
            base = self.low.base(seq, q.banned, q.cuts.forbidden, q.cuts.carried)
            put_down = [h for h in q.cuts.hazards if not h.hazard]
            base = minus(base, put_down)
            blockers = find_blockers(base, [h for h in q.cuts.hazards if h.hazard], q.start, q.goal)
            names = tuple(idx.ids[i] for i in seq)
            return MotionResult(False, places=names, reason="blocked", blockers=blockers, tried=(names,))
        free_seq = self._chain(q, bare.without_objects())
        if free_seq is None:
            return MotionResult(False, reason="no place path")
        # Other poses of the same places may still be connected: then the samples are to blame.
        anywhere = fp.chain(fp.every_piece(q.src, bare, q.start), fp.every_piece(q.dst, bare, q.goal), q.goal, bare, q.banned)
        names = tuple(idx.ids[i] for i in places_of(free_seq))
        return MotionResult(False, places=names, reason="blocked", tried=(names,), cut_off=anywhere is not None)

    def _follow(self, q: Query, chain: list[Node], t0: float) -> MotionResult:
        """Build the trajectory along the chain; when the low level fails on a piece, exclude
        that piece and search again (each round removes one piece, so this ends)."""
        idx = self.index
        excluded: set[Node] = set()
        tried: list[tuple[str, ...]] = []
        t_mid = time.perf_counter() - t0
        t_low = 0.0
        used = False
        while True:
            names = tuple(idx.ids[i] for i in places_of(chain))
            tl = time.perf_counter()
            low = self.low.route(q, chain)
            t_low += time.perf_counter() - tl
            used |= low.used_ompl
            if low.ok:
                return MotionResult(True, path=low.path, places=names, used_ompl=used, tried=tuple(tried),
                                    time_mid=t_mid, time_low=t_low)
            tried.append(names)
            if low.bad is None or len(excluded) >= MAX_EXCLUSIONS:
                break
            excluded.add(low.bad)
            tm = time.perf_counter()
            nxt = self._chain(q, q.cuts, frozenset(excluded))
            t_mid += time.perf_counter() - tm
            if nxt is None:
                break
            chain = nxt
        return MotionResult(False, places=tried[-1], reason=low.reason, used_ompl=used, tried=tuple(tried),
                            time_mid=t_mid, time_low=t_low)




__all__ = ["MotionPlanner", "MotionResult"]
