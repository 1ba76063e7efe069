"""A scene with a session's `changes` applied: nodes added, removed or replaced by id.

The body (the `update` request's `changes`) holds, per layer (`places`, `objects`, `regions`),
`add` and `change` lists of whole `sgplan-scene/1` records and a `remove` list of ids, and for
`edges`, `add` and `remove` lists of [a, b] pairs. Removals come first, then changes, then
additions; a removed place takes its edges with it (Hydra drops a node's edges with the node).
Every mistake is an InputError naming the id: removing or changing an id the scene lacks,
adding one it has, a malformed record, an edge to a missing place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, TypeVar

import shapely

from sgplan.errors import InputError, SceneError
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import read_object, read_place, read_region

N = TypeVar("N")
LAYERS = ("places", "objects", "regions")
LAYER_KEYS = frozenset({"add", "remove", "change"})
EDGE_KEYS = frozenset({"add", "remove"})
NOUN = {"places": "place", "objects": "object", "regions": "region"}
READERS: dict[str, Callable[[Any], Any]] = {"places": read_place, "objects": read_object, "regions": read_region}


@dataclass(frozen=True)
class LayerChanges:
    """One layer's part of the body, read: records to add, ids to remove, records to put in place."""

    add: tuple[Any, ...] = ()
    remove: tuple[str, ...] = ()
    change: tuple[Any, ...] = ()


def apply_changes(scene: SceneGraph, changes: Any) -> SceneGraph:
    """`scene` with `changes` applied (see the module's docstring); `scene` itself is unchanged."""
    return _applied(scene, changes)


def _applied(scene: SceneGraph, changes: Any) -> SceneGraph:
    if not isinstance(changes, dict):
        raise InputError("changes: expected an object with places, objects, regions or edges")
    unknown = sorted(set(changes) - {*LAYERS, "edges"})
    if unknown:
        raise InputError(f"changes: unknown key {unknown[0]!r} (expected places, objects, regions, edges)")
    layers = {name: _read_layer(name, changes.get(name)) for name in LAYERS}
    if layers["regions"] == LayerChanges() and not changes.get("edges"):
        flags = _flag_changes(scene, layers["places"])
        if flags is not None:  # places and edges as they are, but for places' flags: shared
            revised = _shared(lambda: scene.with_place_flags(flags)) if flags else scene
            return _shared(lambda: revised.with_objects(_apply(scene.objects, layers["objects"], "object")))
    places = _apply(scene.places, layers["places"], "place")
    edges = _edges(scene, {p.id for p in places}, changes.get("edges"))
    objects = _apply(scene.objects, layers["objects"], "object")
    regions = _apply(scene.regions, layers["regions"], "region")
    try:
        # the mesh obstacles came with a problem: they stay
        return SceneGraph(scene.name, tuple(places), edges, tuple(objects), tuple(regions), scene.metadata, scene.mesh_obstacles)
    except SceneError as e:
        raise SceneError(f"changes: {e}") from None


def carried_over(old: SceneGraph, new: SceneGraph) -> SceneGraph:
    """`new` itself, or when it differs from `old` in its objects and places' flags only (a
    snapshot in which Hydra left the places' shapes alone), the same content sharing `old`'s
    polygons, edges, what was derived of them and its unchanged nodes: what lets a held
    context carry over to a new snapshot."""
    from sgplan.scene.diff import diff_scenes

    same = (old.name, old.metadata, old.mesh_obstacles) == (new.name, new.metadata, new.mesh_obstacles)
    if not same or old.regions != new.regions:
        return new
    if old.edges != new.edges or list(old.place_position) != list(new.place_position):  # the same order too
        return new
    places = diff_scenes(old, new, 0.0, tolerance=0.0).places
    if places.added or places.removed or any("polygon" in c.what for c in places.changed):
        return new
    pos = old.place_position
    flags = {pos[c.id]: replace(new.place_index[c.id], polygon=old.places[pos[c.id]].polygon) for c in places.changed}
    layout = old.with_place_flags(flags) if flags else old
    before = old.object_index
    return layout.with_objects(before[o.id] if before.get(o.id) == o else o for o in new.objects)


def _flag_changes(scene: SceneGraph, ch: LayerChanges) -> dict[int, Any] | None:
    """The places `ch` puts in place, by position, when it only changes places' flags
    (traversable, terrain, region: the same polygon, each keeping its polygon object), else None."""
    if ch.add or ch.remove:
        return None
    _check_known(scene.place_position, [r.id for r in ch.change], "place", "change")
    out: dict[int, Any] = {}
    for r in ch.change:
        k = scene.place_position[r.id]
        old = scene.places[k]
        if not (isinstance(r.polygon, type(old.polygon)) and shapely.equals_exact(r.polygon, old.polygon, tolerance=0.0)):
            return None
        out[k] = replace(r, polygon=old.polygon)
    return out


