"""The scene's one integer place graph (`sgplan.scene.placegraph`) and every search beside it
(`sgplan.scene.searches`: breadth-first, hop counts and fewest-hop paths, Dijkstra, A*, and
csgraph's reachability, distances and components) against networkx on random place graphs: the
same places reached, the same distances, paths that are valid and as cheap as networkx's. A flag
change (a door closed) derives the graph of the new scene, which must be the graph a fresh build
gives."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.scene import searches
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_from_dict
from sgplan.scene.placegraph import PlaceGraph
from scenes import rect


@st.composite
def scenes(draw: st.DrawFn) -> SceneGraph:
    """Unit boxes at random grid cells (several may share one: overlapping places), random
    edges, some places untraversable."""
    n = draw(st.integers(1, 14))
    cells = draw(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=n, max_size=n))
    places = [{"id": f"P{k}", "polygon": rect(x, y, x + 1, y + 1), "traversable": draw(st.integers(0, 4)) > 0}
              for k, (x, y) in enumerate(cells)]
    pairs = draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] < e[1]), max_size=3 * n))
    return scene_from_dict({"format": "sgplan-scene/1", "name": "g", "places": places,
                            "edges": [[f"P{a}", f"P{b}"] for a, b in sorted(pairs)]})


def _weighted(g: PlaceGraph, banned: set[int] = frozenset(), blocked: frozenset = frozenset()) -> nx.Graph:  # type: ignore[assignment]
    """networkx's graph of the traversable places not banned, edges weighted by centroid distance."""
    h = nx.Graph()
    h.add_nodes_from(i for i in range(g.size) if g.traversable[i] and i not in banned)
    for a, b in g.ends.tolist():
        if a in h and b in h and (min(a, b), max(a, b)) not in blocked:
            h.add_edge(a, b, weight=math.dist(g.xy[a], g.xy[b]))
    return h


def _walked(g: PlaceGraph, start: int, banned: set[int]) -> set[int]:
    """Reachability by networkx: steps along edges into traversable places not banned."""
    if start in banned:
        return set()
    d = nx.DiGraph()
    d.add_nodes_from(range(g.size))
    d.add_edges_from((x, y) for a, b in g.ends.tolist() for x, y in ((a, b), (b, a)) if g.traversable[y] and y not in banned)
    return {start} | nx.descendants(d, start)


def _cost(g: PlaceGraph, path: list[int]) -> float:
    return sum(math.dist(g.xy[a], g.xy[b]) for a, b in zip(path, path[1:]))


@settings(max_examples=150, deadline=None)
@given(scenes(), st.data())
def test_reachability_python_and_compiled_agrees_with_networkx(scene, data) -> None:  # type: ignore[no-untyped-def]
    g = scene.place_graph
    start = data.draw(st.integers(0, g.size - 1))
    banned = data.draw(st.sets(st.integers(0, g.size - 1), max_size=g.size))
    mask = np.isin(np.arange(g.size), list(banned))
    want = _walked(g, start, banned)
    order = searches.breadth_first(g.walk, start, mask) if start not in banned else []
    assert order is not None and set(order) == want and len(order) == len(set(order))
    for compiled in (False, True):
        assert set(np.flatnonzero(g.reach(start, mask, compiled=compiled)).tolist()) == want
    until = data.draw(st.sets(st.integers(0, g.size - 1), max_size=3))
    early = set(np.flatnonzero(g.reach(start, mask, until, compiled=False)).tolist())
    assert until & want <= early <= want


@settings(max_examples=150, deadline=None)
@given(scenes(), st.data())
def test_dijkstra_distances_are_networkx_s_and_the_frontier_bounds_the_rest(scene, data) -> None:  # type: ignore[no-untyped-def]
    g = scene.place_graph
    seeds = {s: data.draw(st.floats(0, 5)) for s in data.draw(st.sets(st.integers(0, g.size - 1), min_size=1, max_size=3))
             if g.traversable[s]}
    h = _weighted(g)
    h.add_node("seed")
    h.add_weighted_edges_from(("seed", s, c) for s, c in seeds.items())
    true = nx.single_source_dijkstra_path_length(h, "seed")
    dist, frontier = g.distances(seeds)
    assert dist.keys() == true.keys() - {"seed"} and frontier == []
    assert all(d == pytest.approx(true[v]) for v, d in dist.items())
    settle = data.draw(st.integers(1, g.size))
    part, frontier = g.distances(seeds, settle=settle)
    assert len(part) <= settle and all(d == pytest.approx(true[v]) for v, d in part.items())
    assert all(d >= true[v] - 1e-9 for d, v in frontier)  # each open distance is a path's length
    rest = [true[v] for v in true.keys() - part.keys() - {"seed"}]
    assert not rest or min(d for d, _v in frontier) <= min(rest) + 1e-9  # and the least bounds the rest


