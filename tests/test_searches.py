"""The compiled place-graph searches (`sgplan.scene.searches`, scipy's csgraph) against the Python
searches they replace on large scenes and against networkx: reachability with avoided places, the
cut the explanation names, the place bounds of the piece search, and the settled piece chain with
its links computed in vectorised calls."""

from __future__ import annotations

import math
import random
from unittest import mock

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgplan.motion import MotionPlanner
from sgplan.motion.pieces import FreePieces
from sgplan.motion.places import PlaceIndex
from sgplan.problem import Robot
from sgplan.scene import searches
from sgplan.scene.generators import generate
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_from_dict
from sgplan.scene.searches import Rows, exact_bounds, lower_bounds
from sgplan.solve.explain import cut_between
from scenes import grid_scene, rect

ROBOT = Robot(start=(1.0, 1.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0)


@st.composite
def place_graphs(draw: st.DrawFn) -> SceneGraph:
    """A random place graph: unit boxes on a line (the geometry does not matter to these
    searches), random edges, some places untraversable."""
    n = draw(st.integers(1, 16))
    trav = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    places = [{"id": f"P{k}", "polygon": rect(2 * k, 0, 2 * k + 1, 1), "traversable": t or draw(st.booleans())} for k, t in enumerate(trav)]
    pairs = draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] < e[1]), max_size=3 * n))
    return scene_from_dict({"format": "sgplan-scene/1", "name": "g", "places": places, "edges": [[f"P{a}", f"P{b}"] for a, b in sorted(pairs)]})


def _oracle(scene: SceneGraph, start: str, avoid: set[str]) -> set[str]:
    """Reachability by networkx: steps along edges into traversable places not avoided."""
    if start in avoid:
        return set()
    g = nx.DiGraph()
    g.add_nodes_from(p.id for p in scene.places)
    trav = {p.id for p in scene.places if p.traversable} - avoid
    g.add_edges_from((a, b) for x, y in scene.edges for a, b in ((x, y), (y, x)) if b in trav)
    return {start} | nx.descendants(g, start)


def _ids(scene: SceneGraph, mask: np.ndarray) -> set[str]:
    return {scene.places[k].id for k in np.flatnonzero(mask)}


@settings(max_examples=150, deadline=None)
@given(place_graphs(), st.data())
def test_reach_compiled_and_in_python_agree_with_networkx(scene, data) -> None:  # type: ignore[no-untyped-def]
    ids = [p.id for p in scene.places]
    start = data.draw(st.sampled_from(ids))
    avoid = data.draw(st.sets(st.sampled_from(ids), max_size=len(ids)))
    want = _oracle(scene, start, avoid)
    assert set(scene.reachable(start, avoid=avoid)) == want
    for compiled in (False, True):
        assert _ids(scene, scene.reach(start, avoid=avoid, compiled=compiled)) == want
        mask = np.array([p in avoid for p in ids], dtype=bool)  # the explanation's form of `avoid`
        assert _ids(scene, scene.reach(start, avoid=mask, compiled=compiled)) == want
        until = data.draw(st.sets(st.sampled_from(ids), max_size=3))  # may stop early: holds those it reaches
        early = _ids(scene, scene.reach(start, avoid=avoid, until=until, compiled=compiled))
        assert until & want <= early <= want
    # a large scene's own choice: a Python search within a budget of places, else csgraph's
    with mock.patch.object(searches, "COMPILED_FROM", 0), mock.patch.object(searches, "PYTHON_FIRST", data.draw(st.integers(1, 20))):
        assert _ids(scene, scene.reach(start, avoid=avoid)) == want
        early = _ids(scene, scene.reach(start, avoid=avoid, until=until))
        assert until & want <= early <= want


@settings(max_examples=100, deadline=None)
@given(place_graphs())
def test_components_of_a_large_scene_are_networkxs(scene) -> None:  # type: ignore[no-untyped-def]
    want = nx.number_connected_components(scene.graph)
    assert scene.components() == want
    with mock.patch.object(searches, "COMPILED_FROM", 0):  # csgraph's count, as on kitti 160
        assert scene.components() == want


def test_reach_on_real_scenes_matches_the_breadth_first_search() -> None:
    """kitti (barrels, 4,417 places) and the city: random starts and avoided places, both ways."""
    rng = random.Random(3)
    for scene in (generate("kitti", seed=1, size=25), generate("city", seed=0)):
        ids = [p.id for p in scene.places]
        for _ in range(6):
            start, avoid = rng.choice(ids), set(rng.sample(ids, rng.choice([0, 3, 40])))
            want = set(scene.reachable(start, avoid=avoid))
            assert _ids(scene, scene.reach(start, avoid=avoid, compiled=True)) == want
            assert _ids(scene, scene.reach(start, avoid=avoid, compiled=False)) == want


