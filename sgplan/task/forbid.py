"""Plan forbidding compiled into PDDL text: the task whose plans are those of the original task
that differ from given earlier plans. ``sgplan.task.skeletons`` uses it for ``distinct="plans"``
and for a driver given with ``--planner``; otherwise it forbids on the SAS task
(``sgplan.task.sas``) with the same meaning.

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

from collections.abc import Sequence
from dataclasses import dataclass

from sgplan.errors import InputError
from sgplan.task.fd import GroundAction
from sgplan.task.model import PddlTask, action_fields, conj, find_section, fresh_prefix, parse_task, plan_violation, takes_object
from sgplan.task.sexpr import SExpr, dumps, is_list, typed_list, untyped_list

_REQUIREMENTS = (":conditional-effects", ":negative-preconditions", ":equality")
#: How later skeletons must differ from earlier ones (see the module docstring).
DISTINCT = ("plans", "actions")


@dataclass(frozen=True)
class _Names:
    """Fresh names for the compilation's predicates, step constants and step type."""

    prefix: str
    index_pred: str
    steps: tuple[str, ...]
    step_type: str | None

    def fact(self, k: int, i: int, kind: str = "") -> tuple[str, str]:
        return (f"{self.prefix}{kind}_{k}", self.steps[i])


def _names(task: PddlTask, length: int) -> _Names:
    dom = list(task.dom)
    pred_i = find_section(dom, ":predicates")
    taken: set[str] = set()
    if pred_i is not None:
        taken = {p[0].lower() for p in dom[pred_i][1:] if is_list(p) and isinstance(p[0], str)}  # type: ignore[index]
    prefix = fresh_prefix(taken | {"fused"}, "fstep")
    step_prefix = fresh_prefix(set(task.spelling), "fs")
    types_i, req_i = find_section(dom, ":types"), find_section(dom, ":requirements")
    reqs = {r.lower() for r in dom[req_i][1:] if isinstance(r, str)} if req_i is not None else set()  # type: ignore[index]
    type_names: set[str] = set()
    if types_i is not None:
        for name, parent in typed_list(dom[types_i][1:]):  # type: ignore[index]
            type_names.add(name.lower())
            if isinstance(parent, str):
                type_names.add(parent.lower())
    typed = types_i is not None or ":typing" in reqs
    step_type = fresh_prefix(type_names, "fstep-index") if typed else None
    steps = tuple(f"{step_prefix}_{i}" for i in range(length + 1))
    return _Names(prefix, f"{prefix}-is-index", steps, step_type)


def _step_match(task: PddlTask, step: GroundAction, moved: set[str]) -> list[SExpr]:
    """``(= ?param obj)`` conditions that hold exactly when an action instance is ``step``."""
    params = tuple(name for name, _ in task.schemas[step.name.lower()])
    args = []
    for a in step.args:
        if a.lower() not in task.const_names:
            moved.add(a.lower())
        args.append(task.spelling[a.lower()])
    return [("=", p, a) for p, a in zip(params, args)]


def _sequence_markers(task: PddlTask, names: _Names, k: int, plan: Sequence[GroundAction], extra: dict[str, list[SExpr]], moved: set[str]) -> tuple[list[SExpr], SExpr]:
    """Effects tracking "the actions so far are exactly plan[:i]"; returns (init facts, goal part)."""
    for i, step in enumerate(plan, start=1):
        # Conditions read the state before the action: the marker moves on from step i-1.
        cond = conj([names.fact(k, i - 1), *_step_match(task, step, moved)])
        extra[step.name.lower()].append(("when", cond, names.fact(k, i)))
    # Every action drops the marker (the advance above re-adds the next one: in FD, VAL and
    # unified_planning an atom both added and deleted ends up true). Unconditional deletes are
    # cheap for the translator, unlike one conditional "mismatch" effect per argument.
    for effects in extra.values():
        effects.extend(("not", names.fact(k, i)) for i in range(len(plan) + 1))
    return [names.fact(k, 0)], ("not", names.fact(k, len(plan)))


def _set_markers(task: PddlTask, names: _Names, k: int, plan: Sequence[GroundAction], extra: dict[str, list[SExpr]], moved: set[str]) -> tuple[list[SExpr], SExpr]:
    """Effects recording which of plan's distinct actions were used; the goal wants one unused."""
    distinct = list(dict.fromkeys(plan))
    for j, step in enumerate(distinct, start=1):
        cond = conj(_step_match(task, step, moved))
        extra[step.name.lower()].append(("when", cond, names.fact(k, j, "-used")))
    return [], ("not", ("and", *(names.fact(k, j, "-used") for j in range(1, len(distinct) + 1))))


