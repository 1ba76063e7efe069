"""What a scene holds, node by node: labels per layer, label matching, and the rows `sgplan info
--list` prints. Goals match labels with the same rule (`label_ids`), so a label the listing shows
is a type a goal can quantify over.

A node's label is a region's `label`, an object's `label`, a place's `terrain`. A label matches
when the whole label equals it case-insensitively.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the goal reader imports this module: numpy and shapely only where used
    from sgplan.scene.model import SceneGraph

LAYERS = ("place", "object", "region")
_SHOWN_LABELS = 12  # labels a "which labels are there" hint lists
XY = tuple[float, float]


def layer_labels(scene: SceneGraph, kind: str) -> list[tuple[str, str]]:
    """(id, label) of every node of a layer, in scene order."""
    if kind == "place":
        return [(p.id, p.terrain) for p in scene.places]
    if kind == "object":
        return [(o.id, o.label) for o in scene.objects]
    return [(r.id, r.label) for r in scene.regions]


def label_ids(scene: SceneGraph, kind: str, label: str) -> tuple[str, ...]:
    """Ids of the nodes of a layer whose label matches `label`, in scene order."""
    want = label.casefold()
    return tuple(i for i, lb in layer_labels(scene, kind) if lb.casefold() == want)


def label_hint(scene: SceneGraph, kind: str, label: str) -> str:
    """Why `label` names no node of the layer, for a one-line message: the layer it labels
    instead, or the layer's labels."""
    others = [k for k in LAYERS if k != kind and label_ids(scene, k, label)]
    if others:
        return f" (it labels {others[0]}s)"
    labels = sorted({lb for _, lb in layer_labels(scene, kind) if lb})
    if not labels:
        return f" (no {kind} has a label)"
    from sgplan.suggest import nearest

    near = nearest(label, labels) if len(labels) > _SHOWN_LABELS else []
    if near:
        return f" ({len(labels)} {kind} labels; nearest: {', '.join(near)})"
    more = ", ..." if len(labels) > _SHOWN_LABELS else ""
    return f" ({kind} labels: {', '.join(labels[:_SHOWN_LABELS])}{more})"


def id_hint(scene: SceneGraph, kind: str, ident: str) -> str:
    """Why `ident` is no id of the layer, for a one-line message: the layer it is an id of
    instead, and the layer's nearest ids by edit distance."""
    from sgplan.suggest import hint

    other = next((k for k in LAYERS if k != kind and ident in _index(scene, k)), None)
    said = f"it is {'an' if other == 'object' else 'a'} {other} id" if other else ""
    near = hint(ident, [i for i, _ in layer_labels(scene, kind)], f"{kind} ids").removeprefix("; ")
    both = "; ".join(s for s in (said, near) if s)
    return f" ({both})" if both else ""


def _index(scene: SceneGraph, kind: str) -> Collection[str]:
    return scene.place_index if kind == "place" else scene.object_index if kind == "object" else scene.region_index


_LAYER_FIELDS = {"place": ("region", "traversable"), "object": ("region", "place"), "region": ("places",)}


@dataclass(frozen=True)
class Row:
    """One node as `info --list` shows it; `None` fields do not apply (or are unknown)."""

    kind: str  # place | object | region
    id: str
    label: str
    position: XY | None  # a place's centroid, an object's position, the area centroid of a region's places
    region: str | None = None
    traversable: bool | None = None  # places: whether the robot may drive there
    place: str | None = None  # the place an object stands in
    places: int | None = None  # a region's place count
    suspicious: bool | None = None  # objects of a problem
    movable: bool | None = None
    distance: float | None = None  # from --near: to the polygon (places, regions) or the position (objects)

    def to_json(self) -> dict[str, object]:
        """The layer's fields always (null where unknown: a place outside every region), the
        problem's flags and the distance when they apply."""
        always = {"id", "label", "position", *_LAYER_FIELDS[self.kind]}
        out = {k: v for k, v in asdict(self).items() if k != "kind" and (k in always or v is not None)}
        if self.position is not None:
            out["position"] = [round(c, 3) for c in self.position]
        if self.distance is not None:
            out["distance"] = round(self.distance, 3)
        return out


@dataclass(frozen=True)
class Query:
    kind: str
    label: str | None = None
    near: XY | None = None
    within: float | None = None


def rows(scene: SceneGraph, q: Query, suspicious: Collection[str] | None = None, movable: Collection[str] = ()) -> list[Row]:
    """The rows of one layer, in scene order or by distance from `q.near` (ties in scene order).
    `suspicious` is None for a bare scene (the column does not apply)."""
    keep = set(label_ids(scene, q.kind, q.label)) if q.label is not None else None
    build = {"place": _place_rows, "object": _object_rows, "region": _region_rows}[q.kind]
    out = [r for r in build(scene, suspicious, movable) if keep is None or r.id in keep]
    if q.near is None:
        return out
    dist = _distances(scene, q.kind, q.near)
    out = [replace(r, distance=dist.get(r.id)) for r in out]
    out = [r for r in out if q.within is None or (r.distance is not None and r.distance <= q.within)]
    return sorted(out, key=lambda r: math.inf if r.distance is None else r.distance)


def _place_rows(scene: SceneGraph, suspicious: Collection[str] | None, movable: Collection[str]) -> list[Row]:
    return [Row("place", p.id, p.terrain, p.centroid, region=p.region, traversable=p.traversable) for p in scene.places]


def _object_rows(scene: SceneGraph, suspicious: Collection[str] | None, movable: Collection[str]) -> list[Row]:
    out = []
    for o in scene.objects:
        place = scene.place_index[o.place] if o.place is not None else scene.place_at(*o.xy)
        out.append(Row("object", o.id, o.label, o.xy, region=place.region if place else None, place=place.id if place else None,
                       suspicious=None if suspicious is None else o.id in suspicious,
                       movable=None if suspicious is None else o.id in movable))
    return out


def _members(scene: SceneGraph) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {r.id: [] for r in scene.regions}
    for i, p in enumerate(scene.places):
        if p.region is not None:
            out[p.region].append(i)
    return out


def _region_rows(scene: SceneGraph, suspicious: Collection[str] | None, movable: Collection[str]) -> list[Row]:
    members = _members(scene)
    return [Row("region", r.id, r.label, _area_centroid(scene, members[r.id]), places=len(members[r.id])) for r in scene.regions]


def _area_centroid(scene: SceneGraph, idx: Sequence[int]) -> XY | None:
    polys = [scene.places[i].polygon for i in idx]
    area = sum(p.area for p in polys)
    if not polys or area <= 0:
        return None
    return (sum(p.centroid.x * p.area for p in polys) / area, sum(p.centroid.y * p.area for p in polys) / area)


def _distances(scene: SceneGraph, kind: str, near: XY) -> dict[str, float]:
    """Distance of each node from `near`: to its position (objects), its polygon (places, 0
    inside), the nearest of its places (regions)."""
    import numpy as np
    import shapely
    from shapely.geometry import Point

    if kind == "object":
        return {o.id: math.dist(near, o.xy) for o in scene.objects}
    to_place = shapely.distance(np.array([p.polygon for p in scene.places], dtype=object), Point(near)).tolist()
    if kind == "place":
        return {p.id: d for p, d in zip(scene.places, to_place)}
    return {r: min(to_place[i] for i in idx) for r, idx in _members(scene).items() if idx}
