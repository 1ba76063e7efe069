"""The motion planner's low level: a trajectory along a chain of free pieces, the funnel's
shortest path through convex places where they tile (`LowLevel._fast`), else corridor windows
with string pulling and OMPL repairs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.motion.blocking import component_at
from sgplan.motion.context import SceneContext
from sgplan.motion.funnel import (
    Channel,
    ObstacleTree,
    chords_in_cells,
    convex,
    funnel,
    in_cells,
    keep_out,
    longest_edge,
    normals,
    oriented,
    rings,
    shared_edges,
    supports,
)
from sgplan.motion.ompl_plan import ompl_path
from sgplan.motion.pieces import Cuts, Node
from sgplan.motion.trajectory import (
    PlaceUnions,
    border_points,
    corridor_geometry,
    crop_for_repair,
    segments_covered,
    shortcut,
    taut,
    taut_join,
)
from sgplan.scene.model import SceneGraph
from sgplan.space import FORBIDDEN_PAD, Robot, minus, obstacles_near, scene_obstacles

XY = tuple[float, float]

WINDOW = 48  # chain pieces per low-level corridor


@dataclass(frozen=True)
class Query:
    start: XY
    goal: XY
    cuts: Cuts
    src: list[int]  # allowed places holding the start
    dst: list[int]  # allowed places holding the goal
    banned: set[int]  # forbidden places


@dataclass(frozen=True)
class Low:
    """Outcome of the low level on one piece chain; `bad` is the piece it could not cross."""

    ok: bool
    path: tuple[XY, ...] = ()
    reason: str = ""
    used_ompl: bool = False
    bad: Node | None = None
    free: BaseGeometry | None = None  # the free space the path was checked in


def places_of(chain: Sequence[Node]) -> list[int]:
    return list(dict.fromkeys(i for i, _k in chain))


def _distinct(pts: list[XY], at: list[int]) -> tuple[list[XY], list[int]]:
    """The vertices without repeats of the one before (and the portal of each one kept)."""
    keep = [k for k in range(len(pts)) if k == 0 or pts[k] != pts[k - 1]]
    if len(keep) == 1:  # start and goal coincide: a path of one segment of no length
        keep.append(len(pts) - 1)
    return [pts[k] for k in keep], [at[k] for k in keep]


def _nearest(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row, the point of segment a-c nearest b."""
    ac = c - a
    den = (ac * ac).sum(axis=1)
    t = np.divide(((b - a) * ac).sum(axis=1), den, out=np.zeros(len(a)), where=den > 0)
    return a + np.clip(t, 0.0, 1.0)[:, None] * ac


def _owner(chain: Sequence[Node], raw: Sequence[XY], a: XY, b: XY) -> Node:
    """The piece a failed segment crosses: segment raw[m] -> raw[m + 1] lies in chain[m]."""
    for m in range(min(len(raw) - 1, len(chain))):
        if raw[m] == a and raw[m + 1] == b:
            return chain[m]
    return chain[0]


@dataclass(frozen=True)
class Settings:
    """What the low level's OMPL repairs are run with."""

    seed: int = 0
    ompl_time: float = 1.0
    state_space: str = "rv2"
    turning_radius: float = 1.0


