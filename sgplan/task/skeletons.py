"""Skeleton enumeration by plan forbidding, on PDDL text or on the translated SAS task.

With ``distinct="actions"`` and the worker's own search, ``iter_skeletons`` translates a task
once and forbids the earlier skeletons' action sets on the SAS task (``sgplan.task.sas``), so a
further skeleton costs a search, not a translation. The PDDL compilation below serves the other
cases (``distinct="plans"``, a driver given with ``--planner``) and states the same meaning.

After Katz, Sohrabi, Udrea, Winterer ("A novel iterative approach to top-k planning"): the task is
reshaped so that each forbidden plan π = a_1 … a_n is tracked by a marker ``(fstep_k fs_i)``
meaning "the actions so far are exactly a_1 … a_i". ``(fstep_k fs_0)`` holds initially; every
action deletes the marker, and executing a_i while ``(fstep_k fs_{i-1})`` holds adds
``(fstep_k fs_i)`` (add wins over delete); so an action after a_n drops it too and a longer plan
with π as prefix is new. The goal adds ``(not (fstep_k fs_n))``: exactly the action sequence π is
excluded, every other plan of the original task stays a plan, with the same cost.

With ``distinct="actions"`` a plan is forbidden together with every plan that uses all of its
actions: in any order, or with more actions (such as a detour loop) in between. Executing the j-th
distinct action of π adds ``(fused_k fs_j)``, and the goal adds ``(not (and (fused_k fs_1) …))``
(a disjunctive goal, which Fast Downward turns into axioms), so every later skeleton leaves out at
least one action of every earlier one.

One unary marker predicate per plan over step constants ``fs_0 … fs_N`` (not one nullary fact per
step): with nullary facts FD's invariant synthesis explored subsets of the step facts and took
seconds per forbidden plan. Parameters that could take a step constant (type ``object`` or
untyped) get a ``(not (fstep-is-index ?x))`` precondition, so no new ground action appears.

Fast Downward rejects constants in the domain that only the problem declares, so the objects a
forbidden plan names are moved from the problem's ``:objects`` to the domain's ``:constants``
(same type). The pair stays a valid PDDL task that unified_planning also reads.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace

from sgplan.errors import InputError, PlannerError
from sgplan.task.fd import (
    GroundAction,
    PlannerConfig,
    PlannerResult,
    PlannerStatus,
    run_fast_downward,
    run_search,
)
from sgplan.task.runner import TaskPlanner
from sgplan.task.sas import SasTask, leave_out, leave_out_argv, parse_sas, write_sas
from sgplan.task.sexpr import SExpr, dumps, is_list, parse, typed_list, untyped_list

_REQUIREMENTS = (":conditional-effects", ":negative-preconditions", ":equality")
#: How later skeletons must differ from earlier ones (see the module docstring).
DISTINCT = ("plans", "actions")


def _sections(tree: tuple[SExpr, ...], kind: str, source: str) -> tuple[str, list[SExpr]]:
    """Check ``(define (kind name) ...)`` and return (name, sections)."""
    if not (is_list(tree, "define") and len(tree) >= 2 and is_list(tree[1], kind)):
        raise InputError(f"{source}: not a PDDL {kind} (expected '(define ({kind} NAME) ...')")
    head = tree[1]
    assert isinstance(head, tuple)
    if len(head) != 2 or not isinstance(head[1], str):
        raise InputError(f"{source}: malformed ({kind} NAME) header")
    return head[1], list(tree[2:])


def _find(sections: list[SExpr], key: str) -> int | None:
    for i, s in enumerate(sections):
        if is_list(s, key):
            return i
    return None


def _action_fields(action: tuple[SExpr, ...], source: str) -> tuple[str, dict[str, SExpr]]:
    """``(:action NAME :k v ...)`` → (NAME, {":k": v}) with keys lower-cased, order kept."""
    if len(action) < 2 or not isinstance(action[1], str) or len(action) % 2:
        raise InputError(f"{source}: malformed action {dumps(action)[:60]}")
    fields: dict[str, SExpr] = {}
    for key, value in zip(action[2::2], action[3::2]):
        if not isinstance(key, str) or not key.startswith(":"):
            raise InputError(f"{source}: action {action[1]}: expected a :keyword, got {dumps(key)}")
        fields[key.lower()] = value
    return action[1], fields


def _fresh_prefix(taken: set[str], prefix: str) -> str:
    """``prefix`` (plus underscores) such that no name in ``taken`` starts with it."""
    while any(name.startswith(prefix) for name in taken):
        prefix += "_"
    return prefix


def _conj(items: Sequence[SExpr]) -> SExpr:
    return items[0] if len(items) == 1 else ("and", *items)


Params = tuple[tuple[str, "SExpr | None"], ...]


@dataclass(frozen=True)
class _Task:
    """A PDDL domain and problem parsed once, with what plan checking and forbidding need."""

    dom_name: str
    dom: tuple[SExpr, ...]
    prob_name: str
    prob: tuple[SExpr, ...]
    schemas: dict[str, Params]  # lower-case action name -> typed parameters
    objects: tuple[tuple[str, SExpr | None], ...]  # the problem's objects
    constants: tuple[tuple[str, SExpr | None], ...]  # the domain's constants
    spelling: dict[str, str]  # lower-case object or constant -> its spelling
    parents: dict[str, str]  # lower-case type -> its parent type
    types: dict[str, SExpr | None]  # lower-case object or constant -> its declared type

    @property
    def const_names(self) -> set[str]:
        return {n.lower() for n, _ in self.constants}


def _parse_task(domain_pddl: str, problem_pddl: str) -> _Task:
    dom_name, dom = _sections(parse(domain_pddl, "domain"), "domain", "domain")
    prob_name, prob = _sections(parse(problem_pddl, "problem"), "problem", "problem")
    schemas: dict[str, Params] = {}
    for s in dom:
        if is_list(s, ":action"):
            assert isinstance(s, tuple)
            name, fields = _action_fields(s, "domain")
            params = fields.get(":parameters", ())
            if not isinstance(params, tuple):
                raise InputError(f"domain: action {name}: :parameters is not a list")
            schemas[name.lower()] = tuple(typed_list(params))
    obj_i, const_i = _find(prob, ":objects"), _find(dom, ":constants")
    objects = typed_list(prob[obj_i][1:]) if obj_i is not None else []  # type: ignore[index]
    constants = typed_list(dom[const_i][1:]) if const_i is not None else []  # type: ignore[index]
    spelling = {n.lower(): n for n, _ in objects}
    spelling.update({n.lower(): n for n, _ in constants})
    types_i = _find(dom, ":types")
    parents = {}
    if types_i is not None:
        parents = {n.lower(): t.lower() for n, t in typed_list(dom[types_i][1:]) if isinstance(t, str)}  # type: ignore[index]
    types = {n.lower(): t for n, t in (*objects, *constants)}
    return _Task(dom_name, tuple(dom), prob_name, tuple(prob), schemas, tuple(objects), tuple(constants), spelling, parents, types)


def _fits(task: _Task, kind: SExpr | None, wanted: SExpr | None) -> bool:
    """Whether an object of type ``kind`` can fill a parameter of type ``wanted``."""
    if wanted is None or _takes_object(wanted):
        return True
    if is_list(wanted, "either"):
        return any(_fits(task, kind, w) for w in wanted[1:])  # type: ignore[index]
    seen = set()
    t = kind.lower() if isinstance(kind, str) else None
    while t is not None and t not in seen:
        if t == str(wanted).lower():
            return True
        seen.add(t)
        t = task.parents.get(t)
    return False


def _objects_only(problem_pddl: str) -> str:
    """The problem reduced to its ``(:objects ...)`` section: all that checking a plan needs from
    it, and a small part of a direct-encoding problem (whose facts run to megabytes)."""
    m = re.search(r"\(\s*:objects\b", problem_pddl, flags=re.IGNORECASE)
    if m is None or ";" in problem_pddl[: m.start()]:  # a comment could hide a parenthesis
        return problem_pddl
    depth = 0
    for i in range(m.start(), len(problem_pddl)):
        c = problem_pddl[i]
        if c == ";":
            return problem_pddl
        depth += (c == "(") - (c == ")")
        if depth == 0:
            return f"(define (problem objects) {problem_pddl[m.start():i + 1]})"
    return problem_pddl


def plan_violation(task: _Task, plan: Sequence[GroundAction]) -> str | None:
    """Why ``plan`` cannot be a plan of ``task`` (an unknown action or object, a wrong number of
    arguments), or None when every step names a schema and objects the task has."""
    for i, step in enumerate(plan, start=1):
        params = task.schemas.get(step.name.lower())
        if params is None:
            return f"step {i} {step}: no action schema {step.name!r}"
        if len(params) != len(step.args):
            return f"step {i} {step}: {len(step.args)} arguments, {step.name} takes {len(params)}"
        for a, (param, wanted) in zip(step.args, params):
            if a.lower() not in task.spelling:
                return f"step {i} {step}: no object {a!r}"
            if not _fits(task, task.types.get(a.lower()), wanted):
                return f"step {i} {step}: {a} cannot be the {param} of {step.name}"
    return None


@dataclass(frozen=True)
class _Names:
    """Fresh names for the compilation's predicates, step constants and step type."""

    prefix: str
    index_pred: str
    steps: tuple[str, ...]
    step_type: str | None

    def fact(self, k: int, i: int, kind: str = "") -> tuple[str, str]:
        return (f"{self.prefix}{kind}_{k}", self.steps[i])


