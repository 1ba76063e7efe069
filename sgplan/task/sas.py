"""Fast Downward's SAS task text (``output.sas``, version 3): parse, write, and forbid action sets.

``parse_sas`` and ``write_sas`` are exact inverses on what FD's translator writes, so a task is
translated once and every later skeleton of it is a search on an edited copy (``leave_out``)
instead of a new translation of edited PDDL.

``leave_out(task, skeletons)`` keeps exactly the plans that leave out at least one action of every
given skeleton (the meaning of ``distinct="actions"``). A phase variable counts the earlier
skeletons; for skeleton j a zero-cost helper operator per distinct action a of it, applicable only
in phase j, moves to phase j+1 and bans a. A banned action's operators (every operator of that
name: the translator splits an action with a disjunctive precondition into several) need it not
banned, and phase K (every choice made); the goal needs phase K. The helpers touch only the new
variables, so a plan of the edited task minus its K helper steps is a plan of the original that
uses no banned action, one per earlier skeleton; conversely every plan of the original that leaves
out some action of each skeleton becomes one by prefixing the K choices. An action the translator
pruned (no operator: it can never run) is left out for free: its helper only moves the phase on.

``python -m sgplan.task.sascmd`` applies ``leave_out`` to a file (the step ``-v`` prints).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

from sgplan.errors import PlannerError
from sgplan.task.fd import GroundAction

Fact = tuple[int, int]  # (variable, value)

_VERSION = 3


@dataclass(frozen=True)
class Variable:
    name: str
    axiom_layer: int  # -1: a state variable; >= 0: derived by axioms of that layer
    values: tuple[str, ...]  # FD's fact names, "Atom p(a)" / "NegatedAtom p(a)" / "<none of those>"


@dataclass(frozen=True)
class Effect:
    conditions: tuple[Fact, ...]
    var: int
    pre: int  # -1: any value
    post: int


@dataclass(frozen=True)
class Operator:
    name: str  # "action arg ..." as the plan prints it, lower-case
    prevail: tuple[Fact, ...]
    effects: tuple[Effect, ...]
    cost: int


@dataclass(frozen=True)
class Axiom:
    conditions: tuple[Fact, ...]
    var: int
    pre: int
    post: int


@dataclass(frozen=True)
class SasTask:
    metric: bool  # False: unit cost (the search counts every operator as 1)
    variables: tuple[Variable, ...]
    mutexes: tuple[tuple[Fact, ...], ...]
    init: tuple[int, ...]
    goal: tuple[Fact, ...]
    operators: tuple[Operator, ...]
    axioms: tuple[Axiom, ...]


class _Lines:
    """The task's lines, read front to back; a malformed task is a PlannerError naming the line."""

    def __init__(self, text: str) -> None:
        self.lines = text.split("\n")
        self.n = len(self.lines)
        self.i = 0

    def next(self) -> str:
        i = self.i
        if i >= self.n:
            raise PlannerError("SAS task: unexpected end of file")
        self.i = i + 1
        return self.lines[i]

    def ints(self, n: int | None = None) -> list[int]:
        line = self.next()
        try:
            values = list(map(int, line.split(" ")))
        except ValueError:
            raise self.error(f"expected numbers, got {line[:60]!r}") from None
        if n is not None and len(values) != n:
            raise self.error(f"expected {n} numbers, got {line[:60]!r}")
        return values

    def int(self) -> int:
        return self.ints(1)[0]

    def fact(self) -> Fact:
        var, val = self.ints(2)
        return var, val

    def expect(self, word: str) -> None:
        line = self.next()
        if line != word:
            raise self.error(f"expected {word!r}, got {line[:60]!r}")

    def error(self, why: str) -> PlannerError:
        return PlannerError(f"SAS task line {self.i}: {why}")


def _variable(r: _Lines) -> Variable:
    r.expect("begin_variable")
    name, layer, size = r.next(), r.int(), r.int()
    values = tuple(r.next() for _ in range(size))
    r.expect("end_variable")
    return Variable(name, layer, values)