def _with_requirements(dom: list[SExpr], typed: bool, needed: Sequence[str]) -> int:
    req_i = find_section(dom, ":requirements")
    if req_i is None:
        dom.insert(0, (":requirements", ":strips", *((":typing",) if typed else ())))
        req_i = 0
    reqs = {r.lower() for r in dom[req_i][1:] if isinstance(r, str)}  # type: ignore[index]
    dom[req_i] = (*dom[req_i], *(r for r in needed if r not in reqs))  # type: ignore[misc]
    return req_i


def _declare(task: PddlTask, dom: list[SExpr], prob: list[SExpr], names: _Names, moved: set[str], preds: list[str]) -> None:
    """Requirements, the step type, constants (moved objects and steps) and marker predicates."""
    needed = list(_REQUIREMENTS) + ([":disjunctive-preconditions"] if any("-used" in p for p in preds) else [])
    req_i = _with_requirements(dom, names.step_type is not None, needed)
    if find_section(prob, ":requirements") is not None:  # a problem that states requirements states these too
        _with_requirements(prob, names.step_type is not None, needed)
    if names.step_type is not None:
        types_i = find_section(dom, ":types")
        if types_i is None:
            types_i = req_i + 1
            dom.insert(types_i, (":types",))
        dom[types_i] = (*dom[types_i], names.step_type)  # type: ignore[misc]
    new_consts = [(n, t) for n, t in task.objects if n.lower() in moved]
    new_consts += [(name, names.step_type) for name in names.steps]
    const_i = find_section(dom, ":constants")
    if const_i is None:
        types_i = find_section(dom, ":types")
        const_i = (types_i if types_i is not None else req_i) + 1
        dom.insert(const_i, (":constants",))
    dom[const_i] = (":constants", *untyped_list([*task.constants, *new_consts]))
    obj_i = find_section(prob, ":objects")
    if obj_i is not None:
        prob[obj_i] = (":objects", *untyped_list([(n, t) for n, t in task.objects if n.lower() not in moved]))
    var: tuple[SExpr, ...] = ("?i", "-", names.step_type) if names.step_type is not None else ("?i",)
    new_preds = [(p, *var) for p in preds] + [(names.index_pred, *var)]
    pred_i = find_section(dom, ":predicates")
    if pred_i is None:
        pred_i = find_section(dom, ":constants")
        assert pred_i is not None
        pred_i += 1
        dom.insert(pred_i, (":predicates",))
    dom[pred_i] = (*dom[pred_i], *new_preds)  # type: ignore[misc]


def _extended(value: SExpr | None, added: Sequence[SExpr]) -> SExpr:
    """``value`` (an effect or precondition, maybe absent) conjoined with ``added``."""
    if value is None or value == ():
        return conj(added) if added else ()
    if not added:
        return value
    if is_list(value, "and"):
        return (*value, *added)  # type: ignore[misc]
    return ("and", value, *added)


def _rewrite_actions(task: PddlTask, dom: list[SExpr], names: _Names, extra: dict[str, list[SExpr]]) -> None:
    for j, s in enumerate(dom):
        if not is_list(s, ":action"):
            continue
        assert isinstance(s, tuple)
        name, fields = action_fields(s, "domain")
        fields[":effect"] = _extended(fields.get(":effect"), extra[name.lower()]) or ("and",)
        # A parameter of type object (or untyped) could now take a step constant: forbid it, so
        # the compiled task has no action the original did not have.
        guards: list[SExpr] = [("not", (names.index_pred, p)) for p, t in task.schemas[name.lower()] if takes_object(t)]
        if guards:
            fields[":precondition"] = _extended(fields.get(":precondition"), guards)
        flat: list[SExpr] = [":action", name]
        if ":parameters" not in fields:
            flat.extend((":parameters", ()))
        for key, value in fields.items():
            flat.extend((key, value))
        dom[j] = tuple(flat)


def _check_forbidden(task: PddlTask, plans: Sequence[Sequence[GroundAction]]) -> None:
    for k, plan in enumerate(plans):
        why = plan_violation(task, plan)
        if why is not None:
            raise InputError(f"forbidden plan {k} {why}")


def forbid(task: PddlTask, plans: Sequence[Sequence[GroundAction]], distinct: str) -> tuple[str, str]:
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
    init_i, goal_i = find_section(prob, ":init"), find_section(prob, ":goal")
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
    return forbid(parse_task(domain_pddl, problem_pddl), plans, distinct)
