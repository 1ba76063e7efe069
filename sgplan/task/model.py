"""A small PDDL task model: a domain and problem parsed once into S-expressions, with the plan
check that skeleton enumeration and plan forbidding rely on (schemas, objects, types)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from sgplan.errors import InputError
from sgplan.task.fd import GroundAction
from sgplan.task.sexpr import SExpr, dumps, is_list, parse, typed_list


def _sections(tree: tuple[SExpr, ...], kind: str, source: str) -> tuple[str, list[SExpr]]:
    """Check ``(define (kind name) ...)`` and return (name, sections)."""
    if not (is_list(tree, "define") and len(tree) >= 2 and is_list(tree[1], kind)):
        raise InputError(f"{source}: not a PDDL {kind} (expected '(define ({kind} NAME) ...')")
    head = tree[1]
    assert isinstance(head, tuple)
    if len(head) != 2 or not isinstance(head[1], str):
        raise InputError(f"{source}: malformed ({kind} NAME) header")
    return head[1], list(tree[2:])


def find_section(sections: list[SExpr], key: str) -> int | None:
    for i, s in enumerate(sections):
        if is_list(s, key):
            return i
    return None


def action_fields(action: tuple[SExpr, ...], source: str) -> tuple[str, dict[str, SExpr]]:
    """``(:action NAME :k v ...)`` → (NAME, {":k": v}) with keys lower-cased, order kept."""
    if len(action) < 2 or not isinstance(action[1], str) or len(action) % 2:
        raise InputError(f"{source}: malformed action {dumps(action)[:60]}")
    fields: dict[str, SExpr] = {}
    for key, value in zip(action[2::2], action[3::2]):
        if not isinstance(key, str) or not key.startswith(":"):
            raise InputError(f"{source}: action {action[1]}: expected a :keyword, got {dumps(key)}")
        fields[key.lower()] = value
    return action[1], fields


def fresh_prefix(taken: set[str], prefix: str) -> str:
    """``prefix`` (plus underscores) such that no name in ``taken`` starts with it."""
    while any(name.startswith(prefix) for name in taken):
        prefix += "_"
    return prefix


def conj(items: Sequence[SExpr]) -> SExpr:
    return items[0] if len(items) == 1 else ("and", *items)


Params = tuple[tuple[str, "SExpr | None"], ...]


@dataclass(frozen=True)
class PddlTask:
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


def parse_task(domain_pddl: str, problem_pddl: str) -> PddlTask:
    dom_name, dom = _sections(parse(domain_pddl, "domain"), "domain", "domain")
    prob_name, prob = _sections(parse(problem_pddl, "problem"), "problem", "problem")
    schemas: dict[str, Params] = {}
    for s in dom:
        if is_list(s, ":action"):
            assert isinstance(s, tuple)
            name, fields = action_fields(s, "domain")
            params = fields.get(":parameters", ())
            if not isinstance(params, tuple):
                raise InputError(f"domain: action {name}: :parameters is not a list")
            schemas[name.lower()] = tuple(typed_list(params))
    obj_i, const_i = find_section(prob, ":objects"), find_section(dom, ":constants")
    objects = typed_list(prob[obj_i][1:]) if obj_i is not None else []  # type: ignore[index]
    constants = typed_list(dom[const_i][1:]) if const_i is not None else []  # type: ignore[index]
    spelling = {n.lower(): n for n, _ in objects}
    spelling.update({n.lower(): n for n, _ in constants})
    types_i = find_section(dom, ":types")
    parents = {}
    if types_i is not None:
        parents = {n.lower(): t.lower() for n, t in typed_list(dom[types_i][1:]) if isinstance(t, str)}  # type: ignore[index]
    types = {n.lower(): t for n, t in (*objects, *constants)}
    return PddlTask(dom_name, tuple(dom), prob_name, tuple(prob), schemas, tuple(objects), tuple(constants), spelling, parents, types)


def _fits(task: PddlTask, kind: SExpr | None, wanted: SExpr | None) -> bool:
    """Whether an object of type ``kind`` can fill a parameter of type ``wanted``."""
    if wanted is None or takes_object(wanted):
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


def objects_only(problem_pddl: str) -> str:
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


def plan_violation(task: PddlTask, plan: Sequence[GroundAction]) -> str | None:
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




def takes_object(t: SExpr | None) -> bool:
    if t is None or (isinstance(t, str) and t.lower() == "object"):
        return True
    return is_list(t, "either") and any(isinstance(x, str) and x.lower() == "object" for x in t[1:])  # type: ignore[index]


