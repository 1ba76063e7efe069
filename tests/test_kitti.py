"""The KITTI-like road network: long roads, dead ends, few loops, and barrels that close roads."""

from __future__ import annotations

import math

import networkx as nx
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.scene.generators import generate
from sgplan.scene.native import scene_to_dict


@settings(max_examples=8)
@given(seed=st.integers(0, 10_000), size=st.integers(8, 11))
def test_roads_have_dead_ends_few_loops_and_barrels_on_cut_places(seed: int, size: int) -> None:
    scene = generate("kitti", seed=seed, size=size)
    g = scene.graph
    assert nx.is_connected(g)
    assert len(g.edges) - len(g.nodes) + 1 <= max(1, size // 3)  # independent cycles
    assert any(g.degree(p) == 1 for p in g.nodes)  # dead ends
    cut = set(nx.articulation_points(g))
    barrels = dict(scene.metadata)["suspicious"].split()
    assert len(barrels) == 13
    # ten barrels stand on places whose removal disconnects the map: no way round them
    assert sum(scene.object_index[o].place in cut for o in barrels) >= 10


def test_every_barrel_hazard_closes_its_road() -> None:
    """Every point of the barrel's cross-section of the 2 m road where the robot's centre can be
    (0.3 m from both kerbs) lies inside the hazard disk: the road is closed until inspected."""
    from shapely.ops import unary_union

    scene = generate("kitti", seed=0, size=10)
    meta = dict(scene.metadata)
    barrels = meta["suspicious"].split()
    hz = float(meta["hazard_radius"])
    assert len(barrels) == 13
    for oid in barrels:
        o = scene.object_index[oid]
        region = scene.place_index[o.place].region
        x0, y0, x1, y1 = unary_union([p.polygon for p in scene.places if p.region == region]).bounds
        horizontal = (x1 - x0) > (y1 - y0)
        assert (y1 - y0 if horizontal else x1 - x0) == 2.0
        for k in range(15):
            c = 0.3 + 1.4 * k / 14
            pt = (o.xy[0], y0 + c) if horizontal else (x0 + c, o.xy[1])
            assert math.dist(pt, o.xy) < hz


def test_same_seed_same_scene() -> None:
    assert scene_to_dict(generate("kitti", seed=3, size=5)) == scene_to_dict(generate("kitti", seed=3, size=5))