def _names(task: _Task, length: int) -> _Names:
    dom = list(task.dom)
    pred_i = _find(dom, ":predicates")
    taken: set[str] = set()
    if pred_i is not None:
        taken = {p[0].lower() for p in dom[pred_i][1:] if is_list(p) and isinstance(p[0], str)}  # type: ignore[index]
    prefix = _fresh_prefix(taken | {"fused"}, "fstep")
    step_prefix = _fresh_prefix(set(task.spelling), "fs")
    types_i, req_i = _find(dom, ":types"), _find(dom, ":requirements")
    reqs = {r.lower() for r in dom[req_i][1:] if isinstance(r, str)} if req_i is not None else set()  # type: ignore[index]
    type_names: set[str] = set()
    if types_i is not None:
        for name, parent in typed_list(dom[types_i][1:]):  # type: ignore[index]
            type_names.add(name.lower())
            if isinstance(parent, str):
                type_names.add(parent.lower())
    typed = types_i is not None or ":typing" in reqs
    step_type = _fresh_prefix(type_names, "fstep-index") if typed else None
    steps = tuple(f"{step_prefix}_{i}" for i in range(length + 1))
    return _Names(prefix, f"{prefix}-is-index", steps, step_type)


def _step_match(task: _Task, step: GroundAction, moved: set[str]) -> list[SExpr]:
    """``(= ?param obj)`` conditions that hold exactly when an action instance is ``step``."""
    params = tuple(name for name, _ in task.schemas[step.name.lower()])
    args = []
    for a in step.args:
        if a.lower() not in task.const_names:
            moved.add(a.lower())
        args.append(task.spelling[a.lower()])
    return [("=", p, a) for p, a in zip(params, args)]


