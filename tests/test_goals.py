"""Goal formulas: parsing, printing, normal forms, checks and sampling."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from click.testing import CliRunner

from sgplan.errors import GoalError
from sgplan.goals import (
    And, Atom, Exists, Forall, Imply, Lit, Not, Or, Var, check_goal, evaluate, format_goal, objects_of, parse_goal,
    places_of, to_cnf, to_dnf, to_nnf,
)
from sgplan.bench.sampler import sample_goal
from sgplan.scene.native import scene_from_dict

IDS = st.text(min_size=0, max_size=6)
ATOMS = st.one_of(
    st.builds(lambda p: Atom("VisitedPlace", (p,)), IDS),
    st.builds(lambda o: Atom("Safe", (o,)), IDS),
    st.builds(lambda o, p: Atom("ObjectAtPlace", (o, p)), IDS, IDS),
    st.just(Atom("Reported", ())),
)


def _formulas(atoms):  # type: ignore[no-untyped-def]
    return st.recursive(
        atoms,
        lambda sub: st.one_of(
            st.builds(Not, sub),
            st.builds(And, st.lists(sub, min_size=1, max_size=3).map(tuple)),
            st.builds(Or, st.lists(sub, min_size=1, max_size=3).map(tuple)),
            st.builds(Imply, sub, sub),
        ),
        max_leaves=8,
    )


FORMULAS = _formulas(ATOMS)
VARS = st.from_regex(r"[a-z0-9_][a-z0-9_-]{0,3}", fullmatch=True).map(Var)
TYPES = st.text(min_size=1, max_size=6).filter(lambda t: t.lower() not in ("place", "region"))


@st.composite
def _quantified(draw, sub):  # type: ignore[no-untyped-def]
    """A quantifier whose variables each stand for an object (as the parser requires), over `sub`."""
    names = draw(st.lists(VARS, min_size=1, max_size=3, unique=True))
    params = tuple((v, draw(TYPES)) for v in names)
    uses = tuple(Atom("Safe", (v,)) if i % 2 else Atom("ObjectAtPlace", (v, draw(IDS))) for i, v in enumerate(names))
    return draw(st.sampled_from([Exists, Forall]))(params, And((*uses, draw(sub))))


QUANTIFIED = st.recursive(FORMULAS, lambda sub: st.one_of(_quantified(sub), st.builds(Not, sub)), max_leaves=4)
# few distinct atoms so random assignments exercise the normal forms
SMALL = _formulas(st.sampled_from([Atom("VisitedPlace", (p,)) for p in "ABC"] + [Atom("Safe", ("O",)), Atom("Reported", ())]))


@given(st.one_of(FORMULAS, QUANTIFIED))
def test_round_trip(f):
    assert parse_goal(format_goal(f)) == f


def _holds(clauses, true, conj):  # type: ignore[no-untyped-def]
    sat = lambda c: [(l.atom in true) == l.positive for l in c]  # noqa: E731
    return all(any(sat(c)) for c in clauses) if conj else any(all(sat(c)) for c in clauses)


@given(SMALL)
@settings(max_examples=150)
def test_cnf_dnf_nnf_equivalent_under_every_assignment(f):
    atoms = sorted({a for a in [Atom("VisitedPlace", (p,)) for p in "ABC"] + [Atom("Safe", ("O",)), Atom("Reported", ())]}, key=str)
    cnf, dnf, nnf = to_cnf(f), to_dnf(f), to_nnf(f)
    for bits in itertools.product([False, True], repeat=len(atoms)):
        true = {a for a, b in zip(atoms, bits) if b}
        v = evaluate(f, true)
        assert _holds(cnf, true, True) == v
        assert _holds(dnf, true, False) == v
        assert evaluate(nnf, true) == v


def test_parse_case_insensitive_canonical_output():
    f = parse_goal("(OR (AND (visitedplace P6) (NOT (VisitedPlace P1))) (safe O3) (IMPLY (reported) (objectatplace O1 P2)))")
    assert format_goal(f) == (
        "(or (and (VisitedPlace P6) (not (VisitedPlace P1))) (Safe O3) (imply (Reported) (ObjectAtPlace O1 P2)))"
    )
    assert places_of(f) == ("P6", "P1", "P2")
    assert objects_of(f) == ("O3", "O1")


def test_quoted_ids_with_spaces_parentheses_semicolons():
    f = parse_goal('(VisitedPlace "a (b); \\"c\\"")')
    assert f == Atom("VisitedPlace", ('a (b); "c"',))
    assert parse_goal(format_goal(f)) == f


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("(and (VisitedPlace P1)", "position 23"),
        ("(VisitedPlace P1 P2)", "takes 1 argument"),
        ("(Flying P1)", "unknown predicate 'Flying' at position 2"),
        ("(not (Safe O1) (Safe O2))", "exactly one argument"),
        ("(VisitedPlace P1) (Safe O1)", "unexpected '(' at position 19"),
        ("", "empty"),
        ("(and)", "at least one argument"),
        ('(Safe "O1)', "unterminated"),
    ],
)
def test_syntax_errors_are_one_line_with_position(text, fragment):
    with pytest.raises(GoalError) as e:
        parse_goal(text)
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)


def _grid(n=3):  # type: ignore[no-untyped-def]
    places, edges = [], []
    for i in range(n):
        for j in range(n):
            places.append({"id": f"P{i}{j}", "polygon": [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]],
                           "traversable": (i, j) != (1, 1)})
            if i:
                edges.append([f"P{i-1}{j}", f"P{i}{j}"])
            if j:
                edges.append([f"P{i}{j-1}", f"P{i}{j}"])
    places.append({"id": "ISLAND", "polygon": [[10, 10], [11, 10], [11, 11], [10, 11]]})
    objs = [{"id": f"O{k}", "position": [k + 0.5, 0.5], "radius": 0.1} for k in range(3)]
    return scene_from_dict({"format": "sgplan-scene/1", "name": "g", "places": places, "edges": edges, "objects": objs})


def test_check_goal_messages():
    scene = _grid()
    check_goal(parse_goal("(and (VisitedPlace P00) (Safe O1))"), scene, {"O1": 1.0})
    with pytest.raises(GoalError, match="unknown place id 'P99'"):
        check_goal(parse_goal("(VisitedPlace P99)"), scene, {})
    with pytest.raises(GoalError, match="unknown object id 'O9'"):
        check_goal(parse_goal("(Safe O9)"), scene, {})
    with pytest.raises(GoalError, match=r"Safe\(O2\): O2 is not suspicious"):
        check_goal(parse_goal("(Safe O2)"), scene, {"O1": 1.0})


@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 10**6), st.booleans())
@settings(max_examples=60)
def test_sample_goal_shape(n, k, seed, visit_avoid_only):
    scene = _grid()
    kinds = ("visit", "avoid") if visit_avoid_only else ("visit", "avoid", "inspect")
    f = sample_goal(scene, ["O0", "O1"], "P00", n, k, seed, kinds=kinds)
    assert f == sample_goal(scene, ["O0", "O1"], "P00", n, k, seed, kinds=kinds)  # seeded
    assert isinstance(f, Or) and len(f.args) == n
    reachable = {"P01", "P02", "P10", "P12", "P20", "P21", "P22"}  # traversable, connected, not start
    for term in f.args:
        assert isinstance(term, And) and len(term.args) == k
        lits = [Lit(a, True) if isinstance(a, Atom) else Lit(a.arg, False) for a in term.args]
        assert len({l.atom for l in lits}) == k  # distinct, hence non-contradictory
        for l in lits:
            if l.atom.pred == "VisitedPlace":
                assert l.atom.args[0] in reachable
            else:
                assert l.positive and l.atom.pred == "Safe" and not visit_avoid_only
    check_goal(f, scene, {"O0": 1.0, "O1": 1.0})


def test_sample_goal_too_few_atoms():
    with pytest.raises(GoalError, match="distinct literals"):
        sample_goal(_grid(), [], "P00", 1, 8, 0)


def test_goal_command(tmp_path):
    from sgplan.cli import cli
    from sgplan.scene.native import scene_to_dict
    import json

    path = tmp_path / "g.scene.json"
    path.write_text(json.dumps(scene_to_dict(_grid())))
    r = CliRunner().invoke(cli, ["goal", str(path), "--clauses", "2", "--literals", "2", "--seed", "5", "--start", "P00"])
    assert r.exit_code == 0, r.output
    f = parse_goal(r.output)
    assert isinstance(f, Or) and len(f.args) == 2
    r2 = CliRunner().invoke(cli, ["goal", str(path), "-n", "2", "-k", "2", "-s", "5", "--start", "P00"])
    assert r2.output == r.output
    bad = CliRunner().invoke(cli, ["goal", str(path), "--start", "NOPE"])
    assert bad.exit_code == 2 and "unknown place id 'NOPE'" in bad.output


def test_normal_forms_of_a_disjunction_as_wide_as_the_expansion_limit():
    # How long this takes (it was n²: 50 s for 2,000 atoms) is measured by scripts/bench_normal_forms.py.
    from sgplan.goals import MAX_EXPANSION

    atoms = [Atom("VisitedPlace", (f"P{i}",)) for i in range(MAX_EXPANSION)]
    (clause,) = to_cnf(Or(tuple(atoms)))
    assert {l.atom for l in clause} == set(atoms) and all(l.positive for l in clause)
    assert to_cnf(Or((*atoms, Not(atoms[0])))) == ()  # a tautology is still found
