"""The low level's fast path (`sgplan.motion.funnel`) against independent oracles: shapely's
intersections and hulls for the portals and convexity, a visibility graph (networkx over the
union's vertices, shapely covers for each edge) for the funnel's shortest path, exact disks for
the half-planes that keep obstacles out."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box

from sgplan.space import disk
from sgplan.motion.funnel import (
    Channel,
    convex,
    funnel,
    in_cells,
    keep_out,
    normals,
    oriented,
    rings,
    segments_meet,
    shared_edges,
    supports,
)

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _length(pts) -> float:
    return sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))


# --- portals and convexity -------------------------------------------------------------------

_rect = st.tuples(st.integers(-4, 4), st.integers(-4, 4), st.integers(1, 4), st.integers(1, 4)).map(
    lambda t: box(t[0], t[1], t[0] + t[2], t[1] + t[3]))


@SETTINGS
@given(_rect, _rect, st.booleans())
def test_shared_edges_lie_on_both_boundaries_and_are_the_longest_shared_line(a, b, extra_vertex) -> None:
    if extra_vertex:  # a vertex in the middle of an edge, as where a big cell meets two small ones
        (x0, y0), (x1, y1) = list(a.exterior.coords)[:2]
        a = Polygon([(x0, y0), ((x0 + x1) / 2, (y0 + y1) / 2), *list(a.exterior.coords)[1:-1]])
    got = rings(np.array([a, b], dtype=object))
    assert got is not None
    ring = got[0]
    seg = shared_edges(ring[:1], ring[1:])[0]
    inter = a.boundary.intersection(b.boundary)
    lines = [g for g in getattr(inter, "geoms", [inter]) if g.geom_type == "LineString" and g.length > 0]
    if np.isnan(seg).any():
        assert not lines
        return
    line = LineString(seg)
    assert line.length > 0
    assert a.boundary.covers(line) and b.boundary.covers(line)
    # The oracle, edge by edge in shapely: the longest line two edges share.
    edges = lambda p: [LineString(c) for c in zip(p.exterior.coords, p.exterior.coords[1:])]
    shared = [e.intersection(f) for e in edges(a) for f in edges(b)]
    assert line.length == pytest.approx(max(g.length for g in shared if g.geom_type == "LineString"), abs=1e-12)


_points = st.lists(st.tuples(st.integers(-500, 500), st.integers(-500, 500)).map(lambda t: (t[0] / 100, t[1] / 100)), min_size=3, max_size=9)


@SETTINGS
@given(_points, st.booleans())
def test_convexity_agrees_with_the_convex_hull(pts, star) -> None:
    if star:  # a star-shaped polygon around the centre: usually not convex
        c = np.mean(pts, axis=0)
        pts = sorted(pts, key=lambda p: math.atan2(p[1] - c[1], p[0] - c[0]))
        poly = Polygon(pts)
    else:
        poly = shapely.convex_hull(shapely.multipoints(pts))
    assume(poly.geom_type == "Polygon" and poly.is_valid and poly.area > 1e-3)
    poly = shapely.normalize(poly)
    got = rings(np.array([poly], dtype=object))
    assume(got is not None)
    hull_convex = poly.convex_hull.area - poly.area <= 1e-9 * poly.area
    coords = list(poly.exterior.coords)
    if any(p == q for p, q in zip(coords, coords[1:])):
        assert not convex(*got)[0]  # a repeated vertex: not known to be convex (the safe side)
    else:
        assert bool(convex(*got)[0]) == hull_convex


# --- the funnel ------------------------------------------------------------------------------


def _grid(widths, heights):
    xs = np.concatenate([[0.0], np.cumsum(widths)])
    ys = np.concatenate([[0.0], np.cumsum(heights)])
    return lambda i, j: box(xs[i], ys[j], xs[i + 1], ys[j + 1])


def _channel(cells, start, goal) -> Channel:
    polys = np.array(cells, dtype=object)
    ring, cnt = rings(polys)
    assert convex(ring, cnt).all()
    portals = shared_edges(ring[:-1], ring[1:])
    assert not np.isnan(portals).any()
    refs = shapely.get_coordinates(shapely.centroid(polys[:-1]))
    return oriented(portals, refs, start, goal)


def _visibility_shortest(region, start, goal) -> float:
    """Shortest path in the closed region: Dijkstra over its vertices, edges where it covers the
    straight segment (grown by a nanometre for the rounding of vertices on edges)."""
    grown = region.buffer(1e-9)
    nodes = [start, goal, *map(tuple, shapely.get_coordinates(region).tolist())]
    nodes = list(dict.fromkeys(nodes))
    g = nx.Graph()
    for i, p in enumerate(nodes):
        for q in nodes[i + 1:]:
            if grown.covers(LineString([p, q])):
                g.add_edge(p, q, weight=math.dist(p, q))
    return nx.dijkstra_path_length(g, start, goal)


@st.composite
def _walk(draw, monotone: bool):
    """A walk of grid cells (no cell twice) on a grid of random column widths and row heights,
    with a start in its first cell and a goal in its last."""
    n = draw(st.integers(2, 14))
    widths = draw(st.lists(st.floats(0.5, 4.0), min_size=16, max_size=16))
    heights = draw(st.lists(st.floats(0.5, 4.0), min_size=16, max_size=16))
    cell = _grid(widths, heights)
    at, seen = [(0, 0)], {(0, 0)}
    steps = [(1, 0), (0, 1)] if monotone else [(1, 0), (0, 1), (-1, 0), (0, -1)]
    for _ in range(n):
        i, j = at[-1]
        options = [(i + di, j + dj) for di, dj in steps if 0 <= i + di < 15 and 0 <= j + dj < 15 and (i + di, j + dj) not in seen]
        if not options:
            break
        nxt = draw(st.sampled_from(options))
        at.append(nxt)
        seen.add(nxt)
    cells = [cell(i, j) for i, j in at]
    u = draw(st.tuples(*[st.floats(0.05, 0.95)] * 4))
    (x0, y0, x1, y1), (a0, b0, a1, b1) = cells[0].bounds, cells[-1].bounds
    start = (x0 + u[0] * (x1 - x0), y0 + u[1] * (y1 - y0))
    goal = (a0 + u[2] * (a1 - a0), b0 + u[3] * (b1 - b0))
    return cells, start, goal


@SETTINGS
@given(_walk(monotone=True))
def test_the_funnel_is_the_shortest_path_in_a_staircase_of_cells(walk) -> None:
    cells, start, goal = walk
    ch = _channel(cells, start, goal)
    pts, at = funnel(ch.copy())
    assert pts[0] == start and pts[-1] == goal
    assert in_cells(pts, at, ch)
    union = shapely.union_all(cells)
    for p, q in zip(pts, pts[1:]):
        assert union.buffer(1e-9).covers(LineString([p, q]))
    assert _length(pts) == pytest.approx(_visibility_shortest(union, start, goal), rel=1e-9, abs=1e-9)


@SETTINGS
@given(_walk(monotone=False))
def test_the_funnel_path_stays_in_any_walk_of_cells_and_beats_the_border_middles(walk) -> None:
    cells, start, goal = walk
    ch = _channel(cells, start, goal)
    pts, at = funnel(ch.copy())
    assert in_cells(pts, at, ch)
    union = shapely.union_all(cells).buffer(1e-9)
    assert all(union.covers(LineString([p, q])) for p, q in zip(pts, pts[1:]) if p != q)
    middles = [tuple(np.mean([ch.left[k], ch.right[k]], axis=0)) for k in range(len(ch.left))]
    assert _length(pts) <= _length(middles) + 1e-9


def test_in_cells_rejects_a_segment_that_misses_a_portal() -> None:
    cells = [box(0, 0, 1, 1), box(1, 0, 2, 1), box(1, 1, 2, 2)]  # an L: the corner is cut off
    ch = _channel(cells, (0.5, 0.5), (1.5, 1.5))
    assert in_cells(*funnel(ch.copy()), ch)
    assert in_cells([(0.5, 0.5), (1.5, 1.5)], [0, 3], ch)  # through the corner (1, 1): closed cells
    ch = _channel(cells, (0.5, 0.5), (1.2, 1.9))
    assert not in_cells([(0.5, 0.5), (1.2, 1.9)], [0, 3], ch)  # crosses x = 1 at y = 1.5: outside
    assert not in_cells([(0.5, 0.5), (1.0, 0.5), (1.2, 1.9)], [0, 2, 3], ch)  # a vertex off its portal


def test_segments_meet_with_touching_and_collinear_cases() -> None:
    row = lambda *ps: np.array([ps], dtype=float)
    assert segments_meet(row(0, 0), row(2, 0), row(1, -1), row(1, 1))[0]  # a proper crossing
    assert segments_meet(row(0, 0), row(2, 0), row(1, 0), row(1, 1))[0]  # an end touches
    assert segments_meet(row(0, 0), row(2, 0), row(1, 0), row(3, 0))[0]  # collinear, overlapping
    assert not segments_meet(row(0, 0), row(2, 0), row(3, 0), row(4, 0))[0]  # collinear, apart
    assert not segments_meet(row(0, 0), row(2, 0), row(1, 1e-6), row(1, 1))[0]  # a micrometre off


# --- obstacles kept out ----------------------------------------------------------------------


@SETTINGS
@given(_walk(monotone=False), st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0.02, 0.4)), max_size=4))
def test_half_planes_keep_every_obstacle_out_of_the_path(walk, spots) -> None:
    """Disks put in the walk's cells; wherever keep_out succeeds for all of them, the funnel's
    path meets none (exact distance to the centre) and stays in the cells."""
    cells, start, goal = walk
    obstacles = []
    for k, (u, v, r) in enumerate(spots):
        x0, y0, x1, y1 = cells[(k * 7) % len(cells)].bounds
        c = (x0 + u * (x1 - x0), y0 + v * (y1 - y0))
        if math.dist(c, start) > r + 0.01 and math.dist(c, goal) > r + 0.01:
            obstacles.append((c, r, disk(c, r)))
    ch = _channel(cells, start, goal)
    pairs = [(k, o) for k, cell in enumerate(cells) for o in obstacles if cell.intersects(o[2])]
    if not pairs:
        return
    ks = np.array([k for k, _o in pairs])
    dirs = normals(ch, ks)
    starts = supports(np.array([o[2] for _k, o in pairs], dtype=object), dirs)
    cut = ch.copy()
    assume(all(keep_out(cut, k, d, c) for k, d, c in zip(ks.tolist(), dirs.tolist(), starts.tolist())))
    pts, at = funnel(cut)
    assert in_cells(pts, at, ch)
    for p, q in zip(pts, pts[1:]):
        seg = LineString([p, q]) if p != q else Point(p)
        for c, r, _poly in obstacles:
            assert seg.distance(Point(c)) >= r
