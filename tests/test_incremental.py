"""A held scene context carried over an update (`SceneContext.updated`): plans and verdicts on it
equal those on a context built afresh on the new scene (hypothesis over small object changes on
a real and a generated scene), and an update of a few objects shares the places' structures."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgplan.affects import on_scene
from sgplan.errors import InputError
from sgplan.motion.context import SceneContext
from sgplan.problem import load_problem
from sgplan.scene.changes import apply_changes, carried_over
from sgplan.scene.native import scene_from_dict, scene_to_dict
from sgplan.solve import SolveOptions, solve
from sgplan.task import TaskPlanner
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = {"office": ROOT / "problems" / "office.problem.json", "b45": ROOT / "problems" / "b45.problem.json"}


@pytest.fixture(scope="module")
def planner():
    with TaskPlanner() as tp:
        yield tp


@pytest.fixture(scope="module")
def held(planner):
    """Per problem: the problem, a context warmed by one solve, and that plan."""
    out = {}
    for name, path in PROBLEMS.items():
        prob = load_problem(path)
        ctx = SceneContext(prob.scene, prob.robot)
        out[name] = (prob, ctx, solve(prob, task_planner=planner, context=ctx).plan)
    return out


@st.composite
def object_changes(draw, prob, plan):
    """1-5 objects moved (some onto the plan's path), added or removed, and up to 3 places'
    traversable flags flipped (doors closed or opened)."""
    objs = [o for o in scene_to_dict(prob.scene)["objects"] if o["id"] not in prob.suspicious and o["id"] not in prob.movable]
    path = [xy for step in plan.motion if hasattr(step, "path") for xy in step.path]
    picked = draw(st.lists(st.sampled_from(range(len(objs))), min_size=1, max_size=5, unique=True))
    change, add, remove = [], [], []
    for n, k in enumerate(picked):
        o = dict(objs[k])
        kind = draw(st.sampled_from(["move", "onto", "add", "remove", "grow"]))
        if kind == "remove":
            remove.append(o["id"])
            continue
        x, y = draw(st.sampled_from(path)) if kind == "onto" else o["position"][:2]
        dx, dy = draw(st.floats(-2, 2)), draw(st.floats(-2, 2))
        moved = dict(o, position=[x + dx, y + dy, o["position"][2]], place=None)
        if kind == "grow":
            moved = dict(o, radius=o["radius"] + 0.3)
        (add if kind == "add" else change).append(dict(moved, id=f"NEW{n}") if kind == "add" else moved)
    places = scene_to_dict(prob.scene)["places"]
    flips = draw(st.lists(st.sampled_from(range(len(places))), max_size=3, unique=True))
    flipped = [dict(places[k], traversable=not places[k]["traversable"]) for k in flips]
    return {"objects": {"change": change, "add": add, "remove": remove}, "places": {"change": flipped}}


def plans_equal(a, b) -> bool:
    da, db = a.to_dict(), b.to_dict()
    da.pop("stats"), db.pop("stats")
    return da == db


@pytest.mark.parametrize("name", list(PROBLEMS))
@settings(max_examples=5, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_plans_and_verdicts_on_an_updated_context_equal_those_on_a_fresh_one(held, planner, name, data):
    prob, ctx, plan = held[name]
    new = apply_changes(prob.scene, data.draw(object_changes(prob, plan)))
    try:
        new_prob = on_scene(prob, new)
    except InputError as e:  # a change that blocks the start: no problem to plan there
        assert "start" in str(e)
        return
    up, fresh = ctx.updated(new), SceneContext(new, prob.robot)
    assert up.index.scene is new and up.pieces.scene is new
    n = range(len(new.places))
    assert [up.pieces.obstacles_at(i) for i in n] == [fresh.pieces.obstacles_at(i) for i in n]
    assert up.index.adj == fresh.index.adj and (up.index.edges == fresh.index.edges).all()
    assert [list(up.pieces.neighbours(i)) for i in n] == [list(fresh.pieces.neighbours(i)) for i in n]
    assert verify_plan(plan, new_prob, context=up).to_dict() == verify_plan(plan, new_prob, context=fresh).to_dict()
    options = SolveOptions(time_limit=60)
    a = solve(new_prob, options, task_planner=planner, context=up).plan
    b = solve(new_prob, options, task_planner=planner, context=fresh).plan
    assert plans_equal(a, b)
    if a.status == "solved":
        assert verify_plan(a, new_prob).valid
    again = apply_changes(new, {"objects": {"remove": [new.objects[0].id]}})  # a second update on the carried context
    assert [up.updated(again).pieces.obstacles_at(i) for i in range(len(again.places))] == [
        SceneContext(again, prob.robot).pieces.obstacles_at(i) for i in range(len(again.places))]


def test_an_update_of_objects_or_flags_shares_the_place_structures(held):
    prob, ctx, _plan = held["office"]
    o = prob.scene.objects[3]
    new = apply_changes(prob.scene, {"objects": {"remove": [o.id]}})
    assert new.places is prob.scene.places and new.place_tree is prob.scene.place_tree
    up = ctx.updated(new)
    assert up.index.adj is ctx.index.adj and up.pieces.neighbours(0) is ctx.pieces.neighbours(0)
    assert o.id not in up.pieces.obstacle_ids and o.id in ctx.pieces.obstacle_ids  # the held one is unchanged
    first = scene_to_dict(prob.scene)["places"][0]
    door = apply_changes(prob.scene, {"places": {"change": [dict(first, traversable=not first["traversable"])]}})
    assert door.places[0].polygon is prob.scene.places[0].polygon and door.place_tree is prob.scene.place_tree
    assert ctx.updated(door).index.adj is not ctx.index.adj  # a door: the index patched, not built afresh
    ring = first["polygon"]
    moved = apply_changes(prob.scene, {"places": {"change": [dict(first, polygon=[[x + 0.1, y] for x, y in ring])]}})
    assert moved.places is not prob.scene.places and ctx.updated(moved)._index is None  # a shape changed: built afresh


def test_a_snapshot_with_only_objects_and_flags_changed_is_carried_over(held):
    prob, _ctx, _plan = held["office"]
    data = scene_to_dict(prob.scene)
    data["objects"][0]["position"][0] += 1.0
    snap = scene_from_dict(data)
    shared = carried_over(prob.scene, snap)
    assert shared.places is prob.scene.places
    assert shared.objects[0] == snap.objects[0] and shared.objects[1] is prob.scene.objects[1]
    data["places"][0]["traversable"] = not data["places"][0]["traversable"]
    door = carried_over(prob.scene, scene_from_dict(data))  # a flag: the shapes still shared
    assert door.places[0].polygon is prob.scene.places[0].polygon and door.places[0].traversable is not prob.scene.places[0].traversable
    data["places"][0]["polygon"][0][0] += 0.01
    other = scene_from_dict(data)
    assert carried_over(prob.scene, other) is other
