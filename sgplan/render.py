"""Pictures of scenes, problems and plans (PNG, matplotlib's Agg canvas).

Everything is drawn with collections (one artist per layer, not one per place) so a city of
~18,000 places renders in a few seconds. The figure is built on an explicit Agg canvas, never
through pyplot, so rendering touches no global matplotlib state and needs no display.
"""

from __future__ import annotations

import io
import zlib
from dataclasses import dataclass
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sgplan.io import atomic_write_bytes
from sgplan.scene.model import SceneGraph

if TYPE_CHECKING:
    from sgplan.plan import Plan
    from sgplan.problem import Problem

# Terrain → fill colour; unknown terrains get a stable colour from their name.
TERRAIN_COLOURS = {
    "road": "#b9b9b9",
    "street": "#b9b9b9",
    "sidewalk": "#ddd6c8",
    "crosswalk": "#eeeeee",
    "floor": "#e8dcc4",
    "ground": "#d8cfb8",
    "grass": "#a9d18e",
    "park": "#a9d18e",
    "dirt": "#c9a97a",
    "sand": "#e8d79b",
    "water": "#8ec1e8",
    "building": "#5f5f6e",
    "wall": "#5f5f6e",
    "obstacle": "#5f5f6e",
}
_PALETTE = ("#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#fccde5", "#bc80bd", "#ccebc5")
BLOCKED = "#4a4a55"


def terrain_colour(terrain: str, traversable: bool) -> str:
    c = TERRAIN_COLOURS.get(terrain.lower())
    if c is not None:
        return c
    if not traversable:
        return BLOCKED
    return _PALETTE[zlib.crc32(terrain.encode()) % len(_PALETTE)]


def _rings(scene: SceneGraph, idx: Iterable[int]) -> list:
    import numpy as np

    return [np.asarray(scene.places[i].polygon.exterior.coords)[:-1, :2] for i in idx]


@dataclass(frozen=True)
class Marked:
    """One reason of a plan's explanation as drawn: its kind, the ids (places, objects) it marked,
    and the pixel box of those marks in the PNG (x0, y0, x1, y1 from the top left)."""

    kind: str
    ids: tuple[str, ...]
    box: tuple[int, int, int, int] | None


@dataclass(frozen=True)
class Drawing:
    """What `render` drew beyond the scene: each reason of the plan's explanation."""

    explained: tuple[Marked, ...] = ()


def render(scene: SceneGraph, out: str | Path, **how: Any) -> Drawing:
    """Draw `scene` (see `render_png`) to the PNG file `out`."""
    png, drawing = render_png(scene, **how)
    atomic_write_bytes(out, png)  # temp file beside `out`, then os.replace
    return drawing


def render_png(
    scene: SceneGraph,
    *,
    problem: Problem | None = None,
    plan: Plan | None = None,
    highlight_places: Iterable[str] = (),
    place_path: Sequence[str] = (),
    title: str | None = None,
    dpi: int = 150,
) -> tuple[bytes, Drawing]:
    """`scene` (and the problem's start and hazards, the plan's trajectory and the reasons it is
    not solved) as PNG bytes, and what was drawn beyond the scene."""
    fig, ax = _figure(scene, dpi)
    big = len(scene.places) > 2000  # thinner strokes so a city does not turn into ink
    pos = {p.id: p.centroid for p in scene.places}
    _draw_places(ax, scene, big)
    _draw_place_graph(ax, scene, pos, big)
    trajectory = _trajectory(plan)
    legend = _draw_visits(ax, scene, problem, trajectory)
    legend += _draw_highlights(ax, scene, highlight_places, place_path, pos, big)
    legend += _draw_objects(ax, scene, problem.robot.height if problem is not None else 1.0)
    legend += _draw_mesh(ax, scene)
    legend += _draw_hazards(ax, scene, problem, plan)
    legend += _draw_manipulation(ax, scene, plan, problem)
    legend += _draw_trajectory(ax, trajectory, problem)
    explained, more = _draw_explanation(ax, scene, plan, pos, big)
    _frame(ax, scene, title, _terrain_legend(scene) + legend + more)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue(), Drawing(tuple(Marked(kind, ids, _pixel_box(fig, ax, xy)) for kind, ids, xy in explained))