def _sequence_markers(task: _Task, names: _Names, k: int, plan: Sequence[GroundAction], extra: dict[str, list[SExpr]], moved: set[str]) -> tuple[list[SExpr], SExpr]:
    """Effects tracking "the actions so far are exactly plan[:i]"; returns (init facts, goal part)."""
    for i, step in enumerate(plan, start=1):
        # Conditions read the state before the action: the marker moves on from step i-1.
        cond = _conj([names.fact(k, i - 1), *_step_match(task, step, moved)])
        extra[step.name.lower()].append(("when", cond, names.fact(k, i)))
    # Every action drops the marker (the advance above re-adds the next one: in FD, VAL and
    # unified_planning an atom both added and deleted ends up true). Unconditional deletes are
    # cheap for the translator, unlike one conditional "mismatch" effect per argument.
    for effects in extra.values():
        effects.extend(("not", names.fact(k, i)) for i in range(len(plan) + 1))
    return [names.fact(k, 0)], ("not", names.fact(k, len(plan)))


def _set_markers(task: _Task, names: _Names, k: int, plan: Sequence[GroundAction], extra: dict[str, list[SExpr]], moved: set[str]) -> tuple[list[SExpr], SExpr]:
    """Effects recording which of plan's distinct actions were used; the goal wants one unused."""
    distinct = list(dict.fromkeys(plan))
    for j, step in enumerate(distinct, start=1):
        cond = _conj(_step_match(task, step, moved))
        extra[step.name.lower()].append(("when", cond, names.fact(k, j, "-used")))
    return [], ("not", ("and", *(names.fact(k, j, "-used") for j in range(1, len(distinct) + 1))))