class LowLevel:
    """The low level of one motion planner: its scene structures come from the `SceneContext`."""

    def __init__(self, scene: SceneGraph, robot: Robot, context: SceneContext, settings: Settings) -> None:
        self.scene, self.robot, self.context = scene, robot, context
        self.seed, self.ompl_time = settings.seed, settings.ompl_time
        self.state_space, self.turning_radius = settings.state_space, settings.turning_radius
        # One per scene: a scene whose places overlap refuses the first coverage union tried.
        self._unions = context.kept("motion.PlaceUnions", PlaceUnions, places_only=True)

    @property
    def obstacles(self) -> ObstacleTree:
        """The scene's static obstacles in one tree (the scene's own copies: grown once)."""
        return self.context.kept("motion.ObstacleTree", lambda: ObstacleTree(self.context.pieces.static(scene_obstacles(self.scene, self.robot))))

    def base(self, seq: list[int], banned: set[int], forbidden: frozenset[str], carried: frozenset[str]) -> BaseGeometry:
        """The corridor of a place sequence (its places and their neighbours) minus objects."""
        ring = (j for i in seq for j, _w in self.context.pieces.neighbours(i) if j not in banned)
        corridor = corridor_geometry(self.scene, dict.fromkeys([*seq, *ring]), forbidden, self._unions)
        objs = self.context.pieces.static(obstacles_near(self.scene, self.robot, corridor, carried))
        return minus(corridor, objs)

    def _waypoints(self, q: Query, start: XY, part: list[Node], nxt: Node | None, comp: BaseGeometry) -> list[XY]:
        """`start`, one free point on each crossing of the window's pieces (and on the crossing
        to the next window's first piece `nxt`), then the goal if this is the last window."""
        pairs = list(zip(part, [*part[1:], nxt] if nxt is not None else part[1:]))
        crossings = [self.context.pieces.via(u, v, q.cuts) for u, v in pairs]
        need = [k for k, p in enumerate(crossings) if p is None]
        borders = self.context.index.borders([(pairs[k][0][0], pairs[k][1][0]) for k in need])
        # No covers test on the corridor where nothing cuts the two places.
        frees = [None if self.context.pieces.uncut(pairs[k][0][0], pairs[k][1][0], q.cuts) else comp for k in need]
        for k, p in zip(need, border_points(borders, frees)):
            crossings[k] = p
        pts: list[XY] = [start, *(p for p in crossings if p is not None)]
        if nxt is None:
            pts.append(q.goal)
        return pts

    def route(self, q: Query, chain: list[Node]) -> Low:
        """The trajectory along the chain: the funnel's shortest path through its places where
        they are convex and tile (`_fast`), else built window by window: a window's corridor holds
        WINDOW pieces of the chain and their neighbours, so a route's geometry work grows with
        its length (one corridor of all 4,600 places of a kitti 100x100 route took 14 s)."""
        # Curves of SE2 spaces come from the windows' OMPL repairs. (Not `self._unions.tiles`:
        # what earlier goals learnt must not change a plan; places that overlap fail on their own.)
        fast = self._fast(q, chain) if self.state_space == "rv2" else None
        if fast is not None:
            return fast
        pts: list[XY] = [q.start]
        used = False
        joins: list[tuple[int, BaseGeometry, BaseGeometry]] = []  # where windows meet, and their free spaces
        before: BaseGeometry | None = None
        for lo in range(0, len(chain), WINDOW):
            nxt = chain[lo + WINDOW] if lo + WINDOW < len(chain) else None
            low = self._window(q, pts[-1], chain[lo:lo + WINDOW], nxt, len(chain) > 1)
            used |= low.used_ompl
            if not low.ok:
                return replace(low, used_ompl=used)
            if before is not None and low.free is not None:
                joins.append((len(pts) - 1, before, low.free))
            before = low.free
            pts.extend(low.path[1:])
        if self.state_space == "rv2":  # no kink where two windows meet (from the last join back)
            for at, a, b in reversed(joins):
                taut_join(pts, at, a, b)
        return Low(True, path=tuple(pts), used_ompl=used)

    def _fast(self, q: Query, chain: list[Node]) -> Low | None:
        """The funnel path through the chain's places (`sgplan.motion.funnel`), kept out of the
        obstacles that cut them, checked on its own; None where that does not apply."""
        places = [i for i, _k in chain]
        ch = self._channel(q, places)
        if ch is None:
            return None
        extra = self._extra(q, places)
        cut = self._kept_out(q, places, ch, extra)
        if cut is None:
            return None
        pts, at = _distinct(*funnel(cut))
        if not in_cells(pts, at, ch) or self._meets_obstacle(q, pts, extra):
            return None
        return Low(True, path=tuple(self._pulled(q, pts, at, ch)))

    def _pulled(self, q: Query, pts: list[XY], at: list[int], ch: Channel) -> list[XY]:
        """The funnel's path with vertices dropped where the segment between their neighbours is
        free, in rounds (no two neighbouring vertices in one round): the funnel keeps to the
        chain's places, and open space beside them (a grid of cells) may offer a straighter way."""
        extra = self._extra(q, None)
        while len(pts) > 2:
            arr, ports = np.asarray(pts, dtype=float), np.asarray(at)
            ok = self._free(q, (arr[:-2], arr[2:], arr[1:-1]), (ports[:-2], ports[2:]), ch, extra)
            drop: set[int] = set()
            for k in np.flatnonzero(ok).tolist():
                if k not in drop:  # vertex k + 1 goes unless vertex k went
                    drop.add(k + 1)
            if not drop:
                break
            keep = [k for k in range(len(pts)) if k not in drop]
            pts, at = [pts[k] for k in keep], [at[k] for k in keep]
        return pts

    def _free(self, q: Query, acb: tuple[np.ndarray, np.ndarray, np.ndarray], ports: tuple[np.ndarray, np.ndarray],
              ch: Channel, extra: np.ndarray) -> np.ndarray:
        """Per row, whether segment a-c (cutting off vertex b) lies in the free space: no obstacle
        met, and in the chain's cells (its portals met), or else the point of it nearest b in an
        allowed place (the cheap test that rejects kitti's corners) and covered by the allowed
        places it meets."""
        a, c, b = acb
        segs = shapely.linestrings(np.stack([a, c], axis=1))
        ok = (a != c).any(axis=1)
        ok[self.obstacles.hits(segs, q.cuts.carried)[0]] = False
        if len(extra):
            ok[shapely.STRtree(extra).query(segs, predicate="intersects")[0]] = False
        inside = chords_in_cells(a, c, *ports, ch)
        todo = np.flatnonzero(ok & ~inside)  # leaves the chain's cells: test on the scene's places
        ok &= inside
        allowed = self._allowed(q)
        for k in todo[self._samples_allowed(a[todo], c[todo], b[todo], allowed)].tolist():
            ok[k] = self._covered(segs[k], allowed, q.banned)
        return ok

    def _samples_allowed(self, a: np.ndarray, c: np.ndarray, b: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """Per row, whether the point of segment a-c nearest b and seven points spread along it
        lie in allowed places: a cheap necessary test (one tree query) that rejects the chords
        across kitti's corners and blocks before any GEOS union."""
        ts = np.array([0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875])
        spread = a[:, None, :] + ts[None, :, None] * (c - a)[:, None, :]
        pts = np.concatenate([_nearest(a, c, b)[:, None, :], spread], axis=1).reshape(-1, 2)
        at, place = self.scene.place_tree.query(shapely.points(pts), predicate="intersects")
        inside = np.zeros(len(pts), dtype=bool)
        inside[at[allowed[place]]] = True
        return inside.reshape(len(a), len(ts) + 1).all(axis=1)

    def _covered(self, seg: BaseGeometry, allowed: np.ndarray, banned: set[int]) -> bool:
        """Whether the union of the allowed places near the segment covers it, none of the
        forbidden ones within FORBIDDEN_PAD of it (the corridor's padding)."""
        near = self.scene.place_tree.query(seg, predicate="dwithin", distance=FORBIDDEN_PAD)
        if any(i in banned for i in near.tolist()):
            return False
        polys = self.scene.polygons[near[allowed[near]]]
        # A handful of places: the overlay union (a coverage union refused costs more than it).
        return len(polys) > 0 and bool(shapely.union_all(polys).covers(seg))

    def _allowed(self, q: Query) -> np.ndarray:
        """Per scene place, whether a path may pass it: traversable and not forbidden."""
        trav = self.scene.traversable_mask
        if not q.banned:
            return trav
        out = trav.copy()
        out[sorted(q.banned)] = False
        return out

    def _channel(self, q: Query, places: list[int]) -> Channel | None:
        """The portals of the place sequence, or None if a place is not convex or two do not
        share a straight border (exact shared edges in bulk, GEOS borders for the rest)."""
        got = rings(self.scene.polygons[places])
        if got is None or not bool(convex(*got).all()):
            return None
        ring = got[0]
        portals = shared_edges(ring[:-1], ring[1:])
        missing = np.flatnonzero(np.isnan(portals[:, 0, 0])).tolist()
        for k, border in zip(missing, self.context.index.borders([(places[k], places[k + 1]) for k in missing])):
            edge = longest_edge(border)
            if edge is None:
                return None
            portals[k] = edge
        return oriented(portals, self.context.index.xy_array[places[:-1]], q.start, q.goal)

    def _extra(self, q: Query, places: list[int] | None) -> np.ndarray:
        """The query's own obstacles: hazards, objects put down, and the forbidden places next
        to the places (padded, as the corridor leaves them out; None: no forbidden place)."""
        hits = q.cuts.forbidden_hits if places is not None else {}
        near = sorted({j for i in places if i in hits for j in hits[i]}) if hits else []
        pads = list(shapely.buffer(self.scene.polygons[near], FORBIDDEN_PAD)) if near else []
        return np.array([h.polygon for h in q.cuts.hazards] + pads, dtype=object)

    def _kept_out(self, q: Query, places: list[int], ch: Channel, extra: np.ndarray) -> Channel | None:
        """The channel with each obstacle that meets a place kept out of it by a half-plane."""
        polys = self.scene.polygons[places]
        cells, obs = self.obstacles.hits(polys, q.cuts.carried)
        shapes = self.obstacles.polygons[obs]
        if len(extra):
            more, which = shapely.STRtree(extra).query(polys, predicate="intersects")
            cells, shapes = np.concatenate([cells, more]), np.concatenate([shapes, extra[which]])
        order = np.argsort(cells, kind="stable")
        cells, shapes = cells[order], shapes[order]
        dirs = normals(ch, cells)
        starts = supports(shapes, dirs)
        out = ch.copy()
        for k, d, c in zip(cells.tolist(), dirs.tolist(), starts.tolist()):
            if not keep_out(out, k, d, c):
                return None
        return out

    def _meets_obstacle(self, q: Query, pts: Sequence[XY], extra: np.ndarray) -> bool:
        arr = np.asarray(pts, dtype=float)
        segs = shapely.linestrings(np.stack([arr[:-1], arr[1:]], axis=1))
        if len(self.obstacles.hits(segs, q.cuts.carried)[0]):
            return True
        return bool(len(extra)) and bool(len(shapely.STRtree(extra).query(segs, predicate="intersects")[0]))

    def _window(self, q: Query, start: XY, part: list[Node], nxt: Node | None, several: bool) -> Low:
        seq = places_of(part)
        base = self.base(seq, q.banned, q.cuts.forbidden, q.cuts.carried)
        near_hz = [h for h in q.cuts.hazards if h.polygon.intersects(base)]
        free = minus(base, near_hz)
        comp = component_at(free, start)
        raw = [] if comp is None else self._waypoints(q, start, part, nxt, comp)
        if comp is None or len(raw) < 2 or not shapely.intersects_xy(comp, raw[-1][0], raw[-1][1]):
            # The chain says connected, the corridor's geometry disagrees (rounding at a cut).
            return Low(False, reason="corridor disconnected", bad=part[-1] if several else None)
        shapely.prepare(comp)
        pts, bad = shortcut(comp, raw)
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
                        return Low(False, reason="low-level planner failed", used_ompl=True, bad=_owner(part, raw, a, b))
                    repaired.extend(piece[1:])
                else:
                    repaired.append(b)
            pts = repaired
            if self.state_space == "rv2":  # curves from SE2 spaces must not be straightened
                pts, bad = shortcut(comp, pts)
                if bad:
                    return Low(False, reason="low-level planner failed", used_ompl=True)
        if self.state_space == "rv2":
            pts = taut(comp, pts)
        # Final exact check on the window's full corridor free space (comp is a part of it).
        if pts[0] != raw[0] or pts[-1] != raw[-1] or not bool(segments_covered(free, pts).all()):
            return Low(False, reason="path failed the final collision check", used_ompl=used)
        return Low(True, path=tuple(pts), used_ompl=used, free=free)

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