def _fact_block(r: _Lines, name: str) -> tuple[Fact, ...]:
    """``begin_NAME``, a count, that many facts, ``end_NAME`` (a mutex group, the goal)."""
    r.expect(f"begin_{name}")
    facts = tuple(r.fact() for _ in range(r.int()))
    r.expect(f"end_{name}")
    return facts


def _effect(r: _Lines) -> Effect:
    words = r.ints()
    n = words[0] if words else -1
    if n < 0 or len(words) != 2 * n + 4:
        raise r.error("malformed effect")
    conds = tuple((words[1 + 2 * i], words[2 + 2 * i]) for i in range(n))
    return Effect(conds, words[-3], words[-2], words[-1])


def _operator(r: _Lines) -> Operator:
    r.expect("begin_operator")
    name = r.next()
    prevail = tuple(r.fact() for _ in range(r.int()))
    effects = tuple(_effect(r) for _ in range(r.int()))
    cost = r.int()
    r.expect("end_operator")
    return Operator(name, prevail, effects, cost)


def _axiom(r: _Lines) -> Axiom:
    r.expect("begin_rule")
    conds = tuple(r.fact() for _ in range(r.int()))
    var, pre, post = r.ints(3)
    r.expect("end_rule")
    return Axiom(conds, var, pre, post)


def _single(r: _Lines, name: str) -> int:
    r.expect(f"begin_{name}")
    value = r.int()
    r.expect(f"end_{name}")
    return value


def _state(r: _Lines, n: int) -> tuple[int, ...]:
    r.expect("begin_state")
    values = tuple(r.int() for _ in range(n))
    r.expect("end_state")
    return values


def parse_sas(text: str) -> SasTask:
    """The task in ``text`` (FD's translator output); PlannerError when it is not one."""
    r = _Lines(text)
    if _single(r, "version") != _VERSION:
        raise PlannerError(f"SAS task: not version {_VERSION}")
    metric = _single(r, "metric")
    variables = tuple(_variable(r) for _ in range(r.int()))
    mutexes = tuple(_fact_block(r, "mutex_group") for _ in range(r.int()))
    init, goal = _state(r, len(variables)), _fact_block(r, "goal")
    operators = tuple(_operator(r) for _ in range(r.int()))
    axioms = tuple(_axiom(r) for _ in range(r.int()))
    if r.lines[r.i:] not in ([], [""]):
        raise r.error("text after the last axiom")
    return SasTask(bool(metric), variables, mutexes, init, goal, operators, axioms)


def _facts(facts: Sequence[Fact]) -> Iterator[str]:
    yield str(len(facts))
    yield from (f"{var} {val}" for var, val in facts)


def _operator_lines(op: Operator) -> Iterator[str]:
    yield "begin_operator"
    yield op.name
    yield from _facts(op.prevail)
    yield str(len(op.effects))
    for e in op.effects:
        yield " ".join(map(str, (len(e.conditions), *(x for c in e.conditions for x in c), e.var, e.pre, e.post)))
    yield str(op.cost)
    yield "end_operator"


def _lines(task: SasTask) -> Iterator[str]:
    yield from ("begin_version", str(_VERSION), "end_version", "begin_metric", str(int(task.metric)), "end_metric")
    yield str(len(task.variables))
    for v in task.variables:
        yield from ("begin_variable", v.name, str(v.axiom_layer), str(len(v.values)), *v.values, "end_variable")
    yield str(len(task.mutexes))
    for group in task.mutexes:
        yield from ("begin_mutex_group", *_facts(group), "end_mutex_group")
    yield from ("begin_state", *map(str, task.init), "end_state", "begin_goal", *_facts(task.goal), "end_goal")
    yield str(len(task.operators))
    for op in task.operators:
        yield from _operator_lines(op)
    yield str(len(task.axioms))
    for ax in task.axioms:
        yield from ("begin_rule", *_facts(ax.conditions), f"{ax.var} {ax.pre} {ax.post}", "end_rule")