def _figure(scene: SceneGraph, dpi: int):  # type: ignore[no-untyped-def]
    """A figure on its own Agg canvas, sized to the scene's aspect, and its one axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x0, y0, x1, y1 = scene.bounds
    w, h = max(x1 - x0, 1e-3), max(y1 - y0, 1e-3)
    width = 11.0
    # the legend takes ~3 in on the right; title and axis labels ~1.3 in
    height = min(max((width - 3.2) * h / w, 3.0), 16.0) + 1.3
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_aspect("equal")
    ax.set_facecolor("white")
    return fig, ax


def _draw_places(ax, scene: SceneGraph, big: bool) -> None:  # type: ignore[no-untyped-def]
    """Places coloured by terrain, holes in white."""
    import numpy as np
    from matplotlib.collections import PolyCollection

    faces = [terrain_colour(p.terrain, p.traversable) for p in scene.places]
    ax.add_collection(
        PolyCollection(_rings(scene, range(len(scene.places))), facecolors=faces, edgecolors="#ffffff" if not big else "#f4f4f4",
                       linewidths=0.15 if big else 0.6, zorder=1)
    )
    holes = [np.asarray(r.coords)[:, :2] for p in scene.places for r in p.polygon.interiors]
    if holes:
        ax.add_collection(PolyCollection(holes, facecolors="white", edgecolors="none", zorder=1.1))


def _draw_place_graph(ax, scene: SceneGraph, pos: dict[str, tuple[float, float]], big: bool) -> None:  # type: ignore[no-untyped-def]
    import numpy as np
    from matplotlib.collections import LineCollection

    if scene.edges:
        segs = [(pos[a], pos[b]) for a, b in scene.edges]
        ax.add_collection(LineCollection(segs, colors="#3060a0", linewidths=0.12 if big else 0.5,
                                         alpha=0.35 if big else 0.6, zorder=2))
    if not big:
        c = np.array(list(pos.values()))
        ax.scatter(c[:, 0], c[:, 1], s=4, c="#3060a0", alpha=0.6, zorder=2, linewidths=0)


def _draw_visits(ax, scene: SceneGraph, problem: Problem | None, trajectory: list) -> list:  # type: ignore[no-untyped-def]
    """The places the trajectory visits, tinted."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    if not trajectory or problem is None:
        return []
    from sgplan.verify import visited_places

    index = {p.id: i for i, p in enumerate(scene.places)}
    visited = {problem.start_place.id, *visited_places(scene, [xy for path in trajectory for xy in path])}
    ax.add_collection(PolyCollection(_rings(scene, (index[v] for v in sorted(visited))), facecolors="#ffb000",
                                     edgecolors="none", alpha=0.35, zorder=1.5))
    return [Patch(facecolor="#ffb000", alpha=0.35, label=f"visited places ({len(visited)})")]


def _draw_highlights(ax, scene: SceneGraph, highlight_places: Iterable[str], place_path: Sequence[str],  # type: ignore[no-untyped-def]
                     pos: dict[str, tuple[float, float]], big: bool) -> list:
    """The kept places outlined, and the place path dashed."""
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    legend: list = []
    index = {p.id: i for i, p in enumerate(scene.places)}
    kept = [index[p] for p in highlight_places if p in index]
    if kept:
        ax.add_collection(PolyCollection(_rings(scene, kept), facecolors="none", edgecolors="#7b2cbf",
                                         linewidths=1.0 if big else 1.6, zorder=3))
        if big:  # at city scale a place is a few pixels: mark it too
            c = np.array([scene.places[i].centroid for i in kept])
            ax.scatter(c[:, 0], c[:, 1], marker="s", s=22, facecolors="none", edgecolors="#7b2cbf",
                       linewidths=1.2, zorder=3)
        legend.append(Patch(facecolor="none", edgecolor="#7b2cbf", label=f"kept places ({len(kept)})"))
    pp = [pos[p] for p in place_path if p in pos]
    if len(pp) >= 2:
        a = np.array(pp)
        ax.plot(a[:, 0], a[:, 1], "--", color="#7b2cbf", lw=1.0, zorder=4)
        legend.append(Line2D([], [], ls="--", color="#7b2cbf", label="place path"))
    return legend


def _draw_mesh(ax, scene: SceneGraph) -> list:  # type: ignore[no-untyped-def]
    from matplotlib.patches import Patch

    if not scene.mesh_obstacles:
        return []
    ax.add_patch(_compound_patch(scene.mesh_obstacles, facecolor="#303040", edgecolor="#101018",
                                 linewidth=0.3, zorder=4.5))
    return [Patch(facecolor="#303040", label=f"mesh obstacles ({scene.mesh_obstacle_count})")]