def test_real_scene_reach_and_bounds_agree_with_networkx() -> None:
    """kitti 25 (4,417 places, barrels): the compiled reachability against networkx's connected
    component without the avoided places, and the exact bounds of the piece graph against
    networkx's Dijkstra from the seeds (with their initial costs), place for place."""
    scene = generate("kitti", seed=4, size=25)
    rng = random.Random(5)
    ids = [p.id for p in scene.places]
    g = nx.Graph(list(scene.edges))
    for _ in range(3):
        start, avoid = rng.choice(ids), set(rng.sample(ids, 30))
        want = nx.node_connected_component(g.subgraph(set(ids) - (avoid - {start})), start) if start not in avoid else set()
        assert _ids(scene, scene.reach(start, avoid=avoid, compiled=True)) == want
    fp = FreePieces(PlaceIndex(scene), ROBOT, compiled=True)
    h = nx.Graph()
    h.add_weighted_edges_from((u, v, w) for u in range(len(ids)) for v, w in fp.neighbours(u))
    seeds, banned = {7: 1.5, 900: 0.0}, set(rng.sample(range(len(ids)), 40)) - {7, 900}
    h.remove_nodes_from(banned)
    h.add_weighted_edges_from(("seed", s, c) for s, c in seeds.items())
    true = nx.single_source_dijkstra_path_length(h, "seed")
    bound = fp._bounds(seeds, banned, {0})
    assert all(bound(v) == pytest.approx(true.get(v, math.inf)) for v in range(len(ids)) if v not in banned)


def test_compiled_breadth_first_order_is_the_python_order() -> None:
    """The rows keep `walk`'s neighbour order, so csgraph's breadth-first order is the
    Python search's, place for place."""
    from scipy.sparse.csgraph import breadth_first_order

    scene = generate("kitti", seed=2, size=10)
    order = breadth_first_order(scene.place_graph.walk_rows.matrix(), 5, directed=True, return_predecessors=False)
    assert [scene.places[k].id for k in order] == scene.reachable(scene.places[5].id)


@settings(max_examples=60, deadline=None)
@given(skip=st.sets(st.tuples(st.integers(0, 3), st.integers(0, 3)), max_size=4),
       avoid=st.sets(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=6),
       target=st.tuples(st.integers(0, 3), st.integers(0, 3)))
def test_the_cut_is_the_same_through_the_compiled_searches(skip, avoid, target) -> None:  # type: ignore[no-untyped-def]
    start = (0, 0)
    skip, avoid = skip - {start, target}, avoid - {start, target}
    scene = grid_scene(4, 4, cell=1.0, skip=skip)
    banned = {f"P{i}_{j}" for i, j in avoid if (i, j) not in skip}
    python = cut_between(scene, "P0_0", f"P{target[0]}_{target[1]}", banned)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(searches, "COMPILED_FROM", 0)
        assert cut_between(scene, "P0_0", f"P{target[0]}_{target[1]}", banned) == python


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_exact_bounds_are_the_networkx_distances(data) -> None:  # type: ignore[no-untyped-def]
    """csgraph's bounds: the exact distance to the seeds (with their initial costs) avoiding the
    banned nodes, everywhere; the path from each node has that cost; and never below the Python
    A*'s bounds, which stay lower bounds."""
    n = data.draw(st.integers(1, 14))
    xy = [(data.draw(st.floats(0, 50)), data.draw(st.floats(0, 50))) for _ in range(n)]
    g = nx.Graph()
    g.add_nodes_from(range(n))
    for a, b in data.draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=3 * n)):
        if a != b:
            g.add_edge(a, b, weight=math.dist(xy[a], xy[b]) * data.draw(st.floats(1, 2)))
    nbrs = [[(v, d["weight"]) for v, d in g.adj[u].items()] for u in range(n)]
    seeds = {s: data.draw(st.floats(0, 5)) for s in data.draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=3))}
    banned = data.draw(st.sets(st.integers(0, n - 1), max_size=n // 3)) - set(seeds)
    sources = data.draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=3)) - banned
    h = nx.subgraph(g, set(range(n)) - banned).copy()
    h.add_node("seed")
    h.add_weighted_edges_from(("seed", s, c) for s, c in seeds.items())
    true = nx.single_source_dijkstra_path_length(h, "seed")
    exact = exact_bounds(seeds, Rows.of_weighted(nbrs), banned)
    python = lower_bounds(seeds, nbrs, xy, banned, sources)
    budgeted = lower_bounds(seeds, nbrs, xy, banned, sources, data.draw(st.integers(1, 14)))
    assert budgeted is None or all(budgeted(v) == python(v) for v in set(range(n)) - banned)
    for v in set(range(n)) - banned:
        assert exact(v) == pytest.approx(true.get(v, math.inf))
        assert exact(v) >= python(v) - 1e-9
        walk = exact.path(v)
        assert (walk is None) == (v not in true)
        if walk is not None:
            assert walk[0] == v and walk[-1] in seeds and not set(walk) & banned
            cost = seeds[walk[-1]] + sum(g.edges[a, b]["weight"] for a, b in zip(walk, walk[1:]))
            assert cost == pytest.approx(true[v])