def write_sas(task: SasTask) -> str:
    """The text FD's translator would write for ``task``."""
    return "\n".join(_lines(task)) + "\n"


@dataclass(frozen=True)
class LeftOut:
    """A task edited by ``leave_out``, and the helper steps its plans start with."""

    task: SasTask
    helpers: frozenset[GroundAction]  # the helper operators, as plan steps
    steps: int  # helper steps in every plan (one per earlier skeleton)

    def strip(self, plan: Sequence[GroundAction]) -> tuple[GroundAction, ...]:
        """``plan`` without its helper steps; PlannerError unless it had exactly ``steps``."""
        real = tuple(step for step in plan if step not in self.helpers)
        if len(plan) - len(real) != self.steps:
            raise PlannerError(f"plan forbidding failed: {len(plan) - len(real)} helper steps, expected {self.steps}")
        return real

    def helper_cost(self) -> int:
        """What the helper steps add to a plan's cost (the search counts 1 each without a metric)."""
        return 0 if self.task.metric else self.steps


def _step_text(step: GroundAction) -> str:
    return " ".join((step.name, *step.args))


def _fresh_prefix(task: SasTask) -> str:
    taken = {op.name.split(" ", 1)[0] for op in task.operators}
    prefix = "sgplan-leave-out"
    while any(name.startswith(prefix) for name in taken):
        prefix += "_"
    return prefix


def _choices(prefix: str, sets: Sequence[Sequence[GroundAction]], phase: int, banned: dict[GroundAction, int]) -> list[Operator]:
    """Per skeleton j and action a of it: in phase j, move to phase j+1 and ban a."""
    ops = []
    for j, actions in enumerate(sets):
        for a in actions:
            effects = [Effect((), phase, j, j + 1)]
            if a in banned:
                effects.append(Effect((), banned[a], -1, 1))
            ops.append(Operator(f"{prefix}-{j} {_step_text(a)}", (), tuple(effects), 0))
    return ops


def leave_out(task: SasTask, skeletons: Sequence[Sequence[GroundAction]]) -> LeftOut:
    """``task`` restricted to the plans that leave out at least one action of every skeleton."""
    sets = [tuple(dict.fromkeys(s)) for s in skeletons]
    if not sets:
        return LeftOut(task, frozenset(), 0)
    by_name = {op.name for op in task.operators}
    prefix, n = _fresh_prefix(task), len(task.variables)
    phase = n
    # One "banned" variable per forbidden action that has operators (value 1: banned).
    banned: dict[GroundAction, int] = {}
    for a in (a for actions in sets for a in actions):
        if a not in banned and _step_text(a) in by_name:
            banned[a] = n + 1 + len(banned)
    gate = {_step_text(a): var for a, var in banned.items()}
    variables = (
        *task.variables,
        Variable(f"{prefix}-phase", -1, tuple(f"Atom {prefix}-phase({i})" for i in range(len(sets) + 1))),
        *(Variable(f"{prefix}-banned-{i}", -1, (f"NegatedAtom {prefix}-banned({i})", f"Atom {prefix}-banned({i})"))
          for i in range(len(banned))),
    )
    done: Fact = (phase, len(sets))
    operators = [replace(op, prevail=(*op.prevail, done, (gate[op.name], 0))) if op.name in gate else op
                 for op in task.operators]
    choices = _choices(prefix, sets, phase, banned)
    edited = replace(task, variables=variables, init=(*task.init, 0, *(0 for _ in banned)),
                     goal=(*task.goal, done), operators=(*operators, *choices))
    helpers = frozenset(GroundAction(*_split(op.name)) for op in choices)
    return LeftOut(edited, helpers, len(sets))


def _split(name: str) -> tuple[str, tuple[str, ...]]:
    words = name.split(" ")
    return words[0], tuple(words[1:])