def _draw_hazards(ax, scene: SceneGraph, problem: Problem | None, plan: Plan | None) -> list:  # type: ignore[no-untyped-def]
    """Hazard disks of the suspicious objects (faint once inspected) and the inspected ones ringed."""
    import numpy as np
    from matplotlib.collections import EllipseCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    susp = dict(problem.suspicious) if problem is not None else {}
    if not susp:
        return []
    inspected = _inspected(plan)
    objs = [scene.object(o) for o in susp]
    xy = np.array([o.xy for o in objs])
    d = np.array([2 * susp[o.id] for o in objs])
    # an inspected object's hazard is gone: drawn faint so the picture still shows where it was
    fc = [(0.9, 0.1, 0.1, 0.07 if o.id in inspected else 0.25) for o in objs]
    ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=xy,
                                        offset_transform=ax.transData, facecolors=fc,
                                        edgecolors=(0.8, 0.0, 0.0, 0.8), linewidths=0.8, zorder=6))
    legend = [Patch(facecolor=(0.9, 0.1, 0.1, 0.25), edgecolor=(0.8, 0, 0, 0.8), label="hazards (suspicious)")]
    # a marker too: at city scale a 2 m disk is smaller than a pixel
    ax.scatter(xy[:, 0], xy[:, 1], marker="x", s=28, c="#d00000", linewidths=1.2, zorder=6.5)
    done = [scene.object(o).xy for o in susp if o in inspected]
    if done:
        a = np.array(done)
        ax.scatter(a[:, 0], a[:, 1], marker="o", s=60, facecolors="none", edgecolors="#00a000",
                   linewidths=1.8, zorder=8)
        legend.append(Line2D([], [], marker="o", ls="", mfc="none", mec="#00a000", mew=1.8, label="inspected"))
    return legend


def _draw_trajectory(ax, trajectory: list, problem: Problem | None) -> list:  # type: ignore[no-untyped-def]
    """The trajectory in red and the robot's start as a star."""
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    legend = []
    if trajectory:
        ax.add_collection(LineCollection([np.asarray(p) for p in trajectory if len(p) >= 2], colors="#d00000",
                                         linewidths=1.4, zorder=7))
        legend.append(Line2D([], [], color="#d00000", lw=1.4, label="trajectory"))
    if problem is not None:
        sx, sy = problem.robot.start_xy
        ax.plot([sx], [sy], marker="*", ms=14, mfc="#ffd700", mec="black", mew=0.8, ls="", zorder=9)
        legend.append(Line2D([], [], marker="*", ms=12, mfc="#ffd700", mec="black", ls="", label="robot start"))
    return legend


def _terrain_legend(scene: SceneGraph) -> list:
    """The terrains present, most frequent first."""
    from matplotlib.patches import Patch

    counts: dict[tuple[str, bool], int] = {}
    for p in scene.places:
        counts[(p.terrain, p.traversable)] = counts.get((p.terrain, p.traversable), 0) + 1
    terr = sorted(counts.items(), key=lambda kv: -kv[1])[:8]
    return [Patch(facecolor=terrain_colour(t, tr), edgecolor="#999999",
                  label=f"{t}{'' if tr else ' (blocked)'}") for (t, tr), _ in terr]


def _frame(ax, scene: SceneGraph, title: str | None, legend: list) -> None:  # type: ignore[no-untyped-def]
    """Limits, labels, the title with the scene's counts, and the legend beside the axes."""
    x0, y0, x1, y1 = scene.bounds
    pad = 0.02 * max(max(x1 - x0, 1e-3), max(y1 - y0, 1e-3))
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.tick_params(labelsize=8)
    counts_txt = f"{len(scene.places):,} places, {len(scene.edges):,} edges, {len(scene.objects):,} objects"
    # Names come from files and perception labels: plain text, never mathtext (`$\frac{$`).
    ax.set_title(f"{title or scene.name}\n{counts_txt}", fontsize=10, parse_math=False)
    leg = ax.legend(handles=legend, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    for text in leg.get_texts():
        text.set_parse_math(False)


def _draw_objects(ax, scene: SceneGraph, height: float) -> list:  # type: ignore[no-untyped-def]
    """Disks as circles, footprints as polygons; objects above the robot's height hollow."""
    import numpy as np
    from matplotlib.collections import EllipseCollection, PolyCollection
    from matplotlib.patches import Patch

    if not scene.objects:
        return []
    legend = []
    low = [o for o in scene.objects if o.blocks_below(height)]
    high = [o for o in scene.objects if not o.blocks_below(height)]
    for group, face, z in ((low, "#8b4513", 5), (high, "none", 5.1)):
        disks = [o for o in group if o.footprint is None]
        if disks:
            d = np.array([max(2 * o.radius, 1e-3) for o in disks])
            ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=np.array([o.xy for o in disks]),
                                                offset_transform=ax.transData, facecolors=face,
                                                edgecolors="black" if face != "none" else "#8b4513", linewidths=0.2, zorder=z))
        boxes = [np.asarray(o.footprint) for o in group if o.footprint is not None]
        if boxes:
            ax.add_collection(PolyCollection(boxes, facecolors=face, edgecolors="black" if face != "none" else "#8b4513",
                                             linewidths=0.3 if face != "none" else 0.8, zorder=z))
    legend.append(Patch(facecolor="#8b4513", edgecolor="black", label=f"objects ({len(low)})"))
    if high:
        legend.append(Patch(facecolor="none", edgecolor="#8b4513", label=f"objects above {height:g} m ({len(high)})"))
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


