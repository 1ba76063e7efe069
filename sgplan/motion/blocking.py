"""Blocking feedback: which hazards close the way between two points in a corridor.

The incremental solver needs to know *which* suspicious objects to inspect (or add to the
problem) so that a motion becomes feasible; this is answered geometrically: start and goal
must fall in the same connected polygon of the corridor's free space.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.space import Obstacle

XY = tuple[float, float]


def component_at(geom: BaseGeometry, xy: XY) -> BaseGeometry | None:
    """The connected polygon of `geom` that covers the point, or None."""
    if geom.is_empty:
        return None
    parts = getattr(geom, "geoms", None)
    for g in parts if parts is not None else (geom,):
        if g.geom_type == "Polygon" and shapely.intersects_xy(g, xy[0], xy[1]):
            return g
    return None


def connected(geom: BaseGeometry, a: XY, b: XY) -> bool:
    c = component_at(geom, a)
    return c is not None and bool(shapely.intersects_xy(c, b[0], b[1]))


def find_blockers(base: BaseGeometry, hazards: Sequence[Obstacle], start: XY, goal: XY) -> frozenset[str]:
    """A small set of hazards whose removal connects start and goal in `base` minus hazards.

    Empty when removing every hazard would not help (the way is closed by something else).
    Greedy: remove all, then put back one hazard at a time and keep it when the way stays open.
    """
    relevant = [h for h in hazards if h.polygon.intersects(base)]
    if not relevant or not connected(base, start, goal):
        return frozenset()
    kept: list[Obstacle] = []  # hazards that can stay without closing the way
    needed: list[Obstacle] = []
    for h in sorted(relevant, key=lambda o: o.id):
        trial = kept + [h]
        free = base.difference(shapely.union_all([o.polygon for o in trial]))
        if connected(free, start, goal):
            kept.append(h)
        else:
            needed.append(h)
    return frozenset(h.id for h in needed)


class FreeComponents:
    """The connected parts of a free space (polygons), to tell which parts a pose region meets."""

    def __init__(self, parts: Sequence[BaseGeometry]) -> None:
        self.parts = [g for part in parts for g in getattr(part, "geoms", [part]) if g.geom_type == "Polygon" and not g.is_empty]
        self.tree = shapely.STRtree(self.parts)

    @classmethod
    def of(cls, ground: BaseGeometry, obstacles: Sequence[Obstacle]) -> FreeComponents:
        """The parts of `ground` (where the robot's centre may be) minus the obstacles."""
        return cls([ground.difference(shapely.union_all([o.polygon for o in obstacles])) if obstacles else ground])

    def minus(self, obstacles: Sequence[Obstacle]) -> FreeComponents:
        """The parts with more obstacles: only the parts they meet are cut again."""
        cut = shapely.union_all([o.polygon for o in obstacles])
        hit = {int(i) for i in self.tree.query(cut, predicate="intersects")}
        return FreeComponents([p for i, p in enumerate(self.parts) if i not in hit] + [self.parts[i].difference(cut) for i in sorted(hit)])

    def of_region(self, region: BaseGeometry) -> frozenset[int]:
        """The parts a pose anywhere in `region` may stand in."""
        return frozenset(int(i) for i in self.tree.query(region, predicate="intersects"))


def separated(inside: Mapping[str, frozenset[int]], outside: Mapping[str, frozenset[int]] | None = None) -> set[tuple[str, str]]:
    """Pose pairs whose regions share no component in `inside` (every position of one is cut off
    from every position of the other), both directions; with `outside`, only the pairs that do
    share one there (the pairs the difference between the two graphs separates)."""
    names = sorted(q for q, c in inside.items() if c)
    out: set[tuple[str, str]] = set()
    for n, a in enumerate(names):
        for b in names[n + 1:]:
            if inside[a] & inside[b]:
                continue
            if outside is not None and not (outside.get(a, frozenset()) & outside.get(b, frozenset())):
                continue
            out |= {(a, b), (b, a)}
    return out
