"""The motion planner's low level: a trajectory along a chain of free pieces, the funnel's
shortest path through convex places where they tile (`LowLevel._fast`: `sgplan.motion.fast`),
else corridor windows with string pulling and OMPL repairs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.motion.blocking import component_at
from sgplan.motion.context import SceneContext
from sgplan.motion.fast import FunnelPath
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
from sgplan.space import Robot, minus, obstacles_near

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
        self.funnel = FunnelPath(scene, robot, context)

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
        its length (one corridor of a whole long route is slow)."""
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
        """The funnel's path along the chain (`FunnelPath`), or None where it does not apply."""
        pts = self.funnel.path(q, chain)
        return None if pts is None else Low(True, path=tuple(pts))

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