@settings(max_examples=150, deadline=None)
@given(scenes(), st.data())
def test_astar_paths_are_valid_and_as_cheap_as_networkx_s(scene, data) -> None:  # type: ignore[no-untyped-def]
    g = scene.place_graph
    s, t = data.draw(st.integers(0, g.size - 1)), data.draw(st.integers(0, g.size - 1))
    forbidden = data.draw(st.sets(st.integers(0, g.size - 1), max_size=g.size // 3)) - {s, t}
    blocked = frozenset((min(a, b), max(a, b)) for a, b in data.draw(st.sets(st.sampled_from([tuple(e) for e in g.ends.tolist()]), max_size=3))
                        ) if len(g.ends) else frozenset()
    path = g.astar({s: 0.0}, {t: 0.0}, g.xy[t], forbidden=forbidden, blocked=blocked)
    h = _weighted(g, forbidden, blocked)
    if s not in h or t not in h or not nx.has_path(h, s, t):
        assert path is None
        return
    assert path is not None and path[0] == s and path[-1] == t
    assert all(h.has_edge(a, b) for a, b in zip(path, path[1:]))
    assert _cost(g, path) == pytest.approx(nx.dijkstra_path_length(h, s, t))


@settings(max_examples=100, deadline=None)
@given(scenes())
def test_components_are_networkx_s(scene) -> None:  # type: ignore[no-untyped-def]
    h = nx.Graph()
    h.add_nodes_from(range(len(scene.places)))
    h.add_edges_from(scene.place_graph.ends.tolist())
    assert scene.place_graph.components() == nx.number_connected_components(h) == scene.components()


@settings(max_examples=100, deadline=None)
@given(scenes(), st.data())
def test_a_flag_change_derives_the_graph_a_fresh_build_gives(scene, data) -> None:  # type: ignore[no-untyped-def]
    """`with_place_flags` (doors closed and opened) on a scene whose graph was built: the new
    scene's adjacency is remade only around the flipped places, and equals a fresh build's."""
    before = scene.place_graph
    before.adj, before.walk  # built: the new scene derives from them
    flips = data.draw(st.sets(st.integers(0, len(scene.places) - 1), max_size=3))
    from dataclasses import replace

    new = scene.with_place_flags({k: replace(scene.places[k], traversable=not scene.places[k].traversable) for k in flips})
    got = new.place_graph
    fresh = PlaceGraph.of(new.place_position, new.edge_ends, [p.traversable for p in new.places], new.polygons)
    assert got is not before and got.xy is before.xy  # derived, the centroids shared
    assert got.adj == fresh.adj and got.walk == fresh.walk and got.traversable == fresh.traversable
    assert np.array_equal(got.edges, fresh.edges)
    assert new.with_objects(()).place_graph is got  # an object change shares it whole


@settings(max_examples=150, deadline=None)
@given(scenes(), st.data())
def test_hop_counts_and_fewest_hop_paths_are_networkx_s(scene, data) -> None:  # type: ignore[no-untyped-def]
    g = scene.place_graph
    start, target = data.draw(st.integers(0, g.size - 1)), data.draw(st.integers(0, g.size - 1))
    banned = data.draw(st.sets(st.integers(0, g.size - 1), max_size=g.size // 3)) - {target}
    d = nx.DiGraph()
    d.add_nodes_from(range(g.size))
    d.add_edges_from((x, y) for a, b in g.ends.tolist() for x, y in ((a, b), (b, a)) if g.traversable[y])
    limit = data.draw(st.integers(0, 5))
    assert searches.hops(g.walk, start, limit) == nx.single_source_shortest_path_length(d, start, cutoff=limit)
    h = d.subgraph(set(range(g.size)) - banned | {start})
    path = searches.fewest_steps(g.walk, start, target, banned)
    if not nx.has_path(h, start, target):
        assert path is None
        return
    assert path is not None and path[0] == start and path[-1] == target and not set(path[1:]) & banned
    assert all(h.has_edge(a, b) for a, b in zip(path, path[1:]))
    assert len(path) - 1 == nx.shortest_path_length(h, start, target)