def _shared(build: Callable[[], SceneGraph]) -> SceneGraph:
    """A scene sharing another's structures (`with_objects`, `with_place_flags`), its errors prefixed."""
    try:
        return build()
    except SceneError as e:
        raise SceneError(f"changes: {e}") from None


def _read_layer(name: str, body: Any) -> LayerChanges:
    if body is None:
        return LayerChanges()
    if not isinstance(body, dict) or set(body) - LAYER_KEYS:
        raise InputError(f"changes.{name}: expected an object with add, remove and change lists")
    read = READERS[name]
    return LayerChanges(add=tuple(_records(name, "add", body, read)), remove=tuple(_ids(name, body.get("remove", []))),
                        change=tuple(_records(name, "change", body, read)))


def _records(name: str, key: str, body: dict[str, Any], read: Callable[[Any], Any]) -> list[Any]:
    items = body.get(key, [])
    if not isinstance(items, list):
        raise InputError(f"changes.{name}.{key}: expected a list of records")
    try:
        return [read(r) for r in items]
    except SceneError as e:
        raise SceneError(f"changes.{name}.{key}: {e}") from None


def _ids(name: str, items: Any) -> list[str]:
    if not isinstance(items, list) or not all(isinstance(i, (str, int)) and not isinstance(i, bool) for i in items):
        raise InputError(f"changes.{name}.remove: expected a list of ids")
    return [str(i) for i in items]


def _apply(nodes: Sequence[N], ch: LayerChanges, noun: str) -> list[N]:
    """Removals, then replacements in place, then additions at the end."""
    by_id = {n.id: n for n in nodes}  # type: ignore[attr-defined]
    _check_known(by_id, ch.remove, noun, "remove")
    gone = set(ch.remove)
    _check_known({i: n for i, n in by_id.items() if i not in gone}, [r.id for r in ch.change], noun, "change")
    swap = {r.id: r for r in ch.change}
    kept = [swap.get(n.id, n) for n in nodes if n.id not in gone]  # type: ignore[attr-defined]
    present = {n.id for n in kept}  # type: ignore[attr-defined]
    for r in ch.add:
        if r.id in present:
            raise InputError(f"changes: cannot add {noun} {r.id!r}: the scene already has it")
        present.add(r.id)
    return kept + list(ch.add)


def _check_known(by_id: dict[str, Any], ids: Sequence[str], noun: str, verb: str) -> None:
    seen: set[str] = set()
    for i in ids:
        if i not in by_id or i in seen:
            why = "named twice" if i in seen else "the scene has no such id"
            raise InputError(f"changes: cannot {verb} {noun} {i!r}: {why}")
        seen.add(i)


def _edges(scene: SceneGraph, place_ids: set[str], body: Any) -> tuple[tuple[str, str], ...]:
    """The scene's edges between places still there, minus `remove`, plus `add`."""
    add, remove = _read_edges(body)
    keyed = {_key(e): e for e in scene.edges if e[0] in place_ids and e[1] in place_ids}
    for e in remove:
        if keyed.pop(_key(e), None) is None:
            raise InputError(f"changes: cannot remove edge {e[0]!r}-{e[1]!r}: the scene has no such edge")
    for e in add:
        if _key(e) in keyed:
            raise InputError(f"changes: cannot add edge {e[0]!r}-{e[1]!r}: the scene already has it")
        keyed[_key(e)] = e
    return tuple(keyed.values())


def _read_edges(body: Any) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    if body is None:
        return [], []
    if not isinstance(body, dict) or set(body) - EDGE_KEYS:
        raise InputError("changes.edges: expected an object with add and remove lists of [a, b] pairs")
    return _pairs(body.get("add", []), "add"), _pairs(body.get("remove", []), "remove")


def _pairs(items: Any, key: str) -> list[tuple[str, str]]:
    ok = isinstance(items, list) and all(isinstance(e, list) and len(e) == 2 for e in items)
    if not ok:
        raise InputError(f"changes.edges.{key}: expected a list of [a, b] pairs of place ids")
    return [(str(a), str(b)) for a, b in items]


def _key(e: tuple[str, str]) -> tuple[str, str]:
    return (e[0], e[1]) if e[0] <= e[1] else (e[1], e[0])


__all__ = ["apply_changes", "carried_over", "LayerChanges"]
