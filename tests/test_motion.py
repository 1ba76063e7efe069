"""Motion planning: trajectories in free space, forbidden places, OMPL repair, blockers, streams."""

from __future__ import annotations

import math
import random

import networkx as nx
import pytest
import shapely
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.motion import Draw, MotionPlanner, inspection_poses, place_path, sample_poses_in_place
from sgplan.motion.low import LowLevel
from sgplan.problem import Robot
from sgplan.scene.native import scene_from_dict
from scenes import grid_scene

ROBOT = Robot(start=(1.0, 1.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0)


def assert_valid(scene, robot, res, start, goal, *, hazards={}, forbidden=frozenset(), carried=frozenset()):
    """Independent check of the execution semantics (exact circles, not the planner's polygons)."""
    assert res.ok, res.reason
    path = res.path
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    assert len(path) >= 2
    trav = scene.traversable_union.buffer(1e-9)
    for a, b in zip(path, path[1:]):
        seg = LineString([a, b]) if a != b else Point(a)
        assert trav.covers(seg), f"segment {a}->{b} leaves the traversable places"
        for o in scene.objects:
            if o.id not in carried:
                assert seg.distance(Point(o.xy)) >= o.radius + robot.radius - 1e-9, f"segment {a}->{b} hits {o.id}"
        for oid, hr in hazards.items():
            assert seg.distance(Point(scene.object(oid).xy)) >= hr - 1e-9, f"segment {a}->{b} enters hazard {oid}"
        for pid in forbidden:
            interior = scene.place(pid).polygon.buffer(-1e-9)
            assert not interior.intersects(seg), f"segment {a}->{b} enters forbidden {pid}"


# --- mid level -------------------------------------------------------------------------------


def test_place_path_is_a_shortest_path_and_respects_forbidden_and_blocked():
    sc = grid_scene(6, 4)
    p = place_path(sc, "P0_0", "P5_3")
    assert p[0] == "P0_0" and p[-1] == "P5_3"
    cost = lambda seq: sum(sc.graph.edges[a, b]["weight"] for a, b in zip(seq, seq[1:]))
    assert cost(p) == pytest.approx(nx.shortest_path_length(sc.graph, "P0_0", "P5_3", weight="weight"))
    forb = frozenset({"P1_0", "P1_1", "P1_2"})
    p2 = place_path(sc, "P0_0", "P5_0", forbidden=forb)
    assert p2 is not None and not forb & set(p2) and "P1_3" in p2
    assert place_path(sc, "P0_0", "P5_0", forbidden=forb, blocked_edges=frozenset({("P1_3", "P0_3")})) is None
    assert place_path(sc, "P0_0", "P5_0", forbidden=forb | {"P1_3"}) is None


# --- low level -------------------------------------------------------------------------------


def test_open_grid_path_is_valid_and_straight():
    sc = grid_scene(5, 3)
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((1.0, 1.0), (48.0, 28.0))
    assert_valid(sc, ROBOT, res, (1.0, 1.0), (48.0, 28.0))
    assert not res.used_ompl and len(res.path) == 2  # nothing in the way: one straight segment
    assert res.places[0] == "P0_0" and res.places[-1] == "P4_2"


def test_forbidden_place_on_the_shortest_route_is_avoided():
    sc = grid_scene(5, 3)
    mp = MotionPlanner(sc, ROBOT)
    start, goal = (1.0, 5.0), (49.0, 5.0)
    forb = frozenset({"P2_0"})
    res = mp.plan(start, goal, forbidden=forb)
    assert_valid(sc, ROBOT, res, start, goal, forbidden=forb)
    assert "P2_0" not in res.places
    # Without the restriction the straight line through P2_0 is taken.
    direct = mp.plan(start, goal)
    assert len(direct.path) == 2 and "P2_0" in direct.places


def test_forbidden_corner_is_not_cut():
    # An L-shaped detour: the straight shortcut would cut through the forbidden corner cell.
    sc = grid_scene(3, 3)
    mp = MotionPlanner(sc, ROBOT)
    forb = frozenset({"P1_1", "P1_0", "P2_1"})
    start, goal = (5.0, 5.0), (25.0, 5.0)
    res = mp.plan(start, goal, forbidden=forb)
    assert not res.ok  # P2_0 is only reachable through forbidden cells
    res = mp.plan((5.0, 5.0), (25.0, 25.0), forbidden=forb)
    assert_valid(sc, ROBOT, res, (5.0, 5.0), (25.0, 25.0), forbidden=forb)


@pytest.fixture
def windows_only(monkeypatch):
    """The corridor windows alone (the funnel's fast path off), for what only they do: OMPL
    repairs, joins of windows, places that are not convex."""
    monkeypatch.setattr(LowLevel, "_fast", lambda self, q, chain: None)


def test_the_funnel_keeps_out_of_an_object_on_the_line_of_the_border_midpoints():
    sc = grid_scene(3, 1, objects={"B": (15.0, 5.0, 1.5)})
    start, goal = (1.0, 5.0), (29.0, 5.0)
    res = MotionPlanner(sc, ROBOT, seed=3).plan(start, goal)
    assert not res.used_ompl
    assert_valid(sc, ROBOT, res, start, goal)


def test_ompl_repairs_a_segment_blocked_by_an_object(windows_only):
    # A single row; an object sits on the line through every border midpoint.
    sc = grid_scene(3, 1, objects={"B": (15.0, 5.0, 1.5)})
    mp = MotionPlanner(sc, ROBOT, seed=3)
    start, goal = (1.0, 5.0), (29.0, 5.0)
    res = mp.plan(start, goal)
    assert res.used_ompl
    assert_valid(sc, ROBOT, res, start, goal)


def test_an_ompl_path_depends_on_its_seed_only_not_on_earlier_calls():
    # A batch solves many goals in one process: an OMPL repair must come out as it would in a
    # fresh process with the same seed, whatever OMPL planned before it.
    from sgplan.motion.ompl_plan import ompl_path

    free = shapely.box(0, 0, 10, 10).difference(shapely.box(4, 0, 6, 8))
    first = ompl_path(free, (1.0, 1.0), (9.0, 1.0), seed=7)
    others = {ompl_path(free, (1.0, 1.0), (9.0, 1.0), seed=s) for s in (8, 9, 10)}
    assert first is not None and len(others - {None}) > 1  # the seed matters
    assert ompl_path(free, (1.0, 1.0), (9.0, 1.0), seed=7) == first


def test_carried_object_is_not_an_obstacle():
    sc = grid_scene(3, 1, objects={"B": (15.0, 5.0, 1.5)})
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((1.0, 5.0), (29.0, 5.0), carried=frozenset({"B"}))
    assert_valid(sc, ROBOT, res, (1.0, 5.0), (29.0, 5.0), carried=frozenset({"B"}))
    assert len(res.path) == 2


@pytest.mark.parametrize("space", ["dubins", "reedsshepp"])
def test_se2_state_spaces_give_valid_paths(space):
    sc = grid_scene(3, 2, objects={"B": (15.0, 5.0, 1.5)})
    mp = MotionPlanner(sc, ROBOT, seed=1, state_space=space)
    res = mp.plan((1.0, 5.0), (29.0, 5.0))
    assert_valid(sc, ROBOT, res, (1.0, 5.0), (29.0, 5.0))


def test_overlapping_disk_places():
    # Hydra-style 3D places: overlapping disks along a bent chain.
    centres = [(0, 0), (3, 0), (6, 0), (6, 3), (6, 6), (9, 6)]
    places = [
        {"id": f"D{i}", "polygon": list(Point(c).buffer(2.0, quad_segs=8).exterior.coords)[:-1]} for i, c in enumerate(centres)
    ]
    edges = [[f"D{i}", f"D{i + 1}"] for i in range(len(centres) - 1)]
    sc = scene_from_dict({"format": "sgplan-scene/1", "places": places, "edges": edges})
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((0.0, 0.0), (9.0, 6.0))
    assert_valid(sc, ROBOT, res, (0.0, 0.0), (9.0, 6.0))
    assert res.places == tuple(f"D{i}" for i in range(6))


# --- blocking feedback -----------------------------------------------------------------------


def road_scene(objects=()):
    # One lane of 4 m wide cells: x in [0, 40], y in [0, 4].
    places = [{"id": f"R{i}", "polygon": [[4 * i, 0], [4 * i + 4, 0], [4 * i + 4, 4], [4 * i, 4]]} for i in range(10)]
    edges = [[f"R{i}", f"R{i + 1}"] for i in range(9)]
    objs = [{"id": oid, "position": [x, y], "radius": r} for oid, (x, y, r) in dict(objects).items()]
    return scene_from_dict({"format": "sgplan-scene/1", "places": places, "edges": edges, "objects": objs})


def test_hazard_closing_the_road_is_named():
    sc = road_scene(objects={"H": (20.0, 2.0, 0.2), "K": (36.0, 3.5, 0.2), "far": (2.0, 0.5, 0.1)})
    mp = MotionPlanner(sc, ROBOT)
    # "K" is a hazard too but leaves a gap at the bottom of the lane; only "H" closes it.
    hazards = {"H": 2.5, "K": 1.2}
    res = mp.plan((1.0, 2.0), (39.0, 2.0), hazards=hazards)
    assert not res.ok and res.reason == "blocked"
    assert res.blockers == frozenset({"H"})
    # Once H is safe the motion goes through, past K.
    res = mp.plan((1.0, 2.0), (39.0, 2.0), hazards={"K": 1.2})
    assert_valid(sc, ROBOT, res, (1.0, 2.0), (39.0, 2.0), hazards={"K": 1.2})


def test_road_closed_by_a_plain_object_has_no_blockers():
    sc = road_scene(objects={"wall": (20.0, 2.0, 2.0), "H": (30.0, 2.0, 0.2)})
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((1.0, 2.0), (39.0, 2.0), hazards={"H": 2.5})
    assert not res.ok and res.reason == "blocked"
    assert res.blockers == frozenset()


def test_hazard_inside_a_cell_is_found_by_corridor_connectivity():
    # The hazard closes the lane in the middle of a cell, not on a border.
    sc = road_scene(objects={"H": (22.0, 2.0, 0.1)})
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((1.0, 2.0), (39.0, 2.0), hazards={"H": 2.3})
    assert not res.ok and res.blockers == frozenset({"H"})


def test_hazard_with_a_detour_is_planned_around():
    sc = grid_scene(5, 3, objects={"H": (25.0, 5.0, 0.2)})
    mp = MotionPlanner(sc, ROBOT)
    hazards = {"H": 6.0}
    res = mp.plan((1.0, 5.0), (49.0, 5.0), hazards=hazards)
    assert_valid(sc, ROBOT, res, (1.0, 5.0), (49.0, 5.0), hazards=hazards)
    assert res.blockers == frozenset()


def test_start_inside_a_hazard_is_reported():
    sc = road_scene(objects={"H": (3.0, 2.0, 0.1)})
    mp = MotionPlanner(sc, ROBOT)
    res = mp.plan((1.0, 2.0), (39.0, 2.0), hazards={"H": 2.5})
    assert not res.ok and res.reason == "start not in free space" and res.blockers == {"H"}
    assert not mp.free_at((1.0, 2.0), hazards={"H": 2.5})
    assert mp.free_at((1.0, 2.0), hazards={})


# --- streams ---------------------------------------------------------------------------------


def test_inspection_poses_are_in_range_outside_the_hazard_free_and_spread():
    sc = grid_scene(3, 3, objects={"S": (15.0, 15.0, 0.3), "X": (17.0, 15.0, 0.4)})
    hazards = {"S": 1.5}
    rng = random.Random(7)
    poses = inspection_poses(sc, ROBOT, "S", 1.5, Draw(hazards, rng, 8), from_xy=(2.0, 2.0))
    assert len(poses) >= 6
    mp = MotionPlanner(sc, ROBOT)
    dists = [math.dist(p, (2.0, 2.0)) for p in poses]
    assert dists == sorted(dists)
    quadrants = set()
    for p in poses:
        d = math.dist(p, (15.0, 15.0))
        assert 1.5 < d < ROBOT.inspect_range
        assert mp.free_at(p, hazards=hazards)
        assert math.dist(p, (17.0, 15.0)) > 0.4 + ROBOT.radius
        quadrants.add(int((math.atan2(p[1] - 15.0, p[0] - 15.0) % (2 * math.pi)) // (math.pi / 2)))
    assert len(quadrants) >= 3
    again = inspection_poses(sc, ROBOT, "S", 1.5, Draw(hazards, random.Random(7), 8), from_xy=(2.0, 2.0))
    assert again == poses


def test_inspection_poses_respect_forbidden_places():
    sc = grid_scene(2, 1, objects={"S": (10.0, 5.0, 0.2)})
    forb = frozenset({"P1_0"})
    poses = inspection_poses(sc, ROBOT, "S", 1.0, Draw({"S": 1.0}, random.Random(0), 8, forb), from_xy=(1, 1))
    assert poses and all(p[0] < 10.0 for p in poses)


def test_sample_poses_in_place_are_free_inside_and_seeded():
    sc = grid_scene(2, 2, objects={"A": (5.0, 5.0, 1.0)})
    hazards = {"A": 3.0}
    got = sample_poses_in_place(sc, ROBOT, "P0_0", Draw(hazards, random.Random(1), 5))
    assert len(got) == 5
    mp = MotionPlanner(sc, ROBOT)
    for p in got:
        assert sc.place("P0_0").polygon.covers(Point(p))
        assert mp.free_at(p, hazards=hazards)
    assert got == sample_poses_in_place(sc, ROBOT, "P0_0", Draw(hazards, random.Random(1), 5))
    assert sample_poses_in_place(sc, ROBOT, "P0_0", Draw({"A": 30.0}, random.Random(1), 3)) == []


# --- property --------------------------------------------------------------------------------


@st.composite
def grid_problems(draw):
    w = draw(st.integers(2, 5))
    h = draw(st.integers(1, 4))
    skip = draw(st.sets(st.tuples(st.integers(0, w - 1), st.integers(0, h - 1)), max_size=(w * h) // 4))
    n_obj = draw(st.integers(0, 5))
    objects = {
        f"O{k}": (draw(st.floats(0, w * 10)), draw(st.floats(0, h * 10)), draw(st.floats(0.1, 3.0))) for k in range(n_obj)
    }
    n_haz = draw(st.integers(0, min(2, n_obj)))
    hazards = {f"O{k}": draw(st.floats(0.5, 4.0)) for k in range(n_haz)}
    cells = [(i, j) for i in range(w) for j in range(h) if (i, j) not in skip]
    a = draw(st.sampled_from(cells))
    b = draw(st.sampled_from(cells))
    fx = draw(st.floats(0.5, 9.5))
    fy = draw(st.floats(0.5, 9.5))
    start = (a[0] * 10 + fx, a[1] * 10 + fy)
    goal = (b[0] * 10 + 10 - fy, b[1] * 10 + fx)
    forb = draw(st.sets(st.sampled_from(cells), max_size=2))
    forbidden = frozenset(f"P{i}_{j}" for i, j in forb if (i, j) not in (a, b))
    return w, h, skip, objects, hazards, start, goal, forbidden


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_problems())
def test_property_ok_implies_valid_path(prob):
    w, h, skip, objects, hazards, start, goal, forbidden = prob
    sc = grid_scene(w, h, objects=objects, skip=skip)
    mp = MotionPlanner(sc, ROBOT, ompl_time=0.3)
    res = mp.plan(start, goal, hazards=hazards, forbidden=forbidden)
    if res.ok:
        assert_valid(sc, ROBOT, res, start, goal, hazards=hazards, forbidden=forbidden)
    else:
        assert res.reason and res.path == ()
        assert res.blockers <= set(hazards)


# --- city map --------------------------------------------------------------------------------


@pytest.mark.slow
def test_city_routes_are_valid():
    from sgplan.scene.generators import generate

    sc = generate("city", 1)
    mp = MotionPlanner(sc, ROBOT)
    rng = random.Random(5)
    pts = []
    while len(pts) < 10:
        p = rng.choice(sc.places)
        pts.extend(sample_poses_in_place(sc, ROBOT, p.id, Draw({}, rng, 1)))
    for a, b in zip(pts, pts[1:]):
        res = mp.plan(a, b)
        assert_valid(sc, ROBOT, res, a, b)


def test_shapely_disk_margin_is_conservative():
    from sgplan.space import disk

    poly = disk((0.0, 0.0), 2.0)
    # Every point on the circle is inside the polygon: the polygon circumscribes the disk.
    assert poly.covers(Point(2.0, 0.0)) and shapely.distance(poly.exterior, Point(0, 0)) >= 2.0


def test_obstacle_inside_a_cell_is_planned_around_by_another_route():
    # The hazard cuts the lane inside cell P2_0 but covers none of its borders, so the first
    # A* route runs into it; the planner must notice and take the detour through row 2.
    hazards = {"H": 5.5}
    start, goal = (1.0, 1.0), (49.0, 1.0)
    single = grid_scene(5, 1, objects={"H": (25.0, 5.0, 0.2)})
    res = MotionPlanner(single, ROBOT).plan(start, goal, hazards=hazards)
    assert not res.ok and res.reason == "blocked" and res.blockers == frozenset({"H"})
    sc = grid_scene(5, 3, objects={"H": (25.0, 5.0, 0.2)})
    forb = frozenset({"P2_1"})
    res = MotionPlanner(sc, ROBOT).plan(start, goal, hazards=hazards, forbidden=forb)
    assert_valid(sc, ROBOT, res, start, goal, hazards=hazards, forbidden=forb)
    assert "P2_2" in res.places


def test_unknown_state_space_is_an_input_error():
    from sgplan.errors import InputError

    with pytest.raises(InputError, match="state space"):
        MotionPlanner(grid_scene(1, 1), ROBOT, state_space="hovercraft")


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_place_search_lower_bounds_are_consistent_and_exact_between_the_ends(data) -> None:  # type: ignore[no-untyped-def]
    """The A* heuristic of the piece search: never above the true cost to the seeds, consistent
    on every edge (so A* stays optimal), and exact at the sources it was asked for, with a
    shortest path from each of them."""
    from sgplan.scene.searches import lower_bounds

    n = data.draw(st.integers(2, 14))
    xy = [(data.draw(st.floats(0, 50)), data.draw(st.floats(0, 50))) for _ in range(n)]
    pairs = data.draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=3 * n))
    g = nx.Graph()
    g.add_nodes_from(range(n))
    for a, b in pairs:
        if a != b:  # edges at least as long as the straight line, as centroid distances are
            g.add_edge(a, b, weight=math.dist(xy[a], xy[b]) * data.draw(st.floats(1, 2)))
    nbrs = [[(v, d["weight"]) for v, d in g.adj[u].items()] for u in range(n)]
    seeds = {s: data.draw(st.floats(0, 5)) for s in data.draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=3))}
    banned = data.draw(st.sets(st.integers(0, n - 1), max_size=n // 3)) - set(seeds)
    sources = data.draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=3)) - banned
    bound = lower_bounds(seeds, nbrs, xy, banned, sources)
    h = nx.subgraph(g, set(range(n)) - banned).copy()
    h.add_node("seed")
    for s, c in seeds.items():
        h.add_edge("seed", s, weight=c)
    true = nx.single_source_dijkstra_path_length(h, "seed")
    for v in range(n):
        if v not in banned:
            assert bound(v) <= true.get(v, math.inf) + 1e-9
    for u, v, w in g.edges(data="weight"):
        if u not in banned and v not in banned:
            assert bound(u) <= w + bound(v) + 1e-9 and bound(v) <= w + bound(u) + 1e-9
    for s in sources:
        assert bound(s) == pytest.approx(true.get(s, math.inf))
        # The settled shortest path (the piece search's shortcut on uncut routes) has that cost.
        walk = bound.path(s)
        if walk is not None:
            assert walk[-1] in seeds and not set(walk) & banned
            cost = seeds[walk[-1]] + sum(g.edges[a, b]["weight"] for a, b in zip(walk, walk[1:]))
            assert cost == pytest.approx(true[s])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(0, 6).map(float).map(lambda x: 10 * x), st.floats(0, 40), st.floats(1, 6)), max_size=8),
       st.tuples(st.floats(1, 59), st.floats(1, 39)), st.tuples(st.floats(1, 59), st.floats(1, 39)))
