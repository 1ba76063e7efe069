"""The interactive view's columns, built with numpy over the whole scene at once (kitti 160x160
has 179,512 places): each terrain's places (rectangles as four numbers), the places as one
picture for a large scene's overview, NaN-separated outlines of the places a goal or a reason
names (one glyph, not one per place), the hover points of places, objects and regions with their ids, labels, terrains and
regions, the place graph's segments. Coordinates are float32: half the file, and a millimetre
at 10 km."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sgplan.scene.model import SceneGraph


def _nan_joined(coords: Any, owner: Any, keep: Any) -> tuple[Any, Any]:
    """The rings of the kept owners as two flat arrays (x, y), one NaN between rings."""
    import numpy as np

    sel = keep[owner]
    xy, own = coords[sel], owner[sel]
    if not len(xy):
        return np.zeros(0, np.float32), np.zeros(0, np.float32)
    breaks = np.flatnonzero(np.diff(own)) + 1
    x = np.insert(xy[:, 0], breaks, np.nan).astype(np.float32)
    y = np.insert(xy[:, 1], breaks, np.nan).astype(np.float32)
    return x, y


def _exteriors(scene: SceneGraph) -> tuple[Any, Any]:
    """Every place's exterior ring: (coordinates, the place index of each)."""
    import shapely

    return shapely.get_coordinates(shapely.get_exterior_ring(scene.polygons), return_index=True)


def place_shapes(scene: SceneGraph, colours: dict[tuple[str, bool], str]) -> list[tuple[str, str, dict, list, list]]:
    """(terrain label, colour, its rectangles as quad columns, the other rings' xs, ys) per terrain:
    an axis-aligned rectangle is four numbers, drawn without a path (the generated maps are all
    rectangles); other shapes are patches."""
    import numpy as np

    polys = scene.polygons
    b, rect = _rectangles(scene)
    b = b.astype(np.float32)
    kinds = [(p.terrain, p.traversable) for p in scene.places]
    out = []
    for kind, colour in colours.items():
        mine = np.fromiter((k == kind for k in kinds), bool, len(kinds))
        q = b[mine & rect]
        quads = {"left": q[:, 0], "bottom": q[:, 1], "right": q[:, 2], "top": q[:, 3]}
        rings = [np.asarray(polys[i].exterior.coords, np.float32)[:-1, :2] for i in np.flatnonzero(mine & ~rect)]
        out.append((f"{kind[0]}{'' if kind[1] else ' (blocked)'}", colour, quads, [r[:, 0] for r in rings], [r[:, 1] for r in rings]))
    return out


def place_picture(scene: SceneGraph, colours: dict[tuple[str, bool], str], pixels: int = 1024) -> tuple[Any, tuple]:
    """The places as one RGBA picture, `pixels` on the longer side, transparent where there is no
    place, its first row the bottom one (as Bokeh wants it); and where it goes (x, y, width,
    height in metres). Rectangles are painted with numpy, other shapes by matplotlib's Agg."""
    import numpy as np

    x0, y0, x1, y1 = scene.bounds
    w, h = max(x1 - x0, 1e-3), max(y1 - y0, 1e-3)
    px, py = (pixels, max(int(pixels * h / w), 1)) if w >= h else (max(int(pixels * w / h), 1), pixels)
    image = np.zeros((py, px), np.uint32)
    b, rect = _rectangles(scene)
    cols = np.clip(((b[:, [0, 2]] - x0) / w * px).round().astype(np.int64), 0, px)
    rows = np.clip(((b[:, [1, 3]] - y0) / h * py).round().astype(np.int64), 0, py)
    cols[:, 1], rows[:, 1] = np.maximum(cols[:, 1], cols[:, 0] + 1), np.maximum(rows[:, 1], rows[:, 0] + 1)
    kinds = [(p.terrain, p.traversable) for p in scene.places]
    for kind, colour in colours.items():
        mine = np.fromiter((k == kind for k in kinds), bool, len(kinds))
        image[_covered(rows[mine & rect], cols[mine & rect], py, px)] = _rgba(colour)
    if not rect.all():
        shapes = _agg_picture(scene.polygons[~rect], [colours[k] for k, r in zip(kinds, rect) if not r], (x0, y0, x1, y1), px, py)
        image = np.where(shapes >> 24 > 0, shapes, image)
    return image, (x0, y0, w, h)


def _rectangles(scene: SceneGraph) -> tuple[Any, Any]:
    """The places' bounds, and which places are axis-aligned rectangles."""
    import numpy as np
    import shapely

    polys = scene.polygons
    b = shapely.bounds(polys)
    rect = ((shapely.get_num_coordinates(polys) == 5) & (shapely.get_num_interior_rings(polys) == 0)
            & np.isclose(shapely.area(polys), (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), rtol=1e-5))
    return b, rect


def _covered(rows: Any, cols: Any, py: int, px: int) -> Any:
    """The pixels the boxes cover: +1/-1 at their corners, summed along both axes."""
    import numpy as np

    diff = np.zeros((py + 1, px + 1), np.int32)
    for r, c, v in ((0, 0, 1), (0, 1, -1), (1, 0, -1), (1, 1, 1)):
        np.add.at(diff, (rows[:, r], cols[:, c]), v)
    return diff.cumsum(axis=0).cumsum(axis=1)[:py, :px] > 0


