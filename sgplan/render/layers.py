"""The scene's layers on one canvas: places by terrain, the place graph, objects, the mesh,
hazards. Each layer is one collection (not one artist per place), so a city draws in seconds;
each returns its legend entries, counting what it drew."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from sgplan.render.canvas import Canvas
from sgplan.render.style import terrain_colours
from sgplan.scene.model import SceneGraph

if TYPE_CHECKING:
    from sgplan.problem import Problem


def rings(scene: SceneGraph, idx: Iterable[int]) -> list:
    import numpy as np

    return [np.asarray(scene.places[i].polygon.exterior.coords)[:-1, :2] for i in idx]


def scene_colours(scene: SceneGraph) -> dict[tuple[str, bool], str]:
    return terrain_colours((p.terrain, p.traversable) for p in scene.places)


def draw_places(c: Canvas, colours: dict[tuple[str, bool], str]) -> None:
    """Places coloured by terrain, holes in white."""
    import numpy as np
    from matplotlib.collections import PolyCollection

    places = [c.scene.places[i] for i in c.shown]
    faces = [colours[(p.terrain, p.traversable)] for p in places]
    c.ax.add_collection(
        PolyCollection(rings(c.scene, c.shown), facecolors=faces, edgecolors="#ffffff" if not c.big else "#f4f4f4",
                       linewidths=0.15 if c.big else 0.6, zorder=1)
    )
    holes = [np.asarray(r.coords)[:, :2] for p in places for r in p.polygon.interiors]
    if holes:
        c.ax.add_collection(PolyCollection(holes, facecolors="white", edgecolors="none", zorder=1.1))


def draw_place_graph(c: Canvas) -> None:
    import numpy as np
    from matplotlib.collections import LineCollection

    scene = c.scene
    if scene.edges:
        ends = scene.edge_ends
        if len(c.shown) < len(scene.places):
            keep = np.zeros(len(scene.places), dtype=bool)
            keep[c.shown] = True
            ends = ends[keep[ends[:, 0]] | keep[ends[:, 1]]]
        cent = np.array([c.pos[p.id] for p in scene.places]) if len(ends) else np.zeros((0, 2))
        segs = np.stack([cent[ends[:, 0]], cent[ends[:, 1]]], axis=1) if len(ends) else []
        c.ax.add_collection(LineCollection(segs, colors="#3060a0", linewidths=0.12 if c.big else 0.5,
                                           alpha=0.35 if c.big else 0.6, zorder=2))
    if not c.big and len(c.shown):
        xy = np.array([c.pos[scene.places[i].id] for i in c.shown])
        c.ax.scatter(xy[:, 0], xy[:, 1], s=4, c="#3060a0", alpha=0.6, zorder=2, linewidths=0)


def terrain_legend(scene: SceneGraph, colours: dict[tuple[str, bool], str]) -> list:
    """The terrains present, most frequent first, with their counts."""
    from matplotlib.patches import Patch

    counts: dict[tuple[str, bool], int] = {}
    for p in scene.places:
        counts[(p.terrain, p.traversable)] = counts.get((p.terrain, p.traversable), 0) + 1
    terr = sorted(counts.items(), key=lambda kv: -kv[1])[:8]
    return [Patch(facecolor=colours[k], edgecolor="#999999",
                  label=f"{k[0]}{'' if k[1] else ' (blocked)'} ({n:,})") for k, n in terr]


def draw_objects(c: Canvas, height: float) -> list:
    """Disks as circles, footprints as polygons; objects above the robot's height hollow."""
    from matplotlib.patches import Patch

    objects = [o for o in c.scene.objects if c.contains(o.xy, 2 * o.radius + 1.0)]
    low = [o for o in objects if o.blocks_below(height)]
    high = [o for o in objects if not o.blocks_below(height)]
    for group, face, z in ((low, "#8b4513", 5), (high, "none", 5.1)):
        _object_group(c, group, face, z)
    legend = [Patch(facecolor="#8b4513", edgecolor="black", label=f"objects ({len(low)})")] if low else []
    if high:
        legend.append(Patch(facecolor="none", edgecolor="#8b4513", label=f"objects above {height:g} m ({len(high)})"))
    return legend