def _with_requirements(dom: list[SExpr], typed: bool, needed: Sequence[str]) -> int:
    req_i = _find(dom, ":requirements")
    if req_i is None:
        dom.insert(0, (":requirements", ":strips", *((":typing",) if typed else ())))
        req_i = 0
    reqs = {r.lower() for r in dom[req_i][1:] if isinstance(r, str)}  # type: ignore[index]
    dom[req_i] = (*dom[req_i], *(r for r in needed if r not in reqs))  # type: ignore[misc]
    return req_i


def _declare(task: _Task, dom: list[SExpr], prob: list[SExpr], names: _Names, moved: set[str], preds: list[str]) -> None:
    """Requirements, the step type, constants (moved objects and steps) and marker predicates."""
    needed = list(_REQUIREMENTS) + ([":disjunctive-preconditions"] if any("-used" in p for p in preds) else [])
    req_i = _with_requirements(dom, names.step_type is not None, needed)
    if _find(prob, ":requirements") is not None:  # a problem that states requirements states these too
        _with_requirements(prob, names.step_type is not None, needed)
    if names.step_type is not None:
        types_i = _find(dom, ":types")
        if types_i is None:
            types_i = req_i + 1
            dom.insert(types_i, (":types",))
        dom[types_i] = (*dom[types_i], names.step_type)  # type: ignore[misc]
    new_consts = [(n, t) for n, t in task.objects if n.lower() in moved]
    new_consts += [(name, names.step_type) for name in names.steps]
    const_i = _find(dom, ":constants")
    if const_i is None:
        types_i = _find(dom, ":types")
        const_i = (types_i if types_i is not None else req_i) + 1
        dom.insert(const_i, (":constants",))
    dom[const_i] = (":constants", *untyped_list([*task.constants, *new_consts]))
    obj_i = _find(prob, ":objects")
    if obj_i is not None:
        prob[obj_i] = (":objects", *untyped_list([(n, t) for n, t in task.objects if n.lower() not in moved]))
    var: tuple[SExpr, ...] = ("?i", "-", names.step_type) if names.step_type is not None else ("?i",)
    new_preds = [(p, *var) for p in preds] + [(names.index_pred, *var)]
    pred_i = _find(dom, ":predicates")
    if pred_i is None:
        pred_i = _find(dom, ":constants")
        assert pred_i is not None
        pred_i += 1
        dom.insert(pred_i, (":predicates",))
    dom[pred_i] = (*dom[pred_i], *new_preds)  # type: ignore[misc]


def _takes_object(t: SExpr | None) -> bool:
    if t is None or (isinstance(t, str) and t.lower() == "object"):
        return True
    return is_list(t, "either") and any(isinstance(x, str) and x.lower() == "object" for x in t[1:])  # type: ignore[index]