def _trajectory(plan: Plan | None) -> list[list[tuple[float, float]]]:
    if plan is None:
        return []
    from sgplan.plan import FollowPath

    return [list(m.path) for m in plan.motion if isinstance(m, FollowPath)]


def _hand_steps(plan: Plan | None, start: tuple[float, float]) -> tuple[list, list]:
    """(robot xy, object) of each Pick and (robot xy, object, placed xy) of each Place, in order."""
    from sgplan.plan import FollowPath, Pick, PlaceObject

    picks: list = []
    places: list = []
    here = start
    for m in plan.motion if plan is not None else ():
        if isinstance(m, FollowPath):
            here = m.path[-1]
        elif isinstance(m, Pick):
            picks.append((here, m.object))
        elif isinstance(m, PlaceObject):
            places.append((here, m.object, m.position))
    return picks, places


def _draw_manipulation(ax, scene: SceneGraph, plan: Plan | None, problem: Problem | None) -> list:  # type: ignore[no-untyped-def]
    """Picked objects' old spots (hollow), where they were put (filled), the move between, and
    the robot's positions at each pick and place; returns the legend entries."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    if problem is None:
        return []
    picks, places = _hand_steps(plan, problem.robot.start_xy)
    if not picks:
        return []
    for _here, oid in picks:
        o = scene.object(oid)
        ax.add_patch(Circle(o.xy, max(o.radius, 0.05), facecolor="none", edgecolor="#1f4fd1", ls="--", lw=1.0, zorder=8))
    for _here, oid, pos in places:
        o = scene.object(oid)
        ax.add_patch(Circle(pos, max(o.radius, 0.05), facecolor="#1f4fd1", edgecolor="black", lw=0.6, zorder=8))
        ax.annotate("", xy=pos, xytext=o.xy, arrowprops=dict(arrowstyle="->", color="#1f4fd1", lw=1.0), zorder=8)
    ax.scatter([h[0] for h, _ in picks], [h[1] for h, _ in picks], marker="^", s=40, c="#1f4fd1", zorder=9.5)
    if places:
        ax.scatter([h[0] for h, _o, _p in places], [h[1] for h, _o, _p in places], marker="v", s=40, c="#1f4fd1", zorder=9.5)
    return [
        Line2D([], [], marker="o", ls="--", mfc="none", mec="#1f4fd1", label="picked from"),
        Line2D([], [], marker="o", ls="", mfc="#1f4fd1", mec="black", label=f"placed ({len(places)})"),
        Line2D([], [], marker="^", ls="", color="#1f4fd1", label="robot at pick / place (v)"),
    ]


# Explanation kind -> colour of what it marks: cut places, covering objects, the failing move.
EXPLAIN_COLOURS = {"cut": "#e0005a", "covered": "#ff00c8", "no_pose": "#ff00c8", "blocked": "#00b4d8",
                   "unsolvable_task": "#6a00f4", "timeout": "#8a8a00"}


def _marks(r) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:  # type: ignore[no-untyped-def]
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
    return (), r.places, r.objects


def _draw_explanation(ax, scene: SceneGraph, plan: Plan | None, pos: dict[str, tuple[float, float]], big: bool):  # type: ignore[no-untyped-def]
    """Each reason of the plan's explanation in its kind's colour: the places it blames hatched,
    the places it is about outlined, the objects it names outlined thick, a failing move as a
    dotted arrow. Ids the scene does not have are skipped. Returns (what was marked, legend)."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Patch

    drawn: list = []
    kinds: dict[str, list] = {}
    index = {p.id: i for i, p in enumerate(scene.places)}
    for r in plan.explanation if plan is not None else ():
        colour = EXPLAIN_COLOURS[r.kind]
        filled, outlined, objects = (tuple(i for i in ids if i in known) for ids, known in
                                     zip(_marks(r), (index, index, scene.object_index)))
        rings = [_rings(scene, (index[p] for p in filled)), _rings(scene, (index[p] for p in outlined)), _outlines(scene, objects)]
        if filled:
            ax.add_collection(PolyCollection(rings[0], facecolors=[to_rgba(colour, 0.45)], edgecolors=colour,
                                             hatch="xx", linewidths=1.5, zorder=3.5))
        if outlined:
            ax.add_collection(PolyCollection(rings[1], facecolors="none", edgecolors=colour, linestyles="--",
                                             linewidths=2.0, zorder=8.4))
        if objects:
            ax.add_collection(PolyCollection(rings[2], facecolors="none", edgecolors=colour, linewidths=2.5, zorder=8.5))
        if big and (filled or outlined):  # at city scale a place is a few pixels: mark it too
            c = [pos[p] for p in (*filled, *outlined)]
            ax.scatter([x for x, _ in c], [y for _, y in c], marker="s", s=30, facecolors="none", edgecolors=colour,
                       linewidths=1.5, zorder=8.6)
        ends = _draw_move(ax, r, pos, colour)
        drawn.append((r.kind, tuple(dict.fromkeys((*filled, *outlined, *objects))), [*(xy for ring in rings for pts in ring for xy in pts), *ends]))
        kinds.setdefault(r.kind, []).append(r)
    legend = [Patch(facecolor=to_rgba(EXPLAIN_COLOURS[k], 0.45), hatch="xx", edgecolor=EXPLAIN_COLOURS[k],
                    label=_legend_label(rs)) for k, rs in kinds.items()]
    return tuple(drawn), legend


