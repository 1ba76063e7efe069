"""Skeleton enumeration by plan forbidding, done on PDDL text.

After Katz, Sohrabi, Udrea, Winterer ("A novel iterative approach to top-k planning"): the task is
reshaped so that each forbidden plan π = a_1 … a_n is tracked by a marker ``(fstep_k fs_i)``
meaning "the actions so far are exactly a_1 … a_i". ``(fstep_k fs_0)`` holds initially; every
action deletes the marker, and executing a_i while ``(fstep_k fs_{i-1})`` holds adds
``(fstep_k fs_i)`` (add wins over delete); so an action after a_n drops it too and a longer plan
with π as prefix is new. The goal adds ``(not (fstep_k fs_n))``: exactly the action sequence π is
excluded, every other plan of the original task stays a plan, with the same cost.

One unary marker predicate per plan over step constants ``fs_0 … fs_N`` (not one nullary fact per
step): with nullary facts FD's invariant synthesis explored subsets of the step facts and took
seconds per forbidden plan. Parameters that could take a step constant (type ``object`` or
untyped) get a ``(not (fstep-is-index ?x))`` precondition, so no new ground action appears.

Fast Downward rejects constants in the domain that only the problem declares, so the objects a
forbidden plan names are moved from the problem's ``:objects`` to the domain's ``:constants``
(same type). The pair stays a valid PDDL task that unified_planning also reads.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from sgplan.errors import InputError, PlannerError
from sgplan.task.fd import (
    GroundAction,
    PlannerConfig,
    PlannerResult,
    PlannerStatus,
    run_fast_downward,
)
from sgplan.task.sexpr import SExpr, dumps, is_list, parse, typed_list, untyped_list

_REQUIREMENTS = (":conditional-effects", ":negative-preconditions", ":equality")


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


def forbid_plans(
    domain_pddl: str, problem_pddl: str, plans: Sequence[Sequence[GroundAction]]
) -> tuple[str, str]:
    """Return (domain, problem) PDDL whose plans are the original plans minus ``plans``.

    InputError when a plan step names an action schema or object the task does not have.
    """
    if not plans:
        return domain_pddl, problem_pddl
    dom_tree = parse(domain_pddl, "domain")
    prob_tree = parse(problem_pddl, "problem")
    dom_name, dom = _sections(dom_tree, "domain", "domain")
    prob_name, prob = _sections(prob_tree, "problem", "problem")

    # Action schemas and their parameter names.
    schemas: dict[str, tuple[tuple[str, SExpr | None], ...]] = {}
    for s in dom:
        if is_list(s, ":action"):
            assert isinstance(s, tuple)
            name, fields = _action_fields(s, "domain")
            params = fields.get(":parameters", ())
            if not isinstance(params, tuple):
                raise InputError(f"domain: action {name}: :parameters is not a list")
            schemas[name.lower()] = tuple(typed_list(params))

    # Objects: the problem's, and the domain's constants (case-insensitive, spelling kept).
    obj_i = _find(prob, ":objects")
    objects = typed_list(prob[obj_i][1:]) if obj_i is not None else []  # type: ignore[index]
    const_i = _find(dom, ":constants")
    constants = typed_list(dom[const_i][1:]) if const_i is not None else []  # type: ignore[index]
    spelling = {n.lower(): n for n, _ in objects}
    spelling.update({n.lower(): n for n, _ in constants})
    const_names = {n.lower() for n, _ in constants}

    pred_i = _find(dom, ":predicates")
    taken = set()
    if pred_i is not None:
        taken = {p[0].lower() for p in dom[pred_i][1:] if is_list(p) and isinstance(p[0], str)}  # type: ignore[index]
    prefix = _fresh_prefix(taken, "fstep")
    index_pred = f"{prefix}-is-index"
    step_prefix = _fresh_prefix(set(spelling), "fs")
    types_i = _find(dom, ":types")
    req_i = _find(dom, ":requirements")
    reqs = {r.lower() for r in dom[req_i][1:] if isinstance(r, str)} if req_i is not None else set()  # type: ignore[index]
    typed = types_i is not None or ":typing" in reqs
    type_names: set[str] = set()
    if types_i is not None:
        for name, parent in typed_list(dom[types_i][1:]):  # type: ignore[index]
            type_names.add(name.lower())
            if isinstance(parent, str):
                type_names.add(parent.lower())
    step_type = _fresh_prefix(type_names, "fstep-index") if typed else None
    length = max(len(plan) for plan in plans)
    steps = [f"{step_prefix}_{i}" for i in range(length + 1)]

    def fact(k: int, i: int) -> tuple[str, str]:
        return (f"{prefix}_{k}", steps[i])

    moved: set[str] = set()  # lower-cased problem objects that become domain constants
    extra: dict[str, list[SExpr]] = {name: [] for name in schemas}
    for k, plan in enumerate(plans):
        for i, step in enumerate(plan, start=1):
            params = schemas.get(step.name.lower())
            if params is None:
                raise InputError(f"forbidden plan {k} step {i}: no action schema {step.name!r}")
            if len(params) != len(step.args):
                raise InputError(
                    f"forbidden plan {k} step {i}: {step} has {len(step.args)} arguments, "
                    f"{step.name} takes {len(params)}"
                )
            args = []
            params = tuple(name for name, _ in params)
            for a in step.args:
                if a.lower() not in spelling:
                    raise InputError(f"forbidden plan {k} step {i}: {step}: no object {a!r}")
                if a.lower() not in const_names:
                    moved.add(a.lower())
                args.append(spelling[a.lower()])
            eqs = [("=", p, a) for p, a in zip(params, args)]
            # Conditions read the state before the action: the marker moves on from step i-1.
            extra[step.name.lower()].append(("when", _conj([fact(k, i - 1), *eqs]), fact(k, i)))
        # Every action drops the marker (the advance above re-adds the next one: in FD, VAL and
        # unified_planning an atom both added and deleted ends up true). Unconditional deletes are
        # cheap for the translator, unlike one conditional "mismatch" effect per argument.
        for effects in extra.values():
            effects.extend(("not", fact(k, i)) for i in range(len(plan) + 1))

    # Domain: requirements, types, constants, predicates, effects.
    if req_i is None:
        base: list[SExpr] = [":strips"]
        if typed:
            base.append(":typing")
        dom.insert(0, (":requirements", *base))
    req_i = _find(dom, ":requirements")
    assert req_i is not None
    dom[req_i] = (*dom[req_i], *(r for r in _REQUIREMENTS if r not in reqs))  # type: ignore[misc]

    if step_type is not None:
        types_i = _find(dom, ":types")
        if types_i is None:
            types_i = req_i + 1
            dom.insert(types_i, (":types",))
        dom[types_i] = (*dom[types_i], step_type)  # type: ignore[misc]

    new_consts = [(n, t) for n, t in objects if n.lower() in moved]
    new_consts += [(name, step_type) for name in steps]
    const_i = _find(dom, ":constants")
    if const_i is None:
        types_i = _find(dom, ":types")
        const_i = (types_i if types_i is not None else req_i) + 1
        dom.insert(const_i, (":constants",))
    dom[const_i] = (":constants", *untyped_list([*constants, *new_consts]))
    objects = [(n, t) for n, t in objects if n.lower() not in moved]
    if obj_i is not None:
        prob[obj_i] = (":objects", *untyped_list(objects))

    var: tuple[SExpr, ...] = ("?i", "-", step_type) if step_type is not None else ("?i",)
    new_preds = [(f"{prefix}_{k}", *var) for k in range(len(plans))] + [(index_pred, *var)]
    pred_i = _find(dom, ":predicates")
    if pred_i is None:
        pred_i = _find(dom, ":constants")
        assert pred_i is not None
        pred_i += 1
        dom.insert(pred_i, (":predicates",))
    dom[pred_i] = (*dom[pred_i], *new_preds)  # type: ignore[misc]

    for j, s in enumerate(dom):
        if not is_list(s, ":action"):
            continue
        assert isinstance(s, tuple)
        name, fields = _action_fields(s, "domain")
        effect = fields.get(":effect")
        added = extra[name.lower()]
        if effect is None or effect == ():
            merged: SExpr = ("and", *added)
        elif is_list(effect, "and"):
            merged = (*effect, *added)  # type: ignore[misc]
        else:
            merged = ("and", effect, *added)
        fields[":effect"] = merged
        # A parameter of type object (or untyped) could now take a step constant: forbid it, so
        # the compiled task has no action the original did not have.
        guards: list[SExpr] = [
            ("not", (index_pred, p))
            for p, t in schemas[name.lower()]
            if t is None or (isinstance(t, str) and t.lower() == "object")
            or (is_list(t, "either") and any(isinstance(x, str) and x.lower() == "object" for x in t[1:]))  # type: ignore[union-attr]
        ]
        if guards:
            pre = fields.get(":precondition")
            if pre is None or pre == ():
                fields[":precondition"] = _conj(guards)
            elif is_list(pre, "and"):
                fields[":precondition"] = (*pre, *guards)  # type: ignore[misc]
            else:
                fields[":precondition"] = ("and", pre, *guards)
        flat: list[SExpr] = [":action", name]
        if ":parameters" not in fields:
            flat.extend((":parameters", ()))
        for key, value in fields.items():
            flat.extend((key, value))
        dom[j] = tuple(flat)

    # Problem: initial markers and the goal.
    init_i = _find(prob, ":init")
    goal_i = _find(prob, ":goal")
    if init_i is None or goal_i is None:
        raise InputError("problem: needs :init and :goal sections")
    markers = [fact(k, 0) for k in range(len(plans))] + [(index_pred, name) for name in steps]
    prob[init_i] = (*prob[init_i], *markers)  # type: ignore[misc]
    goal_sec = prob[goal_i]
    assert isinstance(goal_sec, tuple)
    if len(goal_sec) != 2:
        raise InputError("problem: (:goal ...) must hold one formula")
    goal = goal_sec[1]
    parts = list(goal[1:]) if is_list(goal, "and") else ([goal] if goal != () else [])  # type: ignore[index]
    parts += [("not", fact(k, len(plan))) for k, plan in enumerate(plans)]
    prob[goal_i] = (":goal", ("and", *parts))

    new_dom = ("define", ("domain", dom_name), *dom)
    new_prob = ("define", ("problem", prob_name), *prob)
    return dumps(new_dom) + "\n", dumps(new_prob) + "\n"


def iter_skeletons(
    domain_pddl: str,
    problem_pddl: str,
    config: PlannerConfig = PlannerConfig(),
    max_skeletons: int = 10,
) -> Iterator[PlannerResult]:
    """Yield planner results lazily, each plan different from all earlier ones.

    Each ``next()`` is one planner call on the task with all earlier plans forbidden. Yields up to
    ``max_skeletons`` SOLVED results; a result of any other status (unsolvable: no further
    skeleton exists; timeout; error) is yielded last and ends the iteration.
    """
    found: list[tuple[GroundAction, ...]] = []
    while len(found) < max_skeletons:
        domain, problem = forbid_plans(domain_pddl, problem_pddl, found)
        result = run_fast_downward(domain, problem, config)
        if result.status is PlannerStatus.SOLVED:
            assert result.plan is not None
            if result.plan in found:  # the compilation must exclude it: a bug, not bad input
                raise PlannerError(f"plan forbidding failed: plan {found.index(result.plan)} returned again")
            found.append(result.plan)
        yield result
        if result.status is not PlannerStatus.SOLVED:
            return


def enumerate_skeletons(
    domain_pddl: str, problem_pddl: str, k: int, config: PlannerConfig = PlannerConfig()
) -> list[tuple[GroundAction, ...]]:
    """Up to ``k`` distinct plans, fewer when the task has no more (or time/memory ran out).

    PlannerError when the planner fails (error, unsupported feature) instead of answering.
    """
    plans: list[tuple[GroundAction, ...]] = []
    for r in iter_skeletons(domain_pddl, problem_pddl, config, max_skeletons=k):
        if r.status is PlannerStatus.SOLVED and r.plan is not None:
            plans.append(r.plan)
        elif r.status in (PlannerStatus.ERROR, PlannerStatus.UNSUPPORTED):
            raise PlannerError(r.message)
    return plans
