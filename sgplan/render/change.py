"""A repair drawn: the old plan's remaining route, what changed between the old scene and the new
one (`sgplan.scene.diff`: places and objects added, removed, moved or changed, outlined), beside
the new plan's route that the still picture draws as any plan's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sgplan.render.canvas import XY, Canvas
from sgplan.scene.model import SceneGraph

if TYPE_CHECKING:
    from sgplan.plan import Plan
    from sgplan.scene.diff import SceneDiff

OLD_ROUTE = "#7b2cbf"
ADDED, REMOVED, CHANGED = "#00a651", "#d7191c", "#ff7f00"


@dataclass(frozen=True)
class Change:
    """The old scene, the old plan's route from step `done` on, and the difference old -> new."""

    old: SceneGraph
    route: tuple[tuple[XY, ...], ...]
    diff: SceneDiff
    done: int = 0

    def points(self, new: SceneGraph) -> list[tuple[str, XY]]:
        """(id, where) of every changed node: in the new scene, or the old one for what it lost."""
        d = self.diff
        old_only = {*d.places.removed, *d.objects.removed}
        pos = [(i, _where(self.old if i in old_only else new, i)) for i in
               (*d.places.added, *d.places.removed, *(c.id for c in d.places.changed),
                *d.objects.added, *d.objects.removed, *(c.id for c in d.objects.changed), *(m.id for m in d.moved))]
        return [(i, xy) for i, xy in pos if xy is not None]


def change_of(old: SceneGraph, new: SceneGraph, old_plan: Plan, new_plan: Plan | None) -> Change:
    """The change a repaired plan answers: its `repair.done` steps of the old plan were driven."""
    from sgplan.plan import FollowPath
    from sgplan.scene.diff import diff_scenes

    repair = (new_plan.repair if new_plan is not None else None) or {}
    done = repair.get("done", 0)
    done = done if isinstance(done, int) and not isinstance(done, bool) and done >= 0 else 0
    route = tuple(tuple(m.path) for m in old_plan.motion[done:] if isinstance(m, FollowPath))
    return Change(old, route, diff_scenes(old, new), done)


def _where(scene: SceneGraph, i: str) -> XY | None:
    if i in scene.place_position:
        return scene.place(i).centroid
    return scene.object(i).xy if i in scene.object_index else None


def draw_change(c: Canvas, ch: Change) -> list:
    """Every layer of the change on one canvas; returns the legend entries (counts of what is drawn)."""
    legend = _route(c, ch)
    d = ch.diff
    for scene, ids, colour, ls, what in ((c.scene, d.places.added, ADDED, "-", "places added"),
                                         (ch.old, d.places.removed, REMOVED, "--", "places removed"),
                                         (c.scene, [x.id for x in d.places.changed], CHANGED, "-", "places changed")):
        legend += _places(c, scene, list(ids), colour, ls, what)
    for scene, ids, colour, ls, what in ((c.scene, d.objects.added, ADDED, "-", "objects added"),
                                         (ch.old, d.objects.removed, REMOVED, "--", "objects removed"),
                                         (c.scene, [x.id for x in d.objects.changed], CHANGED, "-", "objects changed")):
        legend += _objects(c, scene, list(ids), colour, ls, what)
    return legend + _moved(c, ch)


def _route(c: Canvas, ch: Change) -> list:
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    paths = [np.asarray(p) for p in ch.route if len(p) >= 2]
    if not paths:
        return []
    c.ax.add_collection(LineCollection(paths, colors=OLD_ROUTE, linewidths=1.6, linestyles="--", zorder=6.9))
    return [Line2D([], [], color=OLD_ROUTE, lw=1.6, ls="--", label=f"old route, from step {ch.done} ({len(paths)} moves)")]


def _places(c: Canvas, scene: SceneGraph, ids: list[str], colour: str, ls: str, what: str) -> list:
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    rings = [np.asarray(scene.place(i).polygon.exterior.coords)[:, :2] for i in ids if i in scene.place_position]
    if not rings:
        return []
    c.ax.add_collection(PolyCollection(rings, facecolors="none", edgecolors=colour, linestyles=ls, linewidths=2.2, zorder=8.3))
    return [Patch(facecolor="none", edgecolor=colour, ls=ls, lw=2.2, label=f"{what} ({len(rings)})")]


def _objects(c: Canvas, scene: SceneGraph, ids: list[str], colour: str, ls: str, what: str) -> list:
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D

    objs = [scene.object(i) for i in ids if i in scene.object_index]
    if not objs:
        return []
    c.ax.add_collection(PolyCollection([np.asarray(o.outline_at().buffer(0.15).exterior.coords)[:, :2] for o in objs],
                                       facecolors="none", edgecolors=colour, linestyles=ls, linewidths=2.2, zorder=8.3))
    c.ax.scatter([o.xy[0] for o in objs], [o.xy[1] for o in objs], marker="o", s=90, facecolors="none", edgecolors=colour,
                 linewidths=1.6, zorder=8.3)  # at city scale the outline is a few pixels
    return [Line2D([], [], marker="o", ms=9, ls=ls, mfc="none", mec=colour, color=colour, label=f"{what} ({len(objs)})")]


def _moved(c: Canvas, ch: Change) -> list:
    from matplotlib.lines import Line2D

    moved = [m for m in ch.diff.moved if m.id in c.scene.object_index]
    for m in moved:
        c.ax.annotate("", xy=m.to_xy, xytext=m.from_xy, zorder=8.4,
                      arrowprops=dict(arrowstyle="-|>", color=CHANGED, lw=1.8))
    if not moved:
        return []
    c.ax.scatter([m.to_xy[0] for m in moved], [m.to_xy[1] for m in moved], marker="o", s=90, facecolors="none",
                 edgecolors=CHANGED, linewidths=1.6, zorder=8.3)
    return [Line2D([], [], marker="o", ms=9, ls="-", mfc="none", mec=CHANGED, color=CHANGED, label=f"objects moved ({len(moved)})")]


def change_windows(ch: Change | None, new: SceneGraph) -> list[Any]:
    """On a scene wider than the large span, insets around what changed (overlapping ones merged)."""
    from sgplan.render.focus import LARGE_SPAN, MIN_SPAN, Window, around, merged

    x0, y0, x1, y1 = new.bounds
    if ch is None or max(x1 - x0, y1 - y0) <= LARGE_SPAN:
        return []
    return merged([Window(b, f"changed {i}", (i,)) for i, xy in ch.points(new) if (b := around([xy], 2 * MIN_SPAN))])