@example([(10.0, 5.0, 6.0)], (3.0, 5.0), (17.0, 5.0))  # the direct crossing closed: a detour
def test_the_settled_place_path_is_as_cheap_as_the_piece_search(objs, start, goal) -> None:  # type: ignore[no-untyped-def]
    """The piece chain taken straight from the lower bounds' shortest place path (each place one
    piece, linked to the next) costs what the full piece search finds. Objects sit on the
    borders between columns, where they close crossings and cut places in two."""
    scene = grid_scene(6, 4, objects={f"O{k}": o for k, o in enumerate(objs)})
    fp = MotionPlanner(scene, ROBOT).pieces
    cuts = fp.cuts((), frozenset(), frozenset())
    pos = fp.index.pos
    src = fp.ends(start, [pos[p.id] for p in scene.places_at(*start)], cuts)
    dst = fp.ends(goal, [pos[p.id] for p in scene.places_at(*goal)], cuts)
    xy = fp.index.xy

    def cost(chain):  # type: ignore[no-untyped-def]
        if chain is None:
            return None
        steps = sum(math.dist(xy[a[0]], xy[b[0]]) for a, b in zip(chain, chain[1:]))
        return src[chain[0]] + steps + dst[chain[-1]]

    fast = fp.chain(src, dst, goal, cuts, set())
    # Excluding a piece nobody uses turns the shortcut off: the plain piece search.
    slow = fp.chain(src, dst, goal, cuts, set(), frozenset({(-1, 0)}))
    assert (fast is None) == (slow is None)
    if fast is not None:
        assert cost(fast) == pytest.approx(cost(slow))
        assert all(b in {v for v, _w, _via in fp.links(a, cuts, set())} for a, b in zip(fast, fast[1:]))
