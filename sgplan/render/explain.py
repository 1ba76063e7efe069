"""Why a plan is not solved, drawn: each reason of its explanation in its kind's colour, the
places it blames hatched, the places it is about outlined, its objects outlined thick, a
blocked move as a dotted arrow. The legend counts the ids drawn, per kind and role."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sgplan.render.canvas import XY, Canvas
from sgplan.render.layers import rings
from sgplan.render.style import EXPLAIN_COLOURS, EXPLAIN_LABELS
from sgplan.scene.model import SceneGraph


@dataclass(frozen=True)
class Named:
    """One reason as the scene has it: its kind, the places it blames (filled), the places it is
    about (outlined), its objects, the failing move's ends, every point drawn for it, and the
    points an inset frames (a cut's goal place may be anywhere: its cut places only)."""

    kind: str
    filled: tuple[str, ...]
    outlined: tuple[str, ...]
    objects: tuple[str, ...]
    ends: tuple[XY, ...]
    points: tuple[XY, ...]
    focus: tuple[XY, ...] = ()

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((*self.filled, *self.outlined, *self.objects)))


def _marks(r: Any) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """(places filled, places outlined, objects outlined) of one reason: the places it blames
    are filled, a goal place it is about or a move's end places are outlined."""
    kind = r.kind
    if kind == "covered":  # outlined too: what covers the place hides its fill
        return (r.place,), (r.place,), r.objects
    if kind == "no_pose":
        return (r.place,), (r.place,), (*r.objects, *([r.object] if r.object else []))
    if kind == "cut":
        return r.places, (r.place,) if r.place else (), ()
    if kind == "blocked":
        return r.places, (r.source, r.target), ()
    if kind == "violated":  # the avoided place the robot has already visited
        return (r.place,), (), ()
    return (), r.places, r.objects


def named(scene: SceneGraph, reasons: Any, pos: dict[str, XY]) -> tuple[Named, ...]:
    """Each reason's ids the scene has (others are skipped) and the points drawn for them."""
    out = []
    for r in reasons:
        filled, outlined, objects = (tuple(i for i in dict.fromkeys(ids) if i in known) for ids, known in
                                     zip(_marks(r), (pos, pos, scene.object_index)))
        ends = _move_ends(r, pos)
        shapes = [*rings(scene, (scene.place_position[p] for p in (*filled, *outlined))), *_outlines(scene, objects)]
        points = (*(tuple(xy) for s in shapes for xy in s), *ends)
        focus = tuple(tuple(xy) for s in rings(scene, (scene.place_position[p] for p in filled)) for xy in s)
        out.append(Named(r.kind, filled, outlined, objects, ends, points, focus if r.kind == "cut" and filled else points))
    return tuple(out)


def draw_explanation(c: Canvas, reasons: tuple[Named, ...]) -> list:
    """Every reason on the canvas; returns the legend entries."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    index = c.scene.place_position
    counts: dict[tuple[str, int], dict[str, None]] = {}
    for r in reasons:
        colour = EXPLAIN_COLOURS[r.kind]
        if r.filled:
            c.ax.add_collection(PolyCollection(rings(c.scene, (index[p] for p in r.filled)), facecolors=[to_rgba(colour, 0.45)],
                                               edgecolors=colour, hatch="xx", linewidths=1.5, zorder=3.5))
        if r.outlined:
            c.ax.add_collection(PolyCollection(rings(c.scene, (index[p] for p in r.outlined)), facecolors="none",
                                               edgecolors=colour, linestyles="--", linewidths=2.0, zorder=8.4))
        if r.objects:
            c.ax.add_collection(PolyCollection(_outlines(c.scene, r.objects), facecolors="none", edgecolors=colour,
                                               linewidths=2.5, zorder=8.5))
        if c.big and (r.filled or r.outlined):  # at city scale a place is a few pixels: mark it too
            xy = [c.pos[p] for p in (*r.filled, *r.outlined)]
            c.ax.scatter([x for x, _ in xy], [y for _, y in xy], marker="s", s=30, facecolors="none", edgecolors=colour,
                         linewidths=1.5, zorder=8.6)
        _draw_move(c, r, colour)
        for role, ids in enumerate((r.filled, r.outlined, r.objects, ("move",) if r.ends else ())):
            counts.setdefault((r.kind, role), {}).update(dict.fromkeys(ids))
    return _legend(counts)


def _legend(counts: dict[tuple[str, int], dict[str, None]]) -> list:
    """One entry per kind and role drawn; a place both blamed and outlined (covered, no pose)
    is one entry showing both marks."""
    out = []
    for (kind, role), ids in counts.items():
        blamed = counts.get((kind, 0), {})
        if not ids or (role == 1 and set(ids) <= set(blamed)):
            continue
        entry = _legend_entry(kind, role, len(ids))
        if role == 0 and set(counts.get((kind, 1), {})) <= set(ids) and counts.get((kind, 1)):
            entry = (entry, _legend_entry(kind, 1, 0))
        out.append(entry)
    return out


def _legend_entry(kind: str, role: int, n: int) -> Any:
    from matplotlib.colors import to_rgba
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    colour = EXPLAIN_COLOURS[kind]
    if role == 3:
        return Line2D([], [], ls=":", lw=2.0, color=colour, label=f"blocked move ({n})")
    label = f"{EXPLAIN_LABELS[kind][role]} ({n})"
    if role == 0:
        return Patch(facecolor=to_rgba(colour, 0.45), hatch="xx", edgecolor=colour, label=label)
    return Patch(facecolor="none", edgecolor=colour, ls="--" if role == 1 else "-", lw=2.0 if role == 1 else 2.5, label=label)


def _outlines(scene: SceneGraph, objects: tuple[str, ...]) -> list:
    """Each object's footprint, or its disk (at least 0.1 m, so a point object still shows)."""
    import numpy as np
    from shapely.geometry import Point

    shapes = [o.footprint_at() or Point(o.xy).buffer(max(o.radius, 0.1), 16) for o in map(scene.object, objects)]
    return [np.asarray(g.exterior.coords)[:, :2] for g in shapes]


def _move_ends(r: Any, pos: dict[str, XY]) -> tuple[XY, ...]:
    """A blocked reason's failing move: its end points, or else its end places' centres."""
    if r.kind != "blocked":
        return ()
    ends = list(r.path) if len(r.path) >= 2 else [pos[p] for p in (r.source, r.target) if p in pos]
    return (tuple(ends[0]), tuple(ends[-1])) if len(ends) >= 2 else ()


def _draw_move(c: Canvas, r: Named, colour: str) -> None:
    if r.ends:
        c.ax.annotate("", xy=r.ends[-1], xytext=r.ends[0], zorder=9.2,
                      arrowprops=dict(arrowstyle="-|>", color=colour, lw=2.0, ls=":"))
