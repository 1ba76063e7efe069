"""A generated corpus of hostile inputs for every command, each with its documented exit code.

A case names its files by placeholder: `{scene}`, `{problem}`, `{plan}` are valid shipped-style
files, `{bad}` is the case's own document (`Case.document`), `{out}` / `{outdir}` existing outputs
that a failing run must leave untouched, `{setdir}` a compile output whose `problem.pddl` is a
directory (its other two files exist), `{mesh}` an existing mesh file, and `{dir}`, `{loop}`,
`{nul}`, `{missing}`, `{zero}` the non-regular paths. Exit codes are the README's: 1 invalid plan, 2 bad input, 3 planner missing.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

INVALID_PLAN = 1
BAD_INPUT = 2
MISSING_PLANNER = 3


@dataclass(frozen=True)
class Case:
    name: str
    args: tuple[str, ...]
    code: int
    document: bytes | None = None  # written to {bad}
    stdin: bytes | None = None

    @property
    def id(self) -> str:
        return self.name


# --- documents ---------------------------------------------------------------------------
# Malformed JSON, whatever the role of the file.
RAW = {
    "empty": b"",
    "truncated": b'{"format": "sgplan-scene/1", "places": [',
    "nested-10000": b"[" * 10_000 + b"]" * 10_000,
    "nested-objects": b'{"a":' * 5_000 + b"1" + b"}" * 5_000,
    "5000-digits": b"9" * 5_000,
    "1e400": b'{"format": "sgplan-scene/1", "x": 1e400}',
    "1-and-400-zeros": b"1" + b"0" * 400,
    "nan": b"NaN",
    "infinity-in-list": b"[1, -Infinity]",
    "not-utf8": b"\xff\xfe\x00{",
    "null": b"null",
    "list": b"[]",
    "string": b'"sgplan-scene/1"',
    "no-format": b"{}",
    "other-format": b'{"format": "sgplan-scene/9"}',
    "trailing-garbage": b'{"format": "sgplan-plan/1"} x',
}


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    out = copy.deepcopy(doc)
    cur = out
    for k in path[:-1]:
        cur = cur[k]
    if value is _DELETE:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value
    return out


_DELETE = object()
BIG = 10**400  # JSON-serialisable, but no float holds it

SCENE_MUTATIONS: list[tuple[str, tuple[Any, ...], Any]] = [
    ("places-number", ("places",), 5),
    ("places-string", ("places",), "P0"),
    ("place-not-object", ("places", 0), 5),
    ("place-no-id", ("places", 0, "id"), _DELETE),
    ("polygon-number", ("places", 0, "polygon"), 5),
    ("polygon-two-vertices", ("places", 0, "polygon"), [[0, 0], [1, 1]]),
    ("polygon-strings", ("places", 0, "polygon"), [["a", "b"], ["c", "d"], ["e", "f"]]),
    ("polygon-1e308", ("places", 0, "polygon"), [[-1e308, -1e308], [1e308, -1e308], [1e308, 1e308]]),
    ("polygon-bigint", ("places", 0, "polygon"), [[0, 0], [BIG, 0], [0, 1]]),
    ("polygon-bowtie", ("places", 0, "polygon"), [[0, 0], [2, 2], [2, 0], [0, 2]]),
    ("traversable-number", ("places", 0, "traversable"), 5),
    ("traversable-string", ("places", 0, "traversable"), "false"),
    ("holes-number", ("places", 0, "holes"), 5),
    ("edges-number", ("edges",), 5),
    ("edge-single", ("edges", 0), ["P0"]),
    ("edge-unknown-place", ("edges", 0), ["P0", "NOPE"]),
    ("object-position-string", ("objects", 0, "position"), "here"),
    ("object-position-short", ("objects", 0, "position"), [1]),
    ("object-position-bigint", ("objects", 0, "position"), [BIG, 0, 0]),
    ("object-radius-negative", ("objects", 0, "radius"), -1),
    ("object-radius-string", ("objects", 0, "radius"), "big"),
    ("object-no-position", ("objects", 0, "position"), _DELETE),
    ("duplicate-place-id", ("places", 1, "id"), "P0"),
    ("regions-number", ("regions",), 5),
]

PROBLEM_MUTATIONS: list[tuple[str, tuple[Any, ...], Any]] = [
    ("format", ("format",), "sgplan-problem/9"),
    ("scene-missing-file", ("scene",), "nope.json"),
    ("scene-number", ("scene",), 5),
    ("scene-dev-zero", ("scene",), "/dev/zero"),
    ("scene-directory", ("scene",), "."),
    ("scene-symlink-loop", ("scene",), "loop.json"),
    ("scene-nul-byte", ("scene",), "scene\u0000.json"),
    ("scene-no-field", ("scene",), _DELETE),
    ("traversable-number", ("traversable",), 5),
    ("traversable-list-of-numbers", ("traversable",), [5]),
    ("domain-unknown", ("domain",), "cooking"),
    ("robot-number", ("robot",), 5),
    ("start-missing", ("robot", "start"), _DELETE),
    ("start-string", ("robot", "start"), "origin"),
    ("start-short", ("robot", "start"), [1]),
    ("start-outside", ("robot", "start"), [-50.0, -50.0]),
    ("start-bigint", ("robot", "start"), [BIG, 1]),
    ("start-1e308", ("robot", "start"), [1e308, 1e308]),
    ("start-in-object", ("robot", "start"), [1.0, 7.0]),
    # exactly on the edge of O0's hazard disk (O0 at (9.040974, 3.45), hazard radius 1.75), and
    # 5 mm beyond it, inside the planning margin: the motion level could not leave either
    ("start-on-hazard-edge", ("robot", "start"), [9.040974 - 1.75, 3.45]),
    ("start-in-hazard-margin", ("robot", "start"), [9.040974 - 1.755, 3.45]),
    ("radius-negative", ("robot", "radius"), -0.3),
    ("radius-string", ("robot", "radius"), "wide"),
    ("radius-bool", ("robot", "radius"), True),
    ("inspect-range-bigint", ("robot", "inspect_range"), BIG),
    ("suspicious-number", ("suspicious",), 5),
    ("suspicious-unknown", ("suspicious",), {"NOPE": {"hazard_radius": 1.0}}),
    ("hazard-negative", ("suspicious", "O0", "hazard_radius"), -1.0),
    ("hazard-beyond-inspect-range", ("suspicious", "O0", "hazard_radius"), 100.0),
    ("hazard-string", ("suspicious", "O0", "hazard_radius"), "wide"),
    ("goal-missing", ("goal",), _DELETE),
    ("goal-number", ("goal",), 5),
    ("goal-empty", ("goal",), "  "),
    ("goal-unknown-place", ("goal",), "(VisitedPlace NOPE)"),
    ("home-number", ("home",), 5),
    ("home-unknown", ("home",), ["NOPE"]),
]

GOALS: list[tuple[str, str]] = [
    ("unbalanced", "(and (VisitedPlace P36)"),
    ("extra-close", "(VisitedPlace P36))"),
    ("unknown-predicate", "(Teleported P36)"),
    ("wrong-arity", "(VisitedPlace P36 P35)"),
    ("not-two-args", "(not (VisitedPlace P1) (VisitedPlace P2))"),
    ("empty-and", "(and)"),
    ("bare-word", "VisitedPlace"),
    ("unknown-place", "(VisitedPlace P999)"),
    ("unknown-object", "(Safe O999)"),
    ("safe-not-suspicious", "(Safe O1)"),
    ("unterminated-quote", '(VisitedPlace "P36)'),
    ("stray-character", "(VisitedPlace P36) ;"),
    ("not-1000-deep", "(not " * 1000 + "(VisitedPlace P36)" + ")" * 1000),
    ("and-150-deep", "(and " * 150 + "(VisitedPlace P36)" + ")" * 150),
    ("nul-byte", "(VisitedPlace P\u000036)"),
    ("unknown-label", "(exists (?r - lounge) (VisitedRegion ?r))"),
    ("label-of-another-layer", "(exists (?r - barrel) (VisitedRegion ?r))"),
    ("unbound-variable", "(and (VisitedPlace P36) (Safe ?o))"),
    ("variable-past-its-quantifier", "(and (exists (?p - place) (VisitedPlace ?p)) (VisitedPlace ?p))"),
    ("unused-variable", "(exists (?o - barrel) (VisitedPlace P36))"),
    ("untyped-variable", "(exists (?o) (Safe ?o))"),
    ("expansion-past-limit", "(forall (?a ?b ?c - place) (or (VisitedPlace ?a) (VisitedPlace ?b) (VisitedPlace ?c)))"),
]

PLAN_MUTATIONS: list[tuple[str, tuple[Any, ...], Any]] = [
    ("format", ("format",), "sgplan-plan/0"),
    ("status-unknown", ("status",), "great"),
    ("motion-number", ("motion",), 5),
    ("motion-entry-number", ("motion",), [5]),
    ("motion-unknown-type", ("motion",), [{"type": "Teleport"}]),
    ("path-empty", ("motion",), [{"type": "FollowPath", "path": []}]),
    ("path-missing", ("motion",), [{"type": "FollowPath"}]),
    ("path-short-point", ("motion",), [{"type": "FollowPath", "path": [[1]]}]),
    ("path-strings", ("motion",), [{"type": "FollowPath", "path": [["a", "b"]]}]),
    ("path-bigint", ("motion",), [{"type": "FollowPath", "path": [[1, 1], [BIG, 1]]}]),
    ("inspect-object-list", ("motion",), [{"type": "InspectObject", "object": []}]),
    ("inspect-no-object", ("motion",), [{"type": "InspectObject"}]),
    ("place-no-position", ("motion",), [{"type": "Place", "object": "O1"}]),
    ("actions-number", ("actions",), 5),
    ("action-args-number", ("actions",), [{"name": "reportHome", "args": 5}]),
    ("action-no-name", ("actions",), [{"args": []}]),
]

# Well-formed plans that break the execution semantics: `validate` must say invalid (exit 1).
FORGED: list[tuple[str, dict[str, Any]]] = [
    ("teleport", {"motion": [{"type": "FollowPath", "path": [[1, 1], [25, 7]]}]}),
    ("report-action-only", {"actions": [{"name": "reportHome", "args": ["q0", "p-p3"]}], "motion": []}),
    ("report-step-without-home", {"motion": [{"type": "Report"}]}),
    ("starts-elsewhere", {"motion": [{"type": "FollowPath", "path": [[5, 1], [6, 1]]}]}),
    ("leaves-the-map", {"motion": [{"type": "FollowPath", "path": [[1, 1], [-5, 1]]}]}),
    ("inspect-out-of-range", {"motion": [{"type": "InspectObject", "object": "O0"}]}),
    ("inspect-not-suspicious", {"motion": [{"type": "InspectObject", "object": "O1"}]}),
    ("inspect-unknown", {"motion": [{"type": "InspectObject", "object": "NOPE"}]}),
    ("place-not-held", {"motion": [{"type": "Place", "object": "O1", "position": [1, 1]}]}),
    ("pick-out-of-reach", {"motion": [{"type": "Pick", "object": "O2"}]}),
    ("status-infeasible", {"status": "infeasible"}),
    ("empty-solved", {"actions": [], "motion": []}),
]

# Option values that are bad input, per command line (the valid rest of the line first).
OPTIONS: list[tuple[str, tuple[str, ...], str, tuple[str, ...]]] = [
    ("validate", ("validate", "{plan}", "{problem}"), "--tolerance", ("nan", "inf", "-inf", "1e9", "-1e-9", "0.5", "abc", "")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--time-limit", ("nan", "inf", "0", "-5", "1e9", "abc")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--samples", ("0", "-1", "1000000000", "1.5", "x")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--max-skeletons", ("0", "-1", "99999999", "x")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--seed", ("-1", "99999999999999999999", "x")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--encoding", ("bogus",)),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--state-space", ("se3",)),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--objects", ("NOPE", "O1")),
    ("solve-goals", ("solve", "{problem}", "--goals", "{bad}", "-o", "{out}"), "--workers", ("0", "-1", "65", "x")),
    ("solve", ("solve", "{problem}", "-o", "{out}"), "--search",
     ("", " ", "lama-frist", "astar(blind()", "astar(blind()))", "astar)", "ff()", "nosuch()")),
    ("solve-scene", ("solve", "{scene}", "--goal", "(VisitedPlace P36)", "-o", "{out}"), "--start",
     ("nan,1", "1", "1,2,3,4", "a,b", "1e400,1", "1e308,1", "-50,-50")),
    ("solve-scene", ("solve", "{scene}", "--start", "1,1", "--goal", "(VisitedPlace P36)", "-o", "{out}"), "--radius",
     ("nan", "-1", "inf", "1e9")),
    ("solve-scene", ("solve", "{scene}", "--start", "1,1", "--goal", "(VisitedPlace P36)", "-o", "{out}"), "--hazard-radius",
     ("nan", "-1", "1e9")),
    ("solve-scene", ("solve", "{scene}", "--start", "1,1", "--goal", "(VisitedPlace P36)", "-o", "{out}"), "--inspect-range",
     ("nan", "-1", "1e9")),
    ("solve-scene", ("solve", "{scene}", "--start", "1,1", "--goal", "(VisitedPlace P36)", "-o", "{out}"), "--suspicious",
     ("NOPE",)),
    ("goal", ("goal", "{scene}"), "-n", ("0", "-1", "100000000", "x")),
    ("goal", ("goal", "{scene}"), "-k", ("0", "1000", "x")),
    ("goal", ("goal", "{scene}"), "--seed", ("-1", "x")),
    ("goal", ("goal", "{scene}"), "--start", ("NOPE",)),
    ("generate", ("generate", "grid", "-o", "{out}"), "--size", ("0", "-3", "100000", "x")),
    ("generate", ("generate", "grid", "-o", "{out}"), "--seed", ("-1", "x", "1e3")),
    ("generate-kind", ("generate", "alley", "-o", "{out}"), "--size", ("5",)),
    ("show", ("show", "{scene}", "-o", "{out}"), "--dpi", ("0", "10000", "x")),
    ("compile", ("compile", "{problem}", "-o", "{outdir}"), "--encoding", ("bogus",)),
    ("compile", ("compile", "{problem}", "-o", "{outdir}"), "--objects", ("NOPE",)),
    ("bench", ("bench", "run", "scale", "--quick", "--db", "{out}"), "--time-limit", ("nan", "inf", "0", "-1")),
    ("bench", ("bench", "run", "scale", "--quick", "--db", "{out}"), "--workers", ("0", "-1", "x")),
    ("bench", ("bench", "run", "scale", "--quick", "--db", "{out}"), "--memory-limit", ("nan", "1", "x")),
]

USAGE: list[tuple[str, tuple[str, ...]]] = [
    ("unknown-command", ("frobnicate",)),
    ("unknown-option", ("info", "{scene}", "--frobnicate")),
    ("missing-argument", ("validate", "{plan}")),
    ("missing-output", ("generate", "grid")),
    ("extra-argument", ("info", "{scene}", "{scene}")),
    ("bad-choice", ("generate", "castle", "-o", "{out}")),
    ("bench-unknown-suite", ("bench", "run", "moon")),
    ("bench-unknown-subcommand", ("bench", "moon")),
    ("option-needs-value", ("solve", "{problem}", "--time-limit")),
]

# Batch command lines that are bad input as a whole (`{bad}` holds one valid goal line).
BATCH_USAGE: list[tuple[str, tuple[str, ...]]] = [
    ("no-output", ("--goals", "{bad}")),
    ("with-png", ("--goals", "{bad}", "-o", "{out}", "--png", "x.png")),
    ("with-goal", ("--goals", "{bad}", "-o", "{out}", "--goal", "(VisitedPlace P36)")),
    ("workers-alone", ("--workers", "2", "-o", "{out}")),
    ("start-outside-the-map-on-a-problem", ("--goals", "{bad}", "-o", "{out}", "--start", "500,500")),
]

# Command lines with one input slot `{x}`: every non-regular path goes there.
INPUT_SLOTS: list[tuple[str, tuple[str, ...]]] = [
    ("info", ("info", "{x}")),
    ("convert", ("convert", "{x}", "-o", "{out}")),
    ("show", ("show", "{x}", "-o", "{out}")),
    ("show-plan", ("show", "{scene}", "--plan", "{x}", "-o", "{out}")),
    ("goal", ("goal", "{x}")),
    ("goal-problem", ("goal", "{scene}", "--problem", "{x}")),
    ("compile", ("compile", "{x}", "-o", "{outdir}")),
    ("solve", ("solve", "{x}", "-o", "{out}")),
    ("solve-goals", ("solve", "{problem}", "--goals", "{x}", "-o", "{out}")),
    ("validate-plan", ("validate", "{x}", "{problem}")),
    ("validate-problem", ("validate", "{plan}", "{x}")),
    ("bench-report-db", ("bench", "report", "--db", "{x}")),
]
BAD_PATHS = ("{missing}", "{dir}", "{zero}", "{loop}", "{nul}", "", "{sparkdsg_missing}")

# Command lines with one output slot `{y}`.
OUTPUT_SLOTS: list[tuple[str, tuple[str, ...]]] = [
    ("generate", ("generate", "alley", "-o", "{y}")),
    ("convert", ("convert", "{scene}", "-o", "{y}")),
    ("show", ("show", "{scene}", "-o", "{y}")),
    ("compile", ("compile", "{problem}", "-o", "{y}")),
    ("solve", ("solve", "{problem}", "-o", "{y}")),
    ("solve-png", ("solve", "{problem}", "-o", "{out}", "--png", "{y}")),
]
BAD_OUTPUTS = ("", "{dir}", "{nul}", "{under_file}", "{loop}")
FULL_OUTPUTS = ("generate", "convert", "show")  # quick commands also tried against /dev/full


def _documents(base: dict[str, Any], mutations: list[tuple[str, tuple[Any, ...], Any]]) -> Iterator[tuple[str, bytes]]:
    for name, path, value in mutations:
        try:
            doc = _set(base, path, value)
        except (KeyError, IndexError):
            doc = _set(base, path[:-1], {path[-1]: value}) if value is not _DELETE else base
        yield name, json.dumps(doc).encode()


def build(scene: dict[str, Any], problem: dict[str, Any], plan: dict[str, Any]) -> list[Case]:
    """Every case of the default corpus (a few hundred)."""
    cases: list[Case] = []
    add = cases.append
    raw_roles = {
        "info": ("info", "{bad}"), "convert": ("convert", "{bad}", "-o", "{out}"), "show": ("show", "{bad}", "-o", "{out}"),
        "goal": ("goal", "{bad}"), "compile": ("compile", "{bad}", "-o", "{outdir}"), "solve": ("solve", "{bad}", "-o", "{out}"),
        "validate-plan": ("validate", "{bad}", "{problem}"), "validate-problem": ("validate", "{plan}", "{bad}"),
        "show-plan": ("show", "{scene}", "--plan", "{bad}", "-o", "{out}"),
    }
    for role, args in raw_roles.items():
        for name, data in RAW.items():
            add(Case(f"raw-{role}-{name}", args, BAD_INPUT, document=data))
        add(Case(f"stdin-{role}-nested", tuple("-" if a == "{bad}" else a for a in args), BAD_INPUT, stdin=RAW["nested-10000"]))
    for name, data in _documents(scene, SCENE_MUTATIONS):
        for role in ("info", "convert", "show"):
            add(Case(f"scene-{role}-{name}", raw_roles[role], BAD_INPUT, document=data))
    for name, data in _documents(problem, PROBLEM_MUTATIONS):
        for role in ("info", "compile", "solve", "validate-problem"):
            add(Case(f"problem-{role}-{name}", raw_roles[role], BAD_INPUT, document=data))
    for name, data in _documents(plan, PLAN_MUTATIONS):
        for role in ("validate-plan", "show-plan"):
            add(Case(f"plan-{role}-{name}", raw_roles[role], BAD_INPUT, document=data))
    for name, change in FORGED:
        add(Case(f"forged-{name}", raw_roles["validate-plan"], INVALID_PLAN, document=json.dumps({**plan, **change}).encode()))
    for name, goal in GOALS:
        add(Case(f"goal-compile-{name}", ("compile", "{problem}", "--goal", goal, "-o", "{outdir}"), BAD_INPUT))
        add(Case(f"goal-solve-{name}", ("solve", "{scene}", "--start", "1,1", "--goal", goal, "-o", "{out}"), BAD_INPUT))
    for name, args, opt, values in OPTIONS:
        for v in values:
            add(Case(f"option-{name}{opt}={v}", (*args, opt, v), BAD_INPUT))
    for name, args in USAGE:
        add(Case(f"usage-{name}", args, BAD_INPUT))
    for name, args in INPUT_SLOTS:
        for p in BAD_PATHS:
            add(Case(f"input-{name}-{p.strip('{}') or 'empty'}", tuple(p if a == "{x}" else a for a in args), BAD_INPUT))
    for name, args in OUTPUT_SLOTS:
        outs = BAD_OUTPUTS + (("/dev/full",) if name in FULL_OUTPUTS else ())
        outs = tuple(o for o in outs if not (name == "compile" and o == "{dir}"))  # a directory is its output
        for p in outs:
            add(Case(f"output-{name}-{p.strip('{}') or 'empty'}", tuple(p if a == "{y}" else a for a in args), BAD_INPUT))
    for p in BAD_PATHS:  # a driver that is not there is a missing planner (3); a NUL byte, a usage error
        add(Case(f"input-solve-planner-{p.strip('{}') or 'empty'}", ("solve", "{problem}", "--planner", p, "-o", "{out}"),
                 BAD_INPUT if p == "{nul}" else MISSING_PLANNER))
    add(Case("output-solve-same-as-png", ("solve", "{problem}", "-o", "{out}", "--png", "{out}"), BAD_INPUT))
    goals = b'{"goal": "(VisitedPlace P36)"}\n'
    for p in BAD_OUTPUTS:  # a batch's output is checked before any line is solved
        add(Case(f"output-solve-goals-{p.strip('{}') or 'empty'}", ("solve", "{problem}", "--goals", "{bad}", "-o", p), BAD_INPUT, goals))
    for name, extra in BATCH_USAGE:
        add(Case(f"batch-{name}", ("solve", "{problem}", *extra), BAD_INPUT, goals))
    for name, out in (("goals", "{bad}"), ("problem", "{problem}")):  # writing an input would truncate it
        add(Case(f"output-solve-goals-is-the-{name}", ("solve", "{problem}", "--goals", "{bad}", "-o", out), BAD_INPUT, goals))
    for name, args in (("solve", ("solve", "{problem}", "-o", "{problem}")), ("solve-png", ("solve", "{problem}", "--png", "{problem}")),
                       ("show", ("show", "{scene}", "-o", "{scene}")), ("show-plan", ("show", "{scene}", "--plan", "{plan}", "-o", "{plan}"))):
        add(Case(f"output-{name}-is-an-input", args, BAD_INPUT))  # the output would destroy the input
    add(Case("output-bench-report-csv-is-the-db", ("bench", "report", "--db", "{out}", "--csv", "{out}"), BAD_INPUT))
    # several outputs of one command are one set: when one cannot be written, none is replaced
    add(Case("output-set-solve-png-full", ("solve", "{problem}", "-o", "{out}", "--png", "/dev/full"), BAD_INPUT))
    add(Case("output-set-solve-plan-full", ("solve", "{problem}", "-o", "/dev/full", "--png", "{mesh}"), BAD_INPUT))
    add(Case("output-set-compile-target-is-dir", ("compile", "{problem}", "-o", "{setdir}"), BAD_INPUT))
    add(Case("output-set-generate-scene-full", ("generate", "office", "-o", "/dev/full", "--mesh", "{mesh}"), BAD_INPUT))
    add(Case("output-set-generate-same-twice", ("generate", "office", "-o", "{mesh}", "--mesh", "{mesh}"), BAD_INPUT))
    return cases
