"""The margin policy of `sgplan.space` (docs/semantics.md, *Margins*), checked against
shapely's exact distances: the planning point test is the grown polygon, that polygon holds every
point within clearance + CONTACT and nothing farther than its bound, and the verifier's test
(`too_close` with -tolerance) lets a point touch the boundary."""

from __future__ import annotations

import math

import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from sgplan.space import CONTACT, Obstacle, _grown, in_hazard, too_close

SHAPES = st.one_of(
    st.none(),  # a disk obstacle (a hazard, an object without footprint)
    st.just(Polygon([(0, 0), (1.5, 0), (1.5, 0.4), (0, 0.4)])),  # a box footprint
    st.just(Polygon([(0, 0), (1, 0), (0.2, 0.3), (0, 1)])),  # a concave one
)


@given(shape=SHAPES, clearance=st.floats(0.0, 3.0), angle=st.floats(0, 2 * math.pi), beyond=st.floats(-1e-3, 2e-2))
@example(shape=Polygon([(0, 0), (1, 0), (0.2, 0.3), (0, 1)]), clearance=1.0, angle=0.5, beyond=0.0)  # a 159-degree corner arc
def test_hits_is_the_grown_polygon_and_the_polygon_keeps_the_margin(shape: Polygon | None, clearance: float,
                                                                     angle: float, beyond: float) -> None:
    ob = Obstacle("X", (0.0, 0.0), clearance, shape is None, footprint=shape)
    centre = (0.0, 0.0) if shape is None else (shape.centroid.x, shape.centroid.y)
    # a point `beyond` past the clearance boundary, along a ray from the shape's centre
    ray = 10.0 * clearance + 10.0
    far = Point(centre[0] + ray * math.cos(angle), centre[1] + ray * math.sin(angle))
    base = ob.shape.exterior.interpolate(ob.shape.exterior.project(far)) if shape is not None else Point(0, 0)
    d0 = math.dist((base.x, base.y), (far.x, far.y))
    t = (clearance + beyond) / d0 if d0 > 0 else 0.0
    xy = (base.x + t * (far.x - base.x), base.y + t * (far.y - base.y))
    d = ob.distance(xy)
    assert ob.hits(xy) == ob.polygon.covers(Point(xy))  # the one planning test is the polygon
    if d <= clearance + CONTACT:
        assert ob.hits(xy)  # the polygon holds the clearance region and the contact margin
    if d > ob.reach:
        assert not ob.hits(xy)  # and nothing beyond its bound


_STAR = st.lists(st.tuples(st.floats(0, 2 * math.pi), st.floats(0.05, 2.0)), min_size=3, max_size=8, unique_by=lambda t: round(t[0], 3))


@settings(max_examples=200, deadline=None)
@given(star=_STAR, clearance=st.floats(0.05, 3.0))
def test_a_footprints_grown_polygon_holds_every_point_at_its_clearance(star: list[tuple[float, float]], clearance: float) -> None:
    # the oracle: a fine buffer's vertices lie on the true offset curve, at clearance + CONTACT
    shape = Polygon([(r * math.cos(a), r * math.sin(a)) for a, r in sorted(star)])
    if not shape.is_valid or shape.area < 1e-3:
        return
    ob = Obstacle("X", (0.0, 0.0), clearance, False, footprint=shape)
    ring = shapely.get_coordinates(shape.buffer(clearance + CONTACT, quad_segs=64).exterior)
    assert bool(shapely.covers(ob.polygon, shapely.points(ring)).all())


@given(radius=st.floats(0.01, 5.0), angle=st.floats(0, 2 * math.pi))
def test_a_point_on_a_hazard_edge_is_inside_for_planning_and_valid_for_the_verifier(radius: float, angle: float) -> None:
    xy = (radius * math.cos(angle), radius * math.sin(angle))
    d = math.dist((0.0, 0.0), xy)
    assert in_hazard((0.0, 0.0), radius, xy)  # planning keeps CONTACT clear of the edge
    assert not too_close(d, radius, -1e-6)  # the verifier: touching is allowed, tolerance on top
    assert not too_close(d, radius, 0.0) or d < radius  # touching is allowed at tolerance 0 too


def test_a_zero_hazard_is_no_hazard_and_contact_is_two_micrometres() -> None:
    assert not in_hazard((0.0, 0.0), 0.0, (0.0, 0.0))
    assert CONTACT == 2e-6
    assert in_hazard((0.0, 0.0), 1.0, (1.0 + 1.5e-6, 0.0)) and not in_hazard((0.0, 0.0), 1.0, (1.0 + _grown(1.0), 0.0))