def _object_group(c: Canvas, group: list, face: str, z: float) -> None:
    import numpy as np
    from matplotlib.collections import EllipseCollection, PolyCollection

    edge = "black" if face != "none" else "#8b4513"
    disks = [o for o in group if o.footprint is None]
    if disks:
        d = np.array([max(2 * o.radius, 1e-3) for o in disks])
        c.ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=np.array([o.xy for o in disks]),
                                              offset_transform=c.ax.transData, facecolors=face,
                                              edgecolors=edge, linewidths=0.2, zorder=z))
    boxes = [np.asarray(o.footprint) for o in group if o.footprint is not None]
    if boxes:
        c.ax.add_collection(PolyCollection(boxes, facecolors=face, edgecolors=edge,
                                           linewidths=0.3 if face != "none" else 0.8, zorder=z))


def draw_mesh(c: Canvas) -> list:
    from matplotlib.patches import Patch

    scene = c.scene
    if not scene.mesh_obstacles:
        return []
    c.ax.add_patch(_compound_patch(scene.mesh_obstacles, facecolor="#303040", edgecolor="#101018",
                                   linewidth=0.3, zorder=4.5))
    return [Patch(facecolor="#303040", label=f"mesh obstacles ({scene.mesh_obstacle_count})")]


def draw_hazards(c: Canvas, problem: Problem | None, inspected: set[str], before: frozenset[str] = frozenset()) -> list:
    """Hazard disks of the suspicious objects (faint once inspected, by the plan or `before` it),
    each with a × (at city scale a 2 m disk is smaller than a pixel), the inspected ones ringed."""
    import numpy as np
    from matplotlib.collections import EllipseCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    susp = dict(problem.suspicious) if problem is not None else {}
    if not susp:
        return []
    objs = [c.scene.object(o) for o in susp]
    xy = np.array([o.xy for o in objs])
    d = np.array([2 * susp[o.id] for o in objs])
    # an inspected object's hazard is gone: drawn faint so the picture still shows where it was
    fc = [(0.9, 0.1, 0.1, 0.07 if o.id in inspected or o.id in before else 0.25) for o in objs]
    c.ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=xy,
                                          offset_transform=c.ax.transData, facecolors=fc,
                                          edgecolors=(0.8, 0.0, 0.0, 0.8), linewidths=0.8, zorder=6))
    c.ax.scatter(xy[:, 0], xy[:, 1], marker="x", s=28, c="#d00000", linewidths=1.2, zorder=6.5)
    legend: list = [(Patch(facecolor=(0.9, 0.1, 0.1, 0.25), edgecolor=(0.8, 0, 0, 0.8), label=f"hazards ({len(objs)})"),
                     Line2D([], [], marker="x", ls="", color="#d00000", mew=1.2))]
    for ids, colour, what in ((inspected, "#00a000", "inspected"), (before - inspected, "#707070", "inspected before")):
        done = [o.xy for o in objs if o.id in ids]
        if done:
            a = np.array(done)
            c.ax.scatter(a[:, 0], a[:, 1], marker="o", s=60, facecolors="none", edgecolors=colour, linewidths=1.8, zorder=8)
            legend.append(Line2D([], [], marker="o", ls="", mfc="none", mec=colour, mew=1.8, label=f"{what} ({len(done)})"))
    return legend


def _compound_patch(polygons, **style):  # type: ignore[no-untyped-def]
    """One patch for many polygons with holes (exteriors counter-clockwise, holes clockwise)."""
    import numpy as np
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    verts, codes = [], []
    for poly in polygons:
        poly = shapely.orient_polygons(poly)
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)[:, :2]
            verts.append(xy)
            codes.append(np.r_[MplPath.MOVETO, np.full(len(xy) - 2, MplPath.LINETO), MplPath.CLOSEPOLY])
    return PathPatch(MplPath(np.concatenate(verts), np.concatenate(codes)), **style)
