"""Goal logic: negation normal form, CNF/DNF with a work budget, entailed literals, substitution."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from sgplan.errors import NormalFormTooLarge
from sgplan.goals.syntax import VISITED_PLACE, And, Atom, Formula, Imply, Not, Or


@dataclass(frozen=True)
class Lit:
    atom: Atom
    positive: bool = True

    def negate(self) -> Lit:
        return Lit(self.atom, not self.positive)


def visit_places(lits: Iterable[Lit], positive: bool) -> set[str]:
    """The places of the VisitedPlace literals among `lits` of this sign (to visit, to avoid)."""
    return {lit.atom.args[0] for lit in lits if lit.positive == positive and lit.atom.pred == VISITED_PLACE}



def to_nnf(f: Formula, positive: bool = True) -> Formula:
    """Negation normal form: Not only directly above atoms, no Imply."""
    if isinstance(f, Atom):
        return f if positive else Not(f)
    if isinstance(f, Not):
        return to_nnf(f.arg, not positive)
    if isinstance(f, Imply):
        return to_nnf(Or((Not(f.left), f.right)), positive)
    args = tuple(to_nnf(a, positive) for a in f.args)
    conj = isinstance(f, And) == positive
    return And(args) if conj else Or(args)


Clauses = tuple[frozenset[Lit], ...]
WORK_LIMIT = 500_000  # set operations per normal form; past it, NormalFormTooLarge


class _Budget:
    """Counts the set operations of one normal-form computation: the clause-count limit alone
    lets the quadratic subsumption check run for many seconds just below it."""

    def __init__(self, limit: int) -> None:
        self.left = limit

    def spend(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise NormalFormTooLarge(f"normal form needs more than {WORK_LIMIT:,} set operations")


def _minimise(sets: Iterable[frozenset[Lit]], budget: _Budget) -> Clauses:
    """Drop repeated and subsumed sets (none is complementary: `_product` drops those)."""
    uniq: dict[frozenset[Lit], None] = dict.fromkeys(sets)
    by_size = sorted(uniq, key=len)
    kept: list[frozenset[Lit]] = []
    for s in by_size:
        budget.spend(len(kept) + 1)
        if not any(k <= s for k in kept):
            kept.append(s)
    order = {s: i for i, s in enumerate(uniq)}
    return tuple(sorted(kept, key=order.__getitem__))


def _clash(a: Iterable[Lit], b: frozenset[Lit] | set[Lit]) -> bool:
    """Whether the union of two non-complementary sets is complementary (a tautological clause,
    a contradictory term): only a literal of one against the other can be."""
    return any(lit.negate() in b for lit in a)


def _product(parts: list[Clauses], limit: int | None, budget: _Budget) -> Clauses:
    """The unions of one set from each part (an Or in CNF, an And in DNF), minimised part by
    part. A union is tested for complementary literals from its smaller side only, and a run of
    one-set parts met while there is one set grows that set in place: re-testing and copying
    every literal of every union made an (or ...) of n atoms cost n².
    The result is the same, in the same order."""
    acc: Clauses = (frozenset(),)
    i = 0
    while i < len(parts):
        if len(acc) == 1 and len(parts[i]) == 1:
            grown, j = _grow(acc[0], parts, i)
            budget.spend(j - i)
            if grown is None:  # complementary: no union is left, and none will be
                return ()
            acc, i = (grown,), j
            continue
        p = parts[i]
        if limit is not None and len(acc) * len(p) > limit:
            raise NormalFormTooLarge(f"normal form exceeds {limit} clauses")
        budget.spend(len(acc) * len(p))
        acc = _minimise((a | b for a in acc for b in p if not (_clash(b, a) if len(b) <= len(a) else _clash(a, b))), budget)
        i += 1
    return acc


def _grow(start: frozenset[Lit], parts: list[Clauses], i: int) -> tuple[frozenset[Lit] | None, int]:
    """`start` united with the one set of each of parts[i:j] (the run of one-set parts), and j;
    None if the union is complementary."""
    grown = set(start)
    j = i
    while j < len(parts) and len(parts[j]) == 1:
        if _clash(parts[j][0], grown):
            return None, j
        grown.update(parts[j][0])
        j += 1
    return frozenset(grown), j


def _normal(f: Formula, outer_and: bool, limit: int | None, budget: _Budget) -> Clauses:
    # outer_and=True: CNF (conjunction of clauses); False: DNF (disjunction of terms)
    if isinstance(f, Atom):
        return (frozenset({Lit(f, True)}),)
    if isinstance(f, Not):
        assert isinstance(f.arg, Atom)
        return (frozenset({Lit(f.arg, False)}),)
    parts = [_normal(a, outer_and, limit, budget) for a in f.args]  # type: ignore[union-attr]
    if isinstance(f, And) == outer_and:
        acc = _minimise((s for p in parts for s in p), budget)
    else:
        acc = _product(parts, limit, budget)
    if limit is not None and len(acc) > limit:
        raise NormalFormTooLarge(f"normal form exceeds {limit} clauses")
    return acc


def to_cnf(f: Formula, limit: int | None = None) -> Clauses:
    """Clauses (sets of literals, each a disjunction), conjoined; tautologies and subsumed dropped.
    An empty tuple means true. NormalFormTooLarge when more than `limit` clauses arise or the
    work exceeds WORK_LIMIT set operations."""
    return _normal(to_nnf(f), True, limit, _Budget(WORK_LIMIT))


def to_dnf(f: Formula, limit: int | None = None) -> Clauses:
    """Terms (sets of literals, each a conjunction), disjoined; contradictions and subsumed dropped.
    An empty tuple means false. NormalFormTooLarge when more than `limit` terms arise or the
    work exceeds WORK_LIMIT set operations."""
    return _normal(to_nnf(f), False, limit, _Budget(WORK_LIMIT))


def entailed_literals(f: Formula) -> frozenset[Lit]:
    """Literals every model of `f` satisfies, found structurally (sound, not complete)."""
    g = to_nnf(f)

    def units(h: Formula) -> frozenset[Lit]:
        if isinstance(h, Atom):
            return frozenset({Lit(h, True)})
        if isinstance(h, Not):
            return frozenset({Lit(h.arg, False)})  # type: ignore[arg-type]
        sets = [units(a) for a in h.args]  # type: ignore[union-attr]
        if isinstance(h, And):
            return frozenset().union(*sets)
        return frozenset.intersection(*sets)

    return units(g)


def substitute(f: Formula, values: Mapping[Atom, bool]) -> Formula | bool:
    """Replace atoms by constants and simplify; returns a formula or a bool."""
    if isinstance(f, Atom):
        return values.get(f, f)
    if isinstance(f, Not):
        a = substitute(f.arg, values)
        return (not a) if isinstance(a, bool) else Not(a)
    if isinstance(f, Imply):
        left = substitute(f.left, values)
        right = substitute(f.right, values)
        if left is False or right is True:
            return True
        if left is True:
            return right
        if right is False:
            return Not(left)  # type: ignore[arg-type]
        return Imply(left, right)  # type: ignore[arg-type]
    conj = isinstance(f, And)
    args: list[Formula] = []
    for a in f.args:
        v = substitute(a, values)
        if isinstance(v, bool):
            if v != conj:  # a false conjunct or a true disjunct decides it
                return v
            continue
        args.append(v)
    if not args:
        return conj
    if len(args) == len(f.args):
        return f if all(x is y for x, y in zip(args, f.args)) else (And(tuple(args)) if conj else Or(tuple(args)))
    return And(tuple(args)) if conj else Or(tuple(args))

