"""Execution consistency: the places a skeleton relies on not visiting."""

from __future__ import annotations

from sgplan.goals import Atom, parse_goal
from sgplan.solve import consistency
from sgplan.solve.consistency import forbidden_places


def V(p: str) -> Atom:
    return Atom("VisitedPlace", (p,))


def test_negated_unit_clause_is_forbidden() -> None:
    g = parse_goal("(and (VisitedPlace A) (not (VisitedPlace B)))")
    assert forbidden_places(g, {V("S"), V("A")}) == {"B"}


def test_clause_forbidding_fewest_places_is_chosen() -> None:
    g = parse_goal("(or (and (VisitedPlace A) (not (VisitedPlace B)) (not (VisitedPlace C))) (and (VisitedPlace A) (not (VisitedPlace D))))")
    assert forbidden_places(g, {V("A")}) == {"D"}


def test_a_disjunct_the_skeleton_satisfies_positively_forbids_nothing() -> None:
    g = parse_goal("(and (VisitedPlace A) (or (not (VisitedPlace B)) (VisitedPlace C)))")
    assert forbidden_places(g, {V("A"), V("C")}) == frozenset()
    assert forbidden_places(g, {V("A")}) == {"B"}


def test_goal_not_reached_symbolically() -> None:
    assert forbidden_places(parse_goal("(VisitedPlace A)"), {V("S")}) is None


def test_action_parameters_are_never_forbidden() -> None:
    g = parse_goal("(imply (VisitedPlace H) (not (VisitedPlace B)))")
    assert forbidden_places(g, set(), parameters=["B"]) == frozenset()


def test_huge_normal_form_falls_back_to_forbidding_every_negated_place(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(consistency, "DNF_LIMIT", 2)
    g = parse_goal("(and (or (VisitedPlace A) (not (VisitedPlace B))) (or (VisitedPlace C) (not (VisitedPlace D))))")
    assert forbidden_places(g, {V("A"), V("C")}) == {"B", "D"}
    assert forbidden_places(g, {V("B")}) is None


def test_reachable_goal_only_drops_clauses() -> None:
    """Whatever satisfies the filtered goal satisfies the original (it is a sub-disjunction)."""
    import itertools

    import scenes
    from sgplan.goals import evaluate
    from sgplan.bench.sampler import sample_goal
    from sgplan.solve.reachability import reachable_goal

    scene = scenes.grid_scene(3, 2, cell=2.0, skip={(1, 1)})  # P1_0 is a cut place
    places = [p.id for p in scene.places]
    filtered = 0
    for seed in range(30):
        g = sample_goal(scene, {}, "P0_0", 3, 2, seed, kinds=("visit", "avoid"))
        r = reachable_goal(g, scene, "P0_0")
        if r is None or r is g:
            continue
        filtered += 1
        for bits in itertools.product([False, True], repeat=len(places)):
            true = {V(p) for p, b in zip(places, bits) if b}
            if evaluate(r, true):
                assert evaluate(g, true)
    assert filtered > 0  # the sampled goals did exercise the filter
