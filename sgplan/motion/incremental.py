"""A held scene context carried to a later version of its scene, computing again only what the
change touches.

When only objects and places' flags changed, the new scene shares the old one's polygons, edges
and what was derived of them (`SceneGraph.with_objects`, `with_place_flags`). A place whose
traversable flag flipped (a door closed) gets its adjacency and crossable neighbours made again,
and so do the places next to it (the scene's `PlaceGraph.with_traversable`, which
`PlaceIndex.with_traversable` takes up; `FreePieces.with_traversable`); the piece graph keeps the
pieces and links of every place no changed object meets. The obstacles of the changed objects
are made again, and the places their old or new grown polygons meet get their obstacle lists again (in the order a fresh build gives, so a
plan on the updated context is the plan on a fresh one) and lose what was cached of them.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from sgplan.motion.pieces import FreePieces
from sgplan.motion.places import PlaceIndex
from sgplan.scene.model import SceneGraph, replaced
from sgplan.space import Obstacle, grow_all, object_obstacles


def same_shapes(old: SceneGraph, new: SceneGraph) -> bool:
    """Whether `new` shares `old`'s edges, regions, mesh and place polygons (in the same order):
    only objects and places' flags may differ (`SceneGraph.with_objects`, `with_place_flags`)."""
    if not (new.edges is old.edges and new.regions is old.regions and new.mesh_obstacles is old.mesh_obstacles):
        return False
    return len(new.places) == len(old.places) and all(
        old.places[k].polygon is new.places[k].polygon and old.places[k].id == new.places[k].id for k in _replaced(old, new))


def flipped_places(old: SceneGraph, new: SceneGraph) -> list[int]:
    """Positions of the places whose traversable flag differs (the scenes share their places' shapes)."""
    return [k for k in _replaced(old, new) if old.places[k].traversable != new.places[k].traversable]


def _replaced(old: SceneGraph, new: SceneGraph) -> list[int]:
    """Positions of the places `new` holds in place of `old`'s (both of one length)."""
    if new.places is old.places:
        return []
    known = new.replaced_places(old)
    return replaced(old.places, new.places) if known is None else known


def changed_objects(old: SceneGraph, new: SceneGraph) -> frozenset[str]:
    """Ids of the objects added, removed or replaced (by another instance) from `old` to `new`."""
    before = old.object_index
    now = {o.id for o in new.objects}
    return frozenset(o.id for o in new.objects if before.get(o.id) is not o) | (before.keys() - now)


def updated_pieces(pieces: FreePieces, index: PlaceIndex, changed: frozenset[str]) -> FreePieces:
    """`pieces` for `index`'s scene, in which the objects `changed` were added, removed or changed."""
    if not changed:
        return pieces
    scene = index.scene
    fresh = object_obstacles([o for o in scene.objects if o.id in changed], pieces.robot)
    gone = [ob for oid in changed if (ob := pieces.obstacle(oid)) is not None]
    obstacles = _obstacles(pieces, scene, {ob.id: ob for ob in fresh}, changed)
    rank = {oid: k for k, oid in enumerate(obstacles)}
    hits: defaultdict[int, list[str]] = defaultdict(list)
    for k, place in _meeting(scene, grow_all(fresh) if fresh else np.empty(0, dtype=object)):
        hits[place].append(fresh[k].id)
    places = set(hits) | {p for _k, p in _meeting(scene, np.array([ob.polygon for ob in gone] + [None], dtype=object)[:-1])}
    per_place = {i: tuple(sorted([x for x in pieces.obstacles_at(i) if x not in changed] + hits[i], key=rank.__getitem__))
                 for i in places}
    return pieces.with_objects(index, obstacles, per_place)


def _obstacles(pieces: FreePieces, scene: SceneGraph, fresh: dict[str, Obstacle], changed: frozenset[str]) -> dict[str, Obstacle]:
    """The new scene's static obstacles by id, in `scene_obstacles`' order (objects, then mesh)."""
    out: dict[str, Obstacle] = {}
    for o in scene.objects:
        ob = fresh.get(o.id) if o.id in changed else pieces.obstacle(o.id)
        if ob is not None:
            out[o.id] = ob
    for oid in pieces.obstacle_ids:
        if oid not in changed and oid not in scene.object_index:  # a mesh obstacle: the mesh is the same
            out[oid] = pieces.obstacle(oid)  # type: ignore[assignment]
    return out


def _meeting(scene: SceneGraph, polygons: np.ndarray) -> list[tuple[int, int]]:
    """(polygon, place) pairs that intersect: the predicate of a fresh build's obstacle lists."""
    if len(polygons) == 0:
        return []
    k, i = scene.place_tree.query(polygons, predicate="intersects")
    return list(zip(k.tolist(), i.tolist()))


__all__ = ["same_shapes", "flipped_places", "changed_objects", "updated_pieces"]