def _extended(value: SExpr | None, added: Sequence[SExpr]) -> SExpr:
    """``value`` (an effect or precondition, maybe absent) conjoined with ``added``."""
    if value is None or value == ():
        return _conj(added) if added else ()
    if not added:
        return value
    if is_list(value, "and"):
        return (*value, *added)  # type: ignore[misc]
    return ("and", value, *added)


def _rewrite_actions(task: _Task, dom: list[SExpr], names: _Names, extra: dict[str, list[SExpr]]) -> None:
    for j, s in enumerate(dom):
        if not is_list(s, ":action"):
            continue
        assert isinstance(s, tuple)
        name, fields = _action_fields(s, "domain")
        fields[":effect"] = _extended(fields.get(":effect"), extra[name.lower()]) or ("and",)
        # A parameter of type object (or untyped) could now take a step constant: forbid it, so
        # the compiled task has no action the original did not have.
        guards: list[SExpr] = [("not", (names.index_pred, p)) for p, t in task.schemas[name.lower()] if _takes_object(t)]
        if guards:
            fields[":precondition"] = _extended(fields.get(":precondition"), guards)
        flat: list[SExpr] = [":action", name]
        if ":parameters" not in fields:
            flat.extend((":parameters", ()))
        for key, value in fields.items():
            flat.extend((key, value))
        dom[j] = tuple(flat)


def _check_forbidden(task: _Task, plans: Sequence[Sequence[GroundAction]]) -> None:
    for k, plan in enumerate(plans):
        why = plan_violation(task, plan)
        if why is not None:
            raise InputError(f"forbidden plan {k} {why}")


def _forbid(task: _Task, plans: Sequence[Sequence[GroundAction]], distinct: str) -> tuple[str, str]:
    _check_forbidden(task, plans)
    dom, prob = list(task.dom), list(task.prob)
    names = _names(task, max(len(dict.fromkeys(p)) if distinct == "actions" else len(p) for p in plans))
    markers = _sequence_markers if distinct == "plans" else _set_markers
    kind = "" if distinct == "plans" else "-used"
    moved: set[str] = set()  # lower-cased problem objects that become domain constants
    extra: dict[str, list[SExpr]] = {name: [] for name in task.schemas}
    init: list[SExpr] = []
    goals: list[SExpr] = []
    for k, plan in enumerate(plans):
        facts, goal = markers(task, names, k, plan, extra, moved)
        init += facts
        goals.append(goal)
    _declare(task, dom, prob, names, moved, [f"{names.prefix}{kind}_{k}" for k in range(len(plans))])
    _rewrite_actions(task, dom, names, extra)
    init_i, goal_i = _find(prob, ":init"), _find(prob, ":goal")
    if init_i is None or goal_i is None:
        raise InputError("problem: needs :init and :goal sections")
    prob[init_i] = (*prob[init_i], *init, *((names.index_pred, name) for name in names.steps))  # type: ignore[misc]
    goal_sec = prob[goal_i]
    assert isinstance(goal_sec, tuple)
    if len(goal_sec) != 2:
        raise InputError("problem: (:goal ...) must hold one formula")
    goal = goal_sec[1]
    parts = list(goal[1:]) if is_list(goal, "and") else ([goal] if goal != () else [])  # type: ignore[index]
    prob[goal_i] = (":goal", ("and", *parts, *goals))
    new_dom = ("define", ("domain", task.dom_name), *dom)
    new_prob = ("define", ("problem", task.prob_name), *prob)
    return dumps(new_dom) + "\n", dumps(new_prob) + "\n"


def forbid_plans(
    domain_pddl: str, problem_pddl: str, plans: Sequence[Sequence[GroundAction]], distinct: str = "plans"
) -> tuple[str, str]:
    """Return (domain, problem) PDDL whose plans are the original plans minus ``plans`` (with
    ``distinct="actions"``: minus every plan that uses all actions of one of ``plans``).

    InputError when a plan step names an action schema or object the task does not have.
    """
    if distinct not in DISTINCT:
        raise InputError(f"distinct must be one of {', '.join(DISTINCT)}, got {distinct!r}")
    if not plans:
        return domain_pddl, problem_pddl
    return _forbid(_parse_task(domain_pddl, problem_pddl), plans, distinct)


