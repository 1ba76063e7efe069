"""A robot start named by a node instead of coordinates: a clear point in a place, or beside an
object, for `sgplan solve SCENE --start P12` on real scenes whose coordinates nobody knows.

The point is the one of the free part (the traversable polygon minus every obstacle's clearance
region and the hazard disks) nearest to the place's centroid, or to the object's position: the
centroid itself when it is clear, else as close to it as the robot may stand. It is taken a
millimetre inside the free part and checked with the verifier's own point test.
"""

from __future__ import annotations

from collections.abc import Mapping

import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from sgplan.errors import InputError
from sgplan.space import Robot, point_free
from sgplan.motion.streams import free_part
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]
INSET = 1e-3  # m inside the free part's border, so the point is clear beyond any tolerance


def clear_start(scene: SceneGraph, robot: Robot, node_id: str, hazards: Mapping[str, float]) -> XY:
    """A clear start in place `node_id`, or beside object `node_id`; InputError if there is none."""
    if node_id in scene.place_index:
        place = scene.place(node_id)
        if not place.traversable:
            raise InputError(f"--start: place {node_id!r} is not traversable ({place.terrain})")
        target, area, what = place.centroid, place.polygon, f"in place {node_id!r}"
    else:
        obj = scene.object(node_id)
        near = obj.outline_at().buffer(robot.inspect_range)
        area = shapely.union_all([p.polygon for p in scene.places_intersecting(near) if p.traversable]).intersection(near)
        target, what = obj.xy, f"within {robot.inspect_range:g} m of object {node_id!r}"
    xy = _nearest_clear(scene, robot, free_part(scene, robot, area, hazards=hazards), target, hazards)
    if xy is None:
        raise InputError(f"--start: no clear point {what} for a robot of radius {robot.radius:g} m")
    return xy


def _nearest_clear(scene: SceneGraph, robot: Robot, free: BaseGeometry, target: XY, hazards: Mapping[str, float]) -> XY | None:
    inner = free.buffer(-INSET) if not free.is_empty else free
    if inner.is_empty:
        return None
    pt = Point(target)
    cands = [target] if inner.covers(pt) else []
    p = nearest_points(inner, pt)[0]
    cands += [(p.x, p.y), (inner.representative_point().x, inner.representative_point().y)]
    return next((c for c in cands if point_free(scene, robot, c, hazards=hazards)), None)