def _chain_cost(fp: FreePieces, chain, sources, targets) -> float | None:  # type: ignore[no-untyped-def]
    if chain is None:
        return None
    xy = fp.index.xy
    return sources[chain[0]] + sum(math.dist(xy[a[0]], xy[b[0]]) for a, b in zip(chain, chain[1:])) + targets[chain[-1]]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(0, 6).map(lambda x: 10.0 * x), st.floats(0, 40), st.floats(1, 6)), max_size=8),
       st.tuples(st.floats(1, 59), st.floats(1, 39)), st.tuples(st.floats(1, 59), st.floats(1, 39)),
       st.sets(st.tuples(st.integers(0, 5), st.integers(0, 3)), max_size=3))
def test_piece_chains_cost_the_same_compiled_and_in_python(objs, start, goal, forbidden) -> None:  # type: ignore[no-untyped-def]
    """The piece search guided by csgraph's exact bounds (and its settled chain) finds chains as
    cheap as the one guided by the Python A*'s bounds, under objects and forbidden places."""
    scene = grid_scene(6, 4, objects={f"O{k}": o for k, o in enumerate(objs)})
    idx = PlaceIndex(scene)
    banned = {idx.pos[f"P{i}_{j}"] for i, j in forbidden}
    costs = []
    for compiled, first in ((False, None), (True, None), (None, 3), (None, 10**6)):
        with mock.patch.object(searches, "COMPILED_FROM", 0), mock.patch.object(searches, "PYTHON_FIRST", first):
            fp = FreePieces(idx, ROBOT, compiled=compiled)  # None: csgraph's after a Python try of `first` places
        cuts = fp.cuts((), frozenset(f"P{i}_{j}" for i, j in forbidden), frozenset())
        src = fp.ends(start, [idx.pos[p.id] for p in scene.places_at(*start) if idx.pos[p.id] not in banned], cuts)
        dst = fp.ends(goal, [idx.pos[p.id] for p in scene.places_at(*goal) if idx.pos[p.id] not in banned], cuts)
        costs.append(_chain_cost(fp, fp.chain(src, dst, goal, cuts, banned), src, dst))
    assert all((c is None) == (costs[0] is None) for c in costs)
    if costs[0] is not None:
        assert costs[1:] == pytest.approx([costs[0]] * 3)


def _links_one_by_one(fp: FreePieces, pairs, cuts):  # type: ignore[no-untyped-def]
    return [fp._compute_links(i, j, fp._key(i, cuts), fp._key(j, cuts), cuts) for i, j in pairs]


@pytest.mark.parametrize("kind,size", [("kitti", 25), ("city", None)])
def test_prefetched_links_are_the_ones_computed_one_by_one(kind, size) -> None:  # type: ignore[no-untyped-def]
    """The vectorised links of `_prefetch` (borders, pieces, free borders, crossing points and
    the pieces they touch) are those of `_compute_links`, pair for pair, on scenes whose barrels
    and bins cut places, with hazards cutting more."""
    scene = generate(kind, seed=0, size=size)
    idx = PlaceIndex(scene)
    fresh = FreePieces(idx, ROBOT)
    cut_places = [i for i in range(len(scene.places)) if fresh._has_objects[i]]
    rng = random.Random(0)
    pairs = sorted({(min(i, j), max(i, j)) for i in rng.sample(cut_places, min(300, len(cut_places))) for j, _w in fresh.neighbours(i)})
    from sgplan.space import hazard_obstacles

    for hazards in ({}, {o.id: 2.0 for o in rng.sample(list(scene.objects), 5)}):
        cuts = fresh.cuts(tuple(hazard_obstacles(scene, hazards)), frozenset(), frozenset())
        want = _links_one_by_one(FreePieces(idx, ROBOT), pairs, cuts)
        fp = FreePieces(idx, ROBOT)
        fp._prefetch(pairs, cuts)
        assert [fp._links[(fp._key(i, cuts), fp._key(j, cuts))] for i, j in pairs] == want


def test_kitti_routes_are_as_cheap_with_the_compiled_bounds(monkeypatch: pytest.MonkeyPatch) -> None:
    """Long kitti routes: the mid level's place sequence with csgraph's bounds is the one with
    the Python bounds, or one as cheap (centroid to centroid, as the search counts)."""
    scene = generate("kitti", seed=0, size=25)
    rng = random.Random(1)
    free = [p for p in scene.places if not scene.objects_intersecting(p.polygon, 1.0)]
    for _ in range(3):
        a, b = rng.sample(free, 2)
        plans = []
        for start_from in (searches.COMPILED_FROM, 0):
            monkeypatch.setattr(searches, "COMPILED_FROM", start_from)
            plans.append(MotionPlanner(scene, ROBOT).plan(a.centroid, b.centroid))
        assert plans[0].ok and plans[1].ok
        assert plans[1].places == plans[0].places or _cost(scene, plans[1].places) == pytest.approx(_cost(scene, plans[0].places))


def _cost(scene: SceneGraph, places: tuple[str, ...]) -> float:
    xy = [scene.place(p).centroid for p in places]
    return sum(math.dist(a, b) for a, b in zip(xy, xy[1:]))