def _outlines(scene: SceneGraph, objects: Iterable[str]) -> list:
    """Each object's footprint, or its disk (at least 0.1 m, so a point object still shows)."""
    import numpy as np
    from shapely.geometry import Point

    shapes = [o.footprint_at() or Point(o.xy).buffer(max(o.radius, 0.1), 16) for o in map(scene.object, objects)]
    return [np.asarray(g.exterior.coords)[:, :2] for g in shapes]


def _draw_move(ax, r, pos: dict[str, tuple[float, float]], colour: str) -> list:  # type: ignore[no-untyped-def]
    """A blocked reason's failing move as a dotted arrow: its end points, or else its end places'
    centres; returns the two ends (none for other reasons)."""
    if r.kind != "blocked":
        return []
    ends = list(r.path) if len(r.path) >= 2 else [pos[p] for p in (r.source, r.target) if p in pos]
    if len(ends) < 2:
        return []
    ax.annotate("", xy=ends[-1], xytext=ends[0], zorder=9.2, arrowprops=dict(arrowstyle="-|>", color=colour, lw=2.0, ls=":"))
    return [ends[0], ends[-1]]


def _pixel_box(fig, ax, xy: list) -> tuple[int, int, int, int] | None:  # type: ignore[no-untyped-def]
    """The extent of these data points in the saved PNG's pixels, from its top left (None: no points)."""
    import numpy as np

    if not xy:
        return None
    px = ax.transData.transform(np.asarray(xy, dtype=float))
    height = fig.bbox.height
    (x0, y0), (x1, y1) = px.min(axis=0), px.max(axis=0)
    return (int(x0), int(height - y1), int(np.ceil(x1)), int(np.ceil(height - y0)))


_EXPLAIN_LABELS = {"cut": "cut (avoided places)", "covered": "covered goal place", "no_pose": "no free pose",
                   "blocked": "blocked move", "unsolvable_task": "unsolvable task", "timeout": "timed out on"}


def _legend_label(reasons: Sequence) -> str:
    return f"{_EXPLAIN_LABELS[reasons[0].kind]} ({len(reasons)})"


def _inspected(plan: Plan | None) -> set[str]:
    if plan is None:
        return set()
    from sgplan.plan import InspectObject

    return {m.object for m in plan.motion if isinstance(m, InspectObject)}
