"""A held scene context carried to a later version of its scene, computing again only what the
change touches.

When only objects changed, the new scene shares the old one's places, edges and everything
derived of them (`SceneGraph.with_objects`): the place index is the same but for its scene, and
the piece graph keeps its crossable neighbours and the pieces and links of every place no changed
object meets. The obstacles of the changed objects are made again, and the places their old or
new grown polygons meet get their obstacle lists again (in the order a fresh build gives, so a
plan on the updated context is the plan on a fresh one) and lose what was cached of them.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from sgplan.motion.pieces import FreePieces
from sgplan.motion.places import PlaceIndex
from sgplan.scene.model import SceneGraph
from sgplan.space import Obstacle, grow_all, object_obstacles


def same_layout(old: SceneGraph, new: SceneGraph) -> bool:
    """Whether `new` shares `old`'s places, edges, regions and mesh (only objects differ)."""
    return (new.places is old.places and new.edges is old.edges and new.regions is old.regions
            and new.mesh_obstacles is old.mesh_obstacles)


def changed_objects(old: SceneGraph, new: SceneGraph) -> frozenset[str]:
    """Ids of the objects added, removed or replaced (by another instance) from `old` to `new`."""
    before = old.object_index
    now = {o.id for o in new.objects}
    return frozenset(o.id for o in new.objects if before.get(o.id) is not o) | (before.keys() - now)


def updated_pieces(pieces: FreePieces, index: PlaceIndex, changed: frozenset[str]) -> FreePieces:
    """`pieces` for `index`'s scene, in which the objects `changed` were added, removed or changed."""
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
    old_objects = pieces.scene.object_index
    for oid in pieces.obstacle_ids:
        if oid not in old_objects:  # a mesh obstacle: the mesh is the same
            out[oid] = pieces.obstacle(oid)  # type: ignore[assignment]
    return out


def _meeting(scene: SceneGraph, polygons: np.ndarray) -> list[tuple[int, int]]:
    """(polygon, place) pairs that intersect: the predicate of a fresh build's obstacle lists."""
    if len(polygons) == 0:
        return []
    k, i = scene.place_tree.query(polygons, predicate="intersects")
    return list(zip(k.tolist(), i.tolist()))


__all__ = ["same_layout", "changed_objects", "updated_pieces"]