Budget = Callable[[], float]


def _capped(config: PlannerConfig, budget: Budget | None) -> PlannerConfig | None:
    """``config`` with its limits capped by what is left of ``budget``; None when nothing is."""
    if budget is None:
        return config
    left = budget()
    if left <= 0:
        return None
    # CPU as the driver counts it, and the wall clock: the overall limit holds either way.
    wall = left if config.wall_limit is None else min(config.wall_limit, left)
    return replace(config, time_limit=min(config.time_limit, left), wall_limit=wall)


_NO_TIME = PlannerResult(PlannerStatus.TIMEOUT, None, None, 0.0, (), None, "no time left for another planner call")


def _checked(task: _Task, result: PlannerResult) -> PlannerResult:
    """A plan the task cannot have (an unknown action or object, a missing argument) is an error
    result, not a skeleton."""
    if result.status is PlannerStatus.SOLVED:
        assert result.plan is not None
        why = plan_violation(task, result.plan)
        if why is not None:
            return replace(result, status=PlannerStatus.ERROR, plan=None, message=f"Fast Downward returned a plan the task cannot have: {why}")
    return result


def _call(task: _Task, domain: str, problem: str, config: PlannerConfig, planner: TaskPlanner, budget: Budget | None,
          keep_sas: bool = False) -> PlannerResult:
    """One planner call on PDDL within what is left of ``budget``."""
    capped = _capped(config, budget)
    if capped is None:
        return _NO_TIME
    return _checked(task, run_fast_downward(domain, problem, capped, planner, keep_sas=keep_sas))


def _call_sas(task: _Task, base: SasTask, found: Sequence[tuple[GroundAction, ...]], config: PlannerConfig,
              planner: TaskPlanner, budget: Budget | None, start: float) -> PlannerResult:
    """One search on the translated task ``base`` with ``found``'s action sets left out; the plan
    comes back without the helper steps, and its cost without theirs. ``start``: when the call's
    preparation began (its wall time counts from there)."""
    capped = _capped(config, budget)
    if capped is None:
        return _NO_TIME
    left = leave_out(base, found)
    text = write_sas(left.task)
    edit = time.monotonic() - start
    result = run_search(text, leave_out_argv(found), capped, planner)
    result = replace(result, wall_time=result.wall_time + edit)
    if result.status is not PlannerStatus.SOLVED:
        return result
    assert result.plan is not None
    plan = left.strip(result.plan)
    cost = None if result.cost is None else result.cost - left.helper_cost()
    message = f"plan of {len(plan)} steps" + (f", cost {cost:g}" if cost is not None else "")
    return _checked(task, replace(result, plan=plan, cost=cost, message=message))


def _repeats(plan: tuple[GroundAction, ...], found: Sequence[tuple[GroundAction, ...]], distinct: str) -> str | None:
    """How ``plan`` fails to differ from an earlier skeleton, or None (checked on the plans
    themselves, whatever the compilation that should have excluded them)."""
    used = set(plan)
    for j, earlier in enumerate(found):
        if plan == earlier:
            return f"plan {j} returned again"
        if distinct == "actions" and set(earlier) <= used:
            return f"the plan uses every action of plan {j}"
    return None


