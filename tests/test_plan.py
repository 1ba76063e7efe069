"""The plan format round-trips: what `solve` writes, `validate` and other tools read back."""

from __future__ import annotations

import json
import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sgplan.errors import InputError
from sgplan.explanation import Blocked, Covered, Cut, NoPose, Timeout, UnsolvableTask
from sgplan.plan import Action, FollowPath, InspectObject, Pick, Plan, PlaceObject, Report, plan_from_dict

# Unrounded: the plan `solve` verified must be, bit for bit, the plan `validate` reads back.
coord = st.floats(-1e7, 1e7, allow_nan=False)
xy = st.tuples(coord, coord)
ident = st.text(min_size=1, max_size=8)
steps = st.one_of(
    st.lists(xy, min_size=1, max_size=6).map(lambda p: FollowPath(tuple(p))),
    ident.map(InspectObject),
    ident.map(Pick),
    st.builds(PlaceObject, ident, xy),
    st.just(Report()),
)


@given(
    status=st.sampled_from(["solved", "infeasible", "timeout", "error"]),
    actions=st.lists(st.builds(Action, ident, st.lists(ident, max_size=3).map(tuple)), max_size=4),
    motion=st.lists(steps, max_size=5),
)
def test_plan_json_round_trip(status, actions, motion) -> None:  # type: ignore[no-untyped-def]
    plan = Plan(status=status, actions=tuple(actions), motion=tuple(motion), stats={"planner_calls": 1})
    back = plan_from_dict(json.loads(plan.to_json()))
    assert back.status == plan.status
    assert back.actions == plan.actions
    assert back.motion == plan.motion


def test_paths_are_written_one_point_per_line() -> None:
    text = Plan(status="solved", motion=(FollowPath(((0.0, 1.5), (-2.25, 3e-5))),)).to_json()
    assert "[0.0, 1.5]" in text and "[-2.25, 3e-05]" in text


# --- the explanation of a plan that is not solved ------------------------------------------------

ids = st.lists(ident, max_size=3).map(tuple)
reasons = st.one_of(
    st.builds(Cut, st.one_of(st.none(), st.integers(0, 9)), st.one_of(st.none(), ident), ids, ident),
    st.builds(Covered, ident, ids, st.booleans(), ident),
    st.builds(NoPose, ident, ids, st.booleans(), ident, object=st.one_of(st.none(), ident)),
    st.builds(Blocked, ident, ident, ids, st.lists(xy, max_size=3).map(tuple), ident),
    st.builds(UnsolvableTask, ids, objects=ids, places=ids, message=ident),
    st.builds(Timeout, ident, st.one_of(st.none(), st.integers(0, 9)), places=ids, objects=ids, message=ident),
)


@given(status=st.sampled_from(["infeasible", "timeout", "error"]), why=st.lists(reasons, min_size=1, max_size=4))
def test_explanation_round_trips_with_its_kinds_and_ids(status, why) -> None:  # type: ignore[no-untyped-def]
    plan = Plan(status=status, message="no plan", explanation=tuple(why))
    d = json.loads(plan.to_json())
    assert [r["kind"] for r in d["explanation"]] == [r.kind for r in why]
    assert plan_from_dict(d).explanation == plan.explanation


def test_a_solved_plan_has_no_explanation_field_and_old_plans_still_read() -> None:
    assert "explanation" not in Plan(status="solved").to_dict()
    old = {"format": "sgplan-plan/1", "status": "infeasible", "message": "no plan"}
    assert plan_from_dict(old).explanation == ()


@pytest.mark.parametrize("bad, words", [
    ([{"kind": "because"}], "unknown reason kind"),
    ([{"kind": "cut", "place": "P1", "places": ["P2"]}], "needs 'clause'"),
    ([{"kind": "covered", "place": "P1", "objects": "O1"}], "list of ids"),
    ([{"kind": "blocked", "source": "P1", "target": "P2", "path": [[0, "x"]]}], "[x, y]"),
    ("cut", "must be a list"),
])
def test_a_malformed_explanation_is_an_input_error(bad, words) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match=re.escape(words)):
        plan_from_dict({"format": "sgplan-plan/1", "status": "infeasible", "explanation": bad})
