"""What changed between two scene graphs, node by node (`sgplan-diff/1`).

Nodes are matched by id, as Hydra keeps them across its updates: a place, object or region of
the same id in both scenes is the same node, changed or not. An object counts as moved once its
position moved farther than the threshold (0.5 m, as Omniplanner counts it); smaller moves are
noise of the mapping, not a change a user acts on (a caller that needs every move, such as the
incremental context, asks with threshold 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from sgplan.errors import InputError
from sgplan.scene.model import Place, Region, SceneGraph, SceneObject, replaced

FORMAT = "sgplan-diff/1"
DEFAULT_MOVE_THRESHOLD = 0.5  # metres
TOLERANCE = 1e-6  # metres: the scene files' rounding; a converted scene equals its source
PLACE_FIELDS = ("polygon", "traversable", "terrain", "region")
OBJECT_FIELDS = ("label", "footprint", "radius", "z_range", "place")


@dataclass(frozen=True)
class Changed:
    """A node of the same id in both scenes whose fields `what` differ."""

    id: str
    what: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "what": list(self.what)}


@dataclass(frozen=True)
class Moved:
    """An object whose position moved by more than the threshold (`distance`, in the plane)."""

    id: str
    from_xy: tuple[float, float]
    to_xy: tuple[float, float]
    distance: float

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "from": [_r(c) for c in self.from_xy], "to": [_r(c) for c in self.to_xy], "distance": _r(self.distance)}


@dataclass(frozen=True)
class LayerDiff:
    """Ids only in the new scene, only in the old one, and in both with other fields."""

    added: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()
    changed: tuple[Changed, ...] = ()

    @property
    def empty(self) -> bool:
        return not (self.added or self.removed or self.changed)

    def to_json(self) -> dict[str, Any]:
        return {"added": list(self.added), "removed": list(self.removed), "changed": [c.to_json() for c in self.changed]}


@dataclass(frozen=True)
class SceneDiff:
    """Everything `diff_scenes` found; edges are (lower id, higher id) pairs."""

    places: LayerDiff = LayerDiff()
    edges_added: tuple[tuple[str, str], ...] = ()
    edges_removed: tuple[tuple[str, str], ...] = ()
    objects: LayerDiff = LayerDiff()
    moved: tuple[Moved, ...] = ()
    regions: LayerDiff = LayerDiff()
    move_threshold: float = DEFAULT_MOVE_THRESHOLD

    @property
    def empty(self) -> bool:
        return self.places.empty and self.objects.empty and self.regions.empty and not (
            self.edges_added or self.edges_removed or self.moved)

    def touched_objects(self) -> frozenset[str]:
        """Ids of objects added, removed, moved or changed."""
        o = self.objects
        return frozenset(o.added) | frozenset(o.removed) | {c.id for c in o.changed} | {m.id for m in self.moved}

    def touched_places(self) -> frozenset[str]:
        """Ids of places added, removed or changed, and the ends of edges added or removed."""
        p = self.places
        ends = {x for e in self.edges_added + self.edges_removed for x in e}
        return frozenset(p.added) | frozenset(p.removed) | {c.id for c in p.changed} | ends

    def to_json(self) -> dict[str, Any]:
        objects = self.objects.to_json()
        objects = {"added": objects["added"], "removed": objects["removed"], "moved": [m.to_json() for m in self.moved],
                   "changed": objects["changed"]}
        return {"format": FORMAT, "places": self.places.to_json(),
                "edges": {"added": [list(e) for e in self.edges_added], "removed": [list(e) for e in self.edges_removed]},
                "objects": objects, "regions": self.regions.to_json()}


def diff_scenes(old: SceneGraph, new: SceneGraph, move_threshold: float = DEFAULT_MOVE_THRESHOLD, *,
                tolerance: float = TOLERANCE) -> SceneDiff:
    """What changed from `old` to `new`, by node id; ids keep their scene's order. Geometry
    within `tolerance` (vertices, radii, heights) is the same."""
    if isinstance(move_threshold, bool) or not (isinstance(move_threshold, (int, float)) and 0 <= move_threshold < math.inf):
        raise InputError(f"move threshold must be a finite number >= 0, got {move_threshold!r}")
    return _diff(old, new, float(move_threshold), tolerance)


def _diff(old: SceneGraph, new: SceneGraph, move_threshold: float, tolerance: float) -> SceneDiff:
    added, removed = _edge_changes(old.edges, new.edges)
    objects, moved = _object_diff(old.objects, new.objects, float(move_threshold), tolerance)
    return SceneDiff(places=_place_diff(old, new, tolerance), edges_added=added, edges_removed=removed, objects=objects,
                     moved=moved, regions=_layer(old.regions, new.regions, _region_fields), move_threshold=float(move_threshold))


def _added_removed(old: Sequence[Any], new: Sequence[Any]) -> tuple[tuple[str, ...], tuple[str, ...], list[tuple[Any, Any]]]:
    """Ids only in `new`, only in `old`, and the (old, new) node pairs of the ids in both."""
    old_by = {n.id: n for n in old}
    new_ids = {n.id for n in new}
    added = tuple(n.id for n in new if n.id not in old_by)
    removed = tuple(n.id for n in old if n.id not in new_ids)
    return added, removed, [(old_by[n.id], n) for n in new if n.id in old_by]


def _layer(old: Sequence[Any], new: Sequence[Any], fields: Any) -> LayerDiff:
    if old is new:
        return LayerDiff()
    added, removed, both = _added_removed(old, new)
    changed = tuple(Changed(b.id, what) for a, b in both if (what := fields(a, b)))
    return LayerDiff(added, removed, changed)


def _region_fields(a: Region, b: Region) -> tuple[str, ...]:
    return ("label",) if a.label != b.label else ()


def _place_diff(old: SceneGraph, new: SceneGraph, tolerance: float) -> LayerDiff:
    """The places' fields compared one by one, the polygons in one vectorised GEOS call (not a
    Python loop over the places)."""
    if old.places is new.places:  # shared (`SceneGraph.with_objects`): nothing to compare
        return LayerDiff()
    moved = new.replaced_places(old)  # known when `new` was made from `old` (`SceneGraph.with_place_flags`)
    if moved is None and len(old.places) == len(new.places):
        moved = replaced(old.places, new.places)
    if moved is not None and all(old.places[k].id == new.places[k].id for k in moved):  # the same ids in the same order
        added, removed, both = (), (), [(old.places[k], new.places[k]) for k in moved]
    else:
        added, removed, both = _added_removed(old.places, new.places)
        both = [(a, b) for a, b in both if a is not b]  # the same Place: unchanged
    if not both:
        return LayerDiff(added, removed, ())
    same = _same_polygons([a for a, _b in both], [b for _a, b in both], tolerance)
    changed = tuple(Changed(b.id, what) for (a, b), eq in zip(both, same) if (what := _place_fields(a, b, eq)))
    return LayerDiff(added, removed, changed)


def _same_polygons(a: list[Place], b: list[Place], tolerance: float) -> list[bool]:
    pa = np.array([p.polygon for p in a], dtype=object)
    pb = np.array([p.polygon for p in b], dtype=object)
    return shapely.equals_exact(pa, pb, tolerance=tolerance).tolist()


def _place_fields(a: Place, b: Place, same_polygon: bool) -> tuple[str, ...]:
    flags = (not same_polygon, a.traversable != b.traversable, a.terrain != b.terrain, a.region != b.region)
    return tuple(f for f, changed in zip(PLACE_FIELDS, flags) if changed)


def _object_diff(old: Sequence[SceneObject], new: Sequence[SceneObject], threshold: float,
                 tolerance: float) -> tuple[LayerDiff, tuple[Moved, ...]]:
    added, removed, both = _added_removed(old, new)
    both = [(a, b) for a, b in both if a is not b]  # the same SceneObject: unchanged
    changed = tuple(Changed(b.id, what) for a, b in both if (what := _object_fields(a, b, tolerance)))
    moved = tuple(m for a, b in both if (m := _moved(a, b, threshold)) is not None)
    return LayerDiff(added, removed, changed), moved


def _moved(a: SceneObject, b: SceneObject, threshold: float) -> Moved | None:
    d = math.dist(a.xy, b.xy)
    return Moved(b.id, a.xy, b.xy, d) if d > threshold else None


def _object_fields(a: SceneObject, b: SceneObject, tol: float) -> tuple[str, ...]:
    flags = (a.label != b.label, not _close(_outline(a), _outline(b), tol), not _close((a.radius,), (b.radius,), tol),
             not _close(a.z_range, b.z_range, tol), a.place != b.place)
    return tuple(f for f, changed in zip(OBJECT_FIELDS, flags) if changed)


def _outline(o: SceneObject) -> tuple[float, ...] | None:
    """The footprint's coordinates relative to the object's position: a moved object keeps
    its footprint."""
    if o.footprint is None:
        return None
    x, y = o.xy
    return tuple(c for px, py in o.footprint for c in (px - x, py - y))


def _close(a: Sequence[float] | None, b: Sequence[float] | None, tol: float) -> bool:
    if a is None or b is None:
        return a is b
    return len(a) == len(b) and all(abs(x - y) <= tol for x, y in zip(a, b))


def _edge_changes(old: tuple[tuple[str, str], ...], new: tuple[tuple[str, str], ...]) -> tuple[tuple[tuple[str, str], ...], ...]:
    """Edges (as lower-id-first pairs) only in `new`, and only in `old`, each sorted; the pairs
    as written first (most are the same), then the few left over turned lower id first."""
    if old is new:
        return (), ()
    a, b = set(old), set(new)
    a, b = set(map(_key, a - b)), set(map(_key, b - a))
    return tuple(sorted(b - a)), tuple(sorted(a - b))


def _key(e: tuple[str, str]) -> tuple[str, str]:
    return (e[0], e[1]) if e[0] <= e[1] else (e[1], e[0])


def _r(v: float) -> float:
    x = round(float(v), 6)  # micrometres, as the scene files
    return 0.0 if x == 0 else x


__all__ = ["FORMAT", "DEFAULT_MOVE_THRESHOLD", "Changed", "Moved", "LayerDiff", "SceneDiff", "diff_scenes"]
