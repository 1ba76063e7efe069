"""One axes of a picture and the part of the scene it shows (the whole scene, a frame the user
asked for, or an inset around what a plan names), and the ids written on it."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from sgplan.scene.model import SceneGraph

XY = tuple[float, float]
Box = tuple[float, float, float, float]
BIG = 2000  # from this many places shown, strokes are thinner and small things get a marker too


@dataclass(frozen=True)
class Canvas:
    """`ax` shows `box` of `scene`; `shown` are the indices of the places drawn there (all of
    them, or those the box meets). `inset`: a zoomed view, on which every named id is written."""

    ax: Any
    scene: SceneGraph
    box: Box
    shown: Any  # numpy array of place indices
    pos: Mapping[str, XY]
    inset: bool = False

    @property
    def big(self) -> bool:
        return len(self.shown) > BIG

    def contains(self, xy: XY, margin: float = 0.0) -> bool:
        x0, y0, x1, y1 = self.box
        return x0 - margin <= xy[0] <= x1 + margin and y0 - margin <= xy[1] <= y1 + margin


def canvas(ax: Any, scene: SceneGraph, pos: Mapping[str, XY], box: Box | None = None, inset: bool = False) -> Canvas:
    """A canvas showing `box` (None: the whole scene, every place drawn)."""
    import numpy as np

    if box is None:
        everywhere = (-np.inf, -np.inf, np.inf, np.inf)
        return Canvas(ax, scene, everywhere, np.arange(len(scene.places)), pos, inset)
    from shapely.geometry import box as rect

    index = scene.place_position
    shown = np.array(sorted(index[p.id] for p in scene.places_intersecting(rect(*box))), dtype=np.int64)
    return Canvas(ax, scene, box, shown, pos, inset)


def write_ids(c: Canvas, named: Iterable[tuple[XY, str, str]], limit: int = 60) -> int:
    """Write each (position, id, colour) that falls in the canvas, in a white halo so it reads on
    any terrain; at most `limit` (a goal over a whole layer would bury the map). Returns how many."""
    from matplotlib import patheffects

    first = {text: (xy, colour) for xy, text, colour in reversed(list(named))}  # one label per id: its first colour
    todo = [(xy, text, colour) for text, (xy, colour) in reversed(first.items()) if c.contains(xy)]
    if len(todo) > limit:
        return 0
    halo = [patheffects.withStroke(linewidth=2.2, foreground="white")]
    for (x, y), text, colour in todo:
        # Ids come from files: plain text, never mathtext. An object's id goes under it, so it
        # does not cover the id of the place it stands in.
        below = text in c.scene.object_index
        c.ax.annotate(text, (x, y), xytext=(4, -9 if below else 4), textcoords="offset points", fontsize=7 if c.inset else 6.5,
                      color=colour, path_effects=halo, zorder=11, parse_math=False, annotation_clip=True)
    return len(todo)


def positions(scene: SceneGraph, pos: Mapping[str, XY], ids: Iterable[str]) -> list[tuple[str, XY]]:
    """(id, where to write it) of each place, object or region id the scene has."""
    objects, regions = scene.object_index, _region_centres(scene, pos)
    out = []
    for i in ids:
        where = pos.get(i) or (objects[i].xy if i in objects else regions.get(i))
        if where is not None:
            out.append((i, where))
    return out


def _region_centres(scene: SceneGraph, pos: Mapping[str, XY]) -> dict[str, XY]:
    if not scene.regions:
        return {}
    sums: dict[str, list[float]] = {}
    for p in scene.places:
        if p.region is not None:
            s = sums.setdefault(p.region, [0.0, 0.0, 0.0])
            x, y = pos[p.id]
            s[0], s[1], s[2] = s[0] + x, s[1] + y, s[2] + 1
    return {r: (sx / n, sy / n) for r, (sx, sy, n) in sums.items()}