def _rgba(colour: str) -> Any:
    import numpy as np
    from matplotlib.colors import to_rgba_array

    return (to_rgba_array(colour)[0] * 255).round().astype(np.uint8).view(np.uint32)[0]


def _agg_picture(polys: Any, faces: list[str], box: tuple, px: int, py: int) -> Any:
    """These polygons drawn by matplotlib's Agg on a transparent canvas, bottom row first."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    fig = Figure(figsize=(px / 100, py / 100), dpi=100, facecolor=(0, 0, 0, 0))
    agg = FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.add_collection(PolyCollection([np.asarray(p.exterior.coords)[:-1, :2] for p in polys], facecolors=faces,
                                     edgecolors="none", antialiased=False))
    agg.draw()
    rgba = np.asarray(agg.buffer_rgba())[::-1].copy()
    return rgba.view(np.uint32).reshape(rgba.shape[:2])


def outlines_of(scene: SceneGraph, ids: Iterable[str]) -> tuple[Any, Any]:
    """The rings of these places, NaN-separated."""
    import numpy as np
    import shapely

    index = scene.place_position
    idx = np.array([index[i] for i in dict.fromkeys(ids) if i in index], dtype=np.int64)
    coords, owner = shapely.get_coordinates(shapely.get_exterior_ring(scene.polygons[idx]), return_index=True)
    return _nan_joined(coords, owner, np.ones(len(idx), bool))


def holes(scene: SceneGraph) -> tuple[list, list]:
    """The places' holes (drawn white over their fill): xs, ys of each."""
    import numpy as np

    import shapely

    holed = np.flatnonzero(shapely.get_num_interior_rings(scene.polygons))
    rings = [np.asarray(r.coords, np.float32)[:, :2] for i in holed for r in scene.polygons[i].interiors]
    return [r[:, 0] for r in rings], [r[:, 1] for r in rings]


def place_points(scene: SceneGraph) -> tuple[dict[str, Any], dict[str, list[str]]]:
    """One hover point per place: its centre, a radius that fills most of it, its id, and its
    terrain (`t`) and region (`g`, -1 for none) as codes into the names returned beside: a
    number per place, not three strings (kitti 160: 3 x 179,512 strings the browser would parse)."""
    import numpy as np
    import shapely

    centre = shapely.get_coordinates(shapely.centroid(scene.polygons))
    radius = np.sqrt(shapely.area(scene.polygons) / np.pi) * 0.9
    terrains = {t: i for i, t in enumerate(dict.fromkeys(p.terrain for p in scene.places))}
    regions = {r.id: i for i, r in enumerate(scene.regions)}
    g = np.fromiter((regions.get(p.region, -1) if p.region else -1 for p in scene.places), np.int32, len(scene.places))
    cols = {"x": centre[:, 0].astype(np.float32), "y": centre[:, 1].astype(np.float32), "r": radius.astype(np.float32),
            "id": [p.id for p in scene.places], "t": np.fromiter((terrains[p.terrain] for p in scene.places), np.int32,
                                                                 len(scene.places)), "g": g, "l": g.copy()}
    names = {"t": list(terrains), "g": [r.id for r in scene.regions], "l": [r.label for r in scene.regions]}
    return cols, names


def object_points(scene: SceneGraph) -> dict[str, Any]:
    import numpy as np

    places, labels = scene.place_index, {r.id: r.label for r in scene.regions}
    objects = scene.objects
    where = [places.get(o.place or "") for o in objects]
    return {"x": np.array([o.xy[0] for o in objects], np.float32), "y": np.array([o.xy[1] for o in objects], np.float32),
            "r": np.array([max(o.radius, 0.1) for o in objects], np.float32), "id": [o.id for o in objects],
            "label": [o.label for o in objects], "place": [o.place or "" for o in objects],
            "terrain": [p.terrain if p else "" for p in where],
            "region": [(p.region or "") if p else "" for p in where]}


def region_points(scene: SceneGraph, pos: dict[str, tuple[float, float]]) -> dict[str, Any]:
    """A hover point per region at the mean of its places' centres."""
    from sgplan.render.canvas import positions

    found = dict(positions(scene, pos, [r.id for r in scene.regions]))
    regions = [r for r in scene.regions if r.id in found]
    return {"x": [found[r.id][0] for r in regions], "y": [found[r.id][1] for r in regions], "id": [r.id for r in regions],
            "label": [r.label for r in regions], "terrain": ["" for _ in regions], "region": [r.id for r in regions]}


def edge_segments(scene: SceneGraph) -> dict[str, Any]:
    import numpy as np
    import shapely

    centre = shapely.get_coordinates(shapely.centroid(scene.polygons)).astype(np.float32)
    ends = scene.edge_ends if scene.edges else np.zeros((0, 2), np.int64)
    a, b = centre[ends[:, 0]], centre[ends[:, 1]]
    return {"x0": a[:, 0], "y0": a[:, 1], "x1": b[:, 0], "y1": b[:, 1]}