def iter_skeletons(
    domain_pddl: str,
    problem_pddl: str,
    config: PlannerConfig = PlannerConfig(),
    max_skeletons: int = 10,
    *,
    planner: TaskPlanner | None = None,
    budget: Budget | None = None,
    distinct: str = "plans",
    on_sas: bool = True,
) -> Iterator[PlannerResult]:
    """Yield planner results lazily, each plan different from all earlier ones.

    Each ``next()`` is one planner call on the task with all earlier plans forbidden (``distinct``:
    see ``forbid_plans``), with ``config.time_limit`` capped by ``budget()`` (seconds left overall).
    With ``distinct="actions"``, the worker's search (no driver) and ``on_sas``, the task is
    translated once and later calls search the translation with the plans forbidden on it
    (``sgplan.task.sas.leave_out``); otherwise every call translates the forbidding PDDL.
    Yields up to ``max_skeletons`` SOLVED results; a result of any other status (unsolvable: no
    further skeleton exists; timeout; error) is yielded last and ends the iteration.
    """
    if distinct not in DISTINCT:
        raise InputError(f"distinct must be one of {', '.join(DISTINCT)}, got {distinct!r}")
    if planner is None:
        with TaskPlanner() as own:
            yield from iter_skeletons(domain_pddl, problem_pddl, config, max_skeletons, planner=own, budget=budget,
                                      distinct=distinct, on_sas=on_sas)
        return
    calls = _Calls(domain_pddl, problem_pddl, config, planner, budget, distinct,
                   on_sas and distinct == "actions" and config.driver is None and max_skeletons > 1)
    found: list[tuple[GroundAction, ...]] = []
    while len(found) < max_skeletons:
        result = calls.next(found)
        if result.status is PlannerStatus.SOLVED:
            assert result.plan is not None
            why = _repeats(result.plan, found, distinct)
            if why is not None:  # the compilation must exclude it: a bug, not bad input
                raise PlannerError(f"plan forbidding failed: {why}")
            found.append(result.plan)
        yield result
        if result.status is not PlannerStatus.SOLVED:
            return


class _Calls:
    """The planner calls of one enumeration: the first on the PDDL task; each later one on the
    first call's translation with the earlier skeletons left out (``on_sas``), else on PDDL with
    them compiled in."""

    def __init__(self, domain: str, problem: str, config: PlannerConfig, planner: TaskPlanner, budget: Budget | None,
                 distinct: str, on_sas: bool) -> None:
        self.domain, self.problem, self.distinct, self.on_sas = domain, problem, distinct, on_sas
        self.config, self.planner, self.budget = config, planner, budget
        self.checker = _parse_task(domain, _objects_only(problem))  # checks every plan
        self.task: _Task | None = None  # the whole task, parsed once there is a plan to forbid in PDDL
        self.sas: str | None = None  # the first call's translation
        self.base: SasTask | None = None  # ... parsed once there is a plan to forbid on it

    def next(self, found: Sequence[tuple[GroundAction, ...]]) -> PlannerResult:
        if found and self.sas is not None:
            start = time.monotonic()  # parsing once and editing count as the call's time
            self.base = self.base if self.base is not None else parse_sas(self.sas)
            return _call_sas(self.checker, self.base, found, self.config, self.planner, self.budget, start)
        if found and self.task is None:
            self.task = _parse_task(self.domain, self.problem)
        domain, problem = _forbid(self.task, found, self.distinct) if self.task is not None else (self.domain, self.problem)
        keep = self.on_sas and not found
        result = _call(self.checker, domain, problem, self.config, self.planner, self.budget, keep_sas=keep)
        if keep:
            self.sas = result.sas
        return replace(result, sas=None)


def enumerate_skeletons(
    domain_pddl: str, problem_pddl: str, k: int, config: PlannerConfig = PlannerConfig(), *, distinct: str = "plans"
) -> list[tuple[GroundAction, ...]]:
    """Up to ``k`` distinct plans, fewer when the task has no more (or time/memory ran out).

    PlannerError when the planner fails (error, unsupported feature) instead of answering.
    """
    plans: list[tuple[GroundAction, ...]] = []
    for r in iter_skeletons(domain_pddl, problem_pddl, config, max_skeletons=k, distinct=distinct):
        if r.status is PlannerStatus.SOLVED and r.plan is not None:
            plans.append(r.plan)
        elif r.status in (PlannerStatus.ERROR, PlannerStatus.UNSUPPORTED):
            raise PlannerError(r.message)
    return plans
