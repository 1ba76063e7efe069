"""The low level's fast path: where a piece chain's places are convex and share straight
borders, the funnel algorithm's shortest path through those borders (`sgplan.motion.funnel`),
each obstacle that cuts a place kept out by a half-plane, checked on its own, then straightened
where open space beside the chain allows."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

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
from sgplan.motion.pieces import Node
from sgplan.scene.model import SceneGraph
from sgplan.space import FORBIDDEN_PAD, Robot, scene_obstacles

if TYPE_CHECKING:
    from sgplan.motion.low import Query

XY = tuple[float, float]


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


class FunnelPath:
    """The fast path of one motion planner's low level, on the `SceneContext`'s structures."""

    def __init__(self, scene: SceneGraph, robot: Robot, context: SceneContext) -> None:
        self.scene, self.robot, self.context = scene, robot, context

    @property
    def obstacles(self) -> ObstacleTree:
        """The scene's static obstacles in one tree (the scene's own copies: grown once)."""
        return self.context.kept("motion.ObstacleTree", lambda: ObstacleTree(self.context.pieces.static(scene_obstacles(self.scene, self.robot))))

    def path(self, q: Query, chain: list[Node]) -> list[XY] | None:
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
        return self._pulled(q, pts, at, ch)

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
