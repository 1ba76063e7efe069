"""The plan format round-trips: what `solve` writes, `validate` and other tools read back."""

from __future__ import annotations

import json

from hypothesis import given
from hypothesis import strategies as st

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
