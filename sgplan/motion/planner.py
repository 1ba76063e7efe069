"""MotionPlanner: mid level (place A*) + low level (shortcut polyline, OMPL repair) + blockers.

The planner object keeps everything that depends only on the scene and the robot (integer
place graph, object-blocked borders, border geometry) so repeated queries stay cheap.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.errors import InputError
from sgplan.motion.blocking import component_at, find_blockers
from sgplan.motion.freespace import (
    Obstacle,
    hazard_obstacles,
    obstacles_near,
    point_free,
    scene_obstacles,
    union_of,
)
from sgplan.motion.ompl_plan import STATE_SPACES, ompl_path
from sgplan.motion.places import Edge, PlaceIndex, edge_key
from sgplan.motion.trajectory import (
    border_point,
    corridor_geometry,
    corridor_places,
    crop_for_repair,
    segments_covered,
    shortcut,
)
from sgplan.problem import Robot
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]


@dataclass(frozen=True)
class MotionResult:
    ok: bool
    path: tuple[XY, ...] = ()
    places: tuple[str, ...] = ()  # the mid-level place sequence
    reason: str = ""  # "" when ok
    blockers: frozenset[str] = frozenset()  # hazard ids whose removal makes the motion feasible
    used_ompl: bool = False
    time_mid: float = 0.0
    time_low: float = 0.0


@dataclass
class _Low:
    """Outcome of the low level on one place sequence."""

    ok: bool
    path: tuple[XY, ...] = ()
    reason: str = ""
    blockers: frozenset[str] = frozenset()
    used_ompl: bool = False
    disconnected: bool = False
    extra: dict = field(default_factory=dict)


def _tiny(g: BaseGeometry) -> bool:
    return g.is_empty or (g.area < 1e-9 and g.length < 1e-6 and g.geom_type not in ("Point", "MultiPoint"))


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
    ) -> None:
        if state_space not in STATE_SPACES:
            raise InputError(f"unknown state space {state_space!r} (known: {', '.join(STATE_SPACES)})")
        self.scene = scene
        self.robot = robot
        self.seed = seed
        self.ompl_time = ompl_time
        self.state_space = state_space
        self.turning_radius = turning_radius
        self._index: PlaceIndex | None = None
        self._object_edges: dict[Edge, tuple[str, ...]] | None = None
        self._obstacles: dict[str, Obstacle] | None = None
        self._cover_cache: dict[tuple, bool] = {}

    # --- cached scene structures ---------------------------------------------------------
    @property
    def index(self) -> PlaceIndex:
        if self._index is None:
            self._index = PlaceIndex(self.scene)
        return self._index

    def _edges_touching(self, poly: BaseGeometry) -> list[Edge]:
        idx = self.index
        near = [idx.pos[p.id] for p in self.scene.places_intersecting(poly) if p.traversable]
        s = set(near)
        out = []
        for u in near:
            for v, _w in idx.adj[u]:
                if v in s and u < v:
                    out.append((u, v))
        return out

    @property
    def obstacles(self) -> dict[str, Obstacle]:
        """The scene's static obstacles for this robot (objects and mesh pieces), by id."""
        if self._obstacles is None:
            self._obstacles = {ob.id: ob for ob in scene_obstacles(self.scene, self.robot)}
        return self._obstacles

    @property
    def object_edges(self) -> dict[Edge, tuple[str, ...]]:
        """Edges whose two places both meet some obstacle's clearance region, with those obstacles."""
        if self._object_edges is None:
            acc: dict[Edge, list[str]] = {}
            for ob in self.obstacles.values():
                for e in self._edges_touching(ob.polygon):
                    acc.setdefault(e, []).append(ob.id)
            self._object_edges = {e: tuple(v) for e, v in acc.items()}
        return self._object_edges

    def _covered(self, e: Edge, obstacles: Sequence[Obstacle]) -> bool:
        """Whether the obstacles leave no free crossing on the shared border of edge e."""
        key = (e, tuple(sorted((o.id, o.radius) for o in obstacles)))
        hit = self._cover_cache.get(key)
        if hit is None:
            border = self.index.border(*e)
            if border.is_empty or not obstacles:
                hit = False
            else:
                hit = _tiny(border.difference(union_of(obstacles)))
            self._cover_cache[key] = hit
        return hit

    def _blocked_edges(self, hz: Sequence[Obstacle], carried: frozenset[str], with_hazards: bool) -> frozenset[Edge]:
        objs = self.object_edges
        cand: dict[Edge, list[Obstacle]] = {}
        for e, ids in objs.items():
            lst = [self.obstacles[i] for i in ids if i not in carried]
            if lst:
                cand[e] = lst
        if with_hazards:
            for h in hz:
                for e in self._edges_touching(h.polygon):
                    cand.setdefault(e, []).append(h)
        return frozenset(e for e, obs in cand.items() if self._covered(e, obs))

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

    def _end_places(self, xy: XY, forbidden: frozenset[str]) -> dict[int, float]:
        idx = self.index
        out = {}
        for p in self.scene.places_at(*xy):
            if p.traversable and p.id not in forbidden:
                i = idx.pos[p.id]
                out[i] = math.dist(xy, idx.xy[i])
        return out

    def plan(
        self,
        start: XY,
        goal: XY,
        *,
        hazards: Mapping[str, float] = {},
        forbidden: frozenset[str] = frozenset(),
        carried: frozenset[str] = frozenset(),
    ) -> MotionResult:
        t0 = time.perf_counter()
        start = (float(start[0]), float(start[1]))
        goal = (float(goal[0]), float(goal[1]))
        hazards = {k: float(v) for k, v in hazards.items() if k not in carried}
        hz = hazard_obstacles(self.scene, hazards)
        for what, xy in (("start", start), ("goal", goal)):
            if not self.free_at(xy, hazards=hazards, carried=carried, forbidden=forbidden):
                inside = frozenset(h.id for h in hz if math.dist(h.xy, xy) <= h.radius + 1e-6)
                free_wo = self.free_at(xy, hazards={}, carried=carried, forbidden=forbidden)
                return MotionResult(
                    False,
                    reason=f"{what} not in free space",
                    blockers=inside if free_wo else frozenset(),
                    time_mid=time.perf_counter() - t0,
                )
        idx = self.index
        sources, targets = self._end_places(start, forbidden), self._end_places(goal, forbidden)
        banned = {idx.pos[p] for p in forbidden if p in idx.pos}
        if set(sources) & set(targets):  # same place: the sequence is that one place
            common = min(set(sources) & set(targets), key=lambda i: sources[i] + targets[i])
            tiers = [[common]]
        else:
            tiers = []
        expect_blocked = False
        seq = None
        if not tiers:
            seq = idx.astar(sources, targets, goal, forbidden=banned, blocked=self._blocked_edges(hz, carried, True))
            if seq is None:
                expect_blocked = True
                seq = idx.astar(sources, targets, goal, forbidden=banned, blocked=self._blocked_edges(hz, carried, False))
                if seq is None:
                    free_seq = idx.astar(sources, targets, goal, forbidden=banned)
                    t_mid = time.perf_counter() - t0
                    if free_seq is None:
                        return MotionResult(False, reason="no place path", time_mid=t_mid)
                    return MotionResult(
                        False,
                        places=tuple(idx.ids[i] for i in free_seq),
                        reason="blocked",
                        time_mid=t_mid,
                    )
            tiers = [seq]
        seq = tiers[0]
        t1 = time.perf_counter()
        low = self._low(seq, start, goal, hz, banned, forbidden, carried, rings=1)
        if not low.ok and low.disconnected and not expect_blocked:
            low, seq = self._detour(low, seq, start, goal, hz, banned, forbidden, carried, sources, targets)
        t2 = time.perf_counter()
        return MotionResult(
            low.ok,
            path=low.path,
            places=tuple(idx.ids[i] for i in seq),
            reason=low.reason,
            blockers=low.blockers,
            used_ompl=low.used_ompl,
            time_mid=t1 - t0,
            time_low=t2 - t1,
        )

    def _detour(self, first, seq, start, goal, hz, banned, forbidden, carried, sources, targets):
        """The corridor of `seq` is cut inside a place (not on a border A* could see): block
        the first unreachable crossing and search again, a few times; if no detour works, the
        blockers of the first (cheapest) route are the answer."""
        idx = self.index
        blocked = set(self._blocked_edges(hz, carried, True))
        low, first_seq = first, seq
        for _attempt in range(4):
            cut = low.extra.get("cut")
            if cut is None:
                low = self._low(seq, start, goal, hz, banned, forbidden, carried, rings=2)
                break
            blocked.add(cut)
            nxt = idx.astar(sources, targets, goal, forbidden=banned, blocked=frozenset(blocked))
            if nxt is None:
                break
            seq = nxt
            low = self._low(seq, start, goal, hz, banned, forbidden, carried, rings=1)
            if low.ok or not low.disconnected:
                return low, seq
        return (low, seq) if low.ok else (first, first_seq)

    # --- low level -----------------------------------------------------------------------
    def _low(
        self,
        seq: list[int],
        start: XY,
        goal: XY,
        hz: Sequence[Obstacle],
        banned: set[int],
        forbidden: frozenset[str],
        carried: frozenset[str],
        rings: int,
    ) -> _Low:
        scene, idx = self.scene, self.index
        cplaces = corridor_places(idx, seq, banned, rings)
        corridor = corridor_geometry(scene, cplaces, forbidden)
        objs = obstacles_near(scene, self.robot, corridor, carried)
        base = corridor.difference(union_of(objs)) if objs else corridor
        near_hz = [h for h in hz if h.polygon.intersects(base)]
        free = base.difference(union_of(near_hz)) if near_hz else base
        comp = component_at(free, start)
        if comp is None or not shapely.intersects_xy(comp, goal[0], goal[1]):
            blockers = find_blockers(base, near_hz, start, goal)
            cut = None
            if comp is not None:
                for a, b in zip(seq, seq[1:]):
                    if border_point(idx.border(a, b), comp) is None:
                        cut = edge_key(a, b)
                        break
                else:
                    cut = edge_key(seq[-2], seq[-1]) if len(seq) > 1 else None
            return _Low(False, reason="blocked", blockers=blockers, disconnected=True, extra={"cut": cut})
        shapely.prepare(comp)
        pts: list[XY] = [start]
        for a, b in zip(seq, seq[1:]):
            p = border_point(idx.border(a, b), comp)
            if p is not None:
                pts.append(p)
        pts.append(goal)
        pts, bad = shortcut(comp, pts)
        used = False
        if bad:
            used = True
            repaired: list[XY] = [pts[0]]
            badset = set(bad)
            for k in range(len(pts) - 1):
                a, b = pts[k], pts[k + 1]
                if k in badset:
                    piece = self._repair(comp, a, b)
                    if piece is None:
                        return _Low(False, reason="low-level planner failed", used_ompl=True)
                    repaired.extend(piece[1:])
                else:
                    repaired.append(b)
            pts = repaired
            if self.state_space == "rv2":  # curves from SE2 spaces must not be straightened
                pts, bad = shortcut(comp, pts)
                if bad:
                    return _Low(False, reason="low-level planner failed", used_ompl=True)
        # Final exact check on the full corridor free space (comp is a part of it).
        if pts[0] != start or pts[-1] != goal or not bool(segments_covered(free, pts).all()):
            return _Low(False, reason="path failed the final collision check", used_ompl=used)
        return _Low(True, path=tuple(pts), used_ompl=used)

    def _repair(self, comp: BaseGeometry, a: XY, b: XY) -> tuple[XY, ...] | None:
        margin = max(5.0, 1.5 * math.dist(a, b))
        region = crop_for_repair(comp, a, b, margin)
        shapely.prepare(region)
        res = 0.05
        for _attempt in range(3):
            piece = ompl_path(
                region,
                a,
                b,
                seed=self.seed,
                time_limit=self.ompl_time,
                resolution=res,
                state_space=self.state_space,
                turning_radius=self.turning_radius,
            )
            if piece is not None:
                ok = segments_covered(comp, piece)
                if ok.all():
                    return piece
                if self.state_space == "rv2":
                    # A clipped corner: fix each bad sub-segment with a finer, local search.
                    fixed = self._refine(comp, piece, ok, res / 4)
                    if fixed is not None:
                        return fixed
            res /= 4
        return None

    def _refine(self, comp: BaseGeometry, piece: Sequence[XY], ok, res: float) -> tuple[XY, ...] | None:
        out: list[XY] = [piece[0]]
        for k in range(len(piece) - 1):
            if ok[k]:
                out.append(piece[k + 1])
                continue
            region = crop_for_repair(comp, piece[k], piece[k + 1], max(1.0, math.dist(piece[k], piece[k + 1])))
            sub = ompl_path(region, piece[k], piece[k + 1], seed=self.seed, time_limit=self.ompl_time, resolution=res)
            if sub is None or not segments_covered(comp, sub).all():
                return None
            out.extend(sub[1:])
        return tuple(out)


__all__ = ["MotionPlanner", "MotionResult"]
