"""PDDL text: locate and read the domain files, and write problem files."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path

from sgplan.compile.actions import ACTIONS, domain_file
from sgplan.compile.costs import ACTION_COST
from sgplan.errors import InputError, PlannerError
from sgplan.goals import Formula, format_goal

ENCODINGS = ("direct", "relaxed")
DOMAINS = tuple(dict.fromkeys(d for d, _e in ACTIONS))


def _domain_dirs() -> Iterator[Path]:
    """Where the domain files may be, in order. A source checkout (editable install) keeps
    domains/ beside the package; a regular install ships them as data files
    (share/sgplan/domains), found through the installed file list, which is read (tens of
    milliseconds with importlib.metadata) only when the checkout has not got the file."""
    yield Path(__file__).resolve().parents[2] / "domains"
    import importlib.metadata

    try:
        files = importlib.metadata.files("sgplan") or ()
    except importlib.metadata.PackageNotFoundError:
        return
    for f in files:
        if f.name.endswith(".pddl") and f.parent.name == "domains":
            yield Path(str(f.locate())).resolve().parent
            return


def domain_path(encoding: str, domain: str = "inspection") -> Path:
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding {encoding!r} (known: {', '.join(ENCODINGS)})")
    if domain not in DOMAINS:
        raise InputError(f"unknown domain {domain!r} (known: {', '.join(DOMAINS)})")
    name = domain_file(domain, encoding)
    for d in _domain_dirs():
        p = d / name
        if p.is_file():
            return p
    raise PlannerError(f"domain file {name} not found (looked in {', '.join(str(d) for d in _domain_dirs())})")


def domain_text(encoding: str, domain: str = "inspection") -> str:
    return domain_path(encoding, domain).read_text(encoding="utf-8")


def domain_requirements(domain_pddl: str) -> tuple[str, ...]:
    """The :requirements keys the domain text declares."""
    import re

    m = re.search(r"\(:requirements([^)]*)\)", domain_pddl, re.I)
    return tuple(m.group(1).split()) if m else ()


def domain_name(encoding: str, domain: str = "inspection") -> str:
    return f"{domain}-{encoding}"


def format_formula(f: Formula) -> str:
    """`f` in PDDL; atom arguments must already be PDDL names. Predicates keep their spelling."""
    return format_goal(f, quote=False)


def _wrap(items: Sequence[str], indent: str, width: int = 100) -> list[str]:
    lines: list[str] = []
    cur = ""
    for it in items:
        if cur and len(cur) + 1 + len(it) > width:
            lines.append(indent + cur)
            cur = it
        else:
            cur = f"{cur} {it}" if cur else it
    if cur:
        lines.append(indent + cur)
    return lines


def problem_text(
    name: str,
    encoding: str,
    objects: Mapping[str, Sequence[str]],
    init: Iterable[tuple[str, ...]],
    goal: str,
    requirements: Sequence[str] = (),
    domain: str = "inspection",
    move_costs: Mapping[tuple[str, str], int] | None = None,
) -> str:
    """A PDDL problem: `objects` maps type -> names; `init` holds (predicate, *args) facts.
    `requirements` repeats the domain's: strict readers check the goal against the problem's own.
    `move_costs`: (pose, pose) -> the move's cost; with them the problem minimises total-cost."""
    out = [f"(define (problem {name})", f"  (:domain {domain_name(encoding, domain)})"]
    if requirements:
        out.append(f"  (:requirements {' '.join(requirements)})")
    out.append("  (:objects")
    for typ, names in objects.items():
        if names:
            out.extend(_wrap([*names, "-", typ], "    "))
    out.append("  )")
    out.append("  (:init")
    out.extend(_wrap(["(" + " ".join(fact) + ")" for fact in init], "    "))
    if move_costs is not None:
        out.extend(_wrap(["(= (total-cost) 0)", f"(= (ActionCost) {ACTION_COST})",
                          *(f"(= (MoveCost {a} {b}) {c})" for (a, b), c in move_costs.items())], "    "))
    out.append("  )")
    out.append(f"  (:goal {goal})")
    if move_costs is not None:
        out.append("  (:metric minimize (total-cost))")
    out.append(")")
    return "\n".join(out) + "\n"
