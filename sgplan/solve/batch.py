"""Batch solving: many goals on one scene, one JSON line in and one plan line out per goal.

A line names a goal and, optionally, its `id`, `start`, `suspicious`, `movable`, `home` and solve
options; what it leaves out comes from a `BatchDefaults` (a problem file's fields, or a bare
scene's defaults). `solve_many` keeps the scene, its `SceneContext` and one planner worker across
the lines and yields one `BatchItem` per line, in input order. A line that cannot be read or
solved gives an item with an error; the batch goes on. Every goal's solve gets its own seed (the
line's or the default), so a batch plans exactly what separate solves with those seeds plan.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

from sgplan.choices import CHOICES, RANGES, SPECS, USER_FIELDS
from sgplan.errors import InputError, SgplanError, status_exit_code
from sgplan.io import parse_json
from sgplan.motion import SceneContext
from sgplan.plan import Plan
from sgplan.problem import Problem, Robot, read_goal, read_ids, read_start, read_suspicious
from sgplan.choices import OBJECT_MODES, SolveOptions
from sgplan.solve.solver import SolveResult, solve
from sgplan.task import TaskPlanner

#: The problem fields a line may give.
PROBLEM_FIELDS = ("goal", "start", "suspicious", "movable", "home")
#: The solve options a line may give (those `sgplan solve` takes, `sgplan.choices`).
OPTION_FIELDS = USER_FIELDS

LineId = str | int


@dataclass(frozen=True)
class BatchDefaults:
    """What a line leaves out: keyword arguments of `Problem` (`goal` perhaps absent) and of
    `Robot` (`start` perhaps absent: then every line must give it), and the solve options."""

    problem: Mapping[str, Any]
    robot: Mapping[str, Any]
    options: SolveOptions = SolveOptions()
    hazard_radius: float = 1.0  # for suspicious objects a line lists without one
    # what the lines' motion context is built inside (`SceneContext`): the command line's collector policy
    around: Callable[[], AbstractContextManager[object]] = field(default=nullcontext, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "problem", MappingProxyType(dict(self.problem)))
        object.__setattr__(self, "robot", MappingProxyType(dict(self.robot)))

    @classmethod
    def of_problem(cls, problem: Problem, options: SolveOptions = SolveOptions()) -> BatchDefaults:
        """Every field a line leaves out is the problem's."""
        fields = {f.name: getattr(problem, f.name) for f in dataclasses.fields(Problem)}
        robot = fields.pop("robot")
        return cls(fields, {f.name: getattr(robot, f.name) for f in dataclasses.fields(Robot)}, options)


@dataclass(frozen=True)
class BatchItem:
    """The outcome of one line: a plan (`result`), or the error that kept it from being solved."""

    id: LineId
    result: SolveResult | None = None
    error: SgplanError | None = None
    problem: Problem | None = field(default=None, compare=False)
    number: int = field(default=0, compare=False)  # the input line's number, from 1 (0: not known)

    @property
    def plan(self) -> Plan | None:
        return self.result.plan if self.result is not None else None

    @property
    def exit_code(self) -> int:
        """The documented exit code this goal alone would give (0: solved)."""
        if self.error is not None:
            return self.error.exit_code
        assert self.result is not None
        return status_exit_code(self.result.plan.status)  # an error item carries its own

    def to_dict(self) -> dict[str, Any]:
        """The output line: the `sgplan-plan/1` object with `id`, or the error object."""
        if self.error is not None:
            return {"id": self.id, "status": "error", "exit_code": self.error.exit_code, "message": " ".join(str(self.error).split())}
        assert self.result is not None
        return {"id": self.id, **self.result.plan.to_dict()}

    def outcome(self) -> Outcome:
        status = "error" if self.error is not None else self.result.plan.status  # type: ignore[union-attr]
        line = self.to_dict()
        note = "" if status == "solved" else f"{self.name()}: {status}: {line['message'].removeprefix(f'line {self.number}: ')}"
        return Outcome(status, self.exit_code, json.dumps(line, separators=(",", ":")) + "\n", note)

    def name(self) -> str:
        """How a person finds the line: its number, and its id when the line gave one."""
        if not self.number:
            return f"id {json.dumps(self.id)}"
        return f"line {self.number}" + ("" if self.id == self.number else f" (id {json.dumps(self.id)})")


@dataclass(frozen=True)
class Outcome:
    """What a batch writes for one line (`line`: one JSON object and a newline) and counts."""

    status: str  # a plan status, or "error"
    exit_code: int
    line: str
    note: str = ""  # unless solved: the line's number (and id), status and one-line reason, for stderr


@dataclass(frozen=True)
class GoalLine:
    """One input line read: its id and its fields (checked against the scene when solved), or
    the error that made it unreadable."""

    id: LineId
    number: int
    fields: Mapping[str, Any] = field(default_factory=dict)
    error: InputError | None = None


class LineReader:
    """Reads lines one at a time, numbering them (from 1) and refusing an id used before."""

    def __init__(self) -> None:
        self.number = 0
        self.seen: set[LineId] = set()

    def read(self, line: bytes | str | Mapping[str, Any]) -> GoalLine | None:
        """The next line read; None for a blank one (counted, not solved)."""
        self.number += 1
        if isinstance(line, (bytes, str)) and not line.strip():
            return None
        item = _read_line(self.number, line)
        if item.error is None and item.id in self.seen:
            item = GoalLine(item.id, self.number, error=InputError(f"line {self.number}: id {item.id!r} was used by an earlier line"))
        self.seen.add(item.id)
        return item


def read_lines(lines: Iterable[bytes | str | Mapping[str, Any]]) -> Iterator[GoalLine]:
    """Each non-blank line (JSON text or an already parsed object) with its id: the line's own,
    else its 1-based line number. A repeated id is an error."""
    reader = LineReader()
    for line in lines:
        item = reader.read(line)
        if item is not None:
            yield item


def _read_line(number: int, line: bytes | str | Mapping[str, Any]) -> GoalLine:
    try:
        text = line.decode("utf-8") if isinstance(line, bytes) else line
        data = parse_json(text, f"line {number}") if isinstance(text, str) else text
    except UnicodeDecodeError as e:
        return GoalLine(number, number, error=InputError(f"line {number}: not UTF-8 text (byte {e.start})"))
    except InputError as e:  # the text is one line: its column says where
        return GoalLine(number, number, error=InputError(str(e).replace(" at line 1 column ", " at column ")))
    if not isinstance(data, Mapping):
        return GoalLine(number, number, error=InputError(f"line {number}: expected a JSON object, got {str(data)[:40]}"))
    line_id = data.get("id", number)
    if isinstance(line_id, bool) or not isinstance(line_id, (str, int)):
        return GoalLine(number, number, error=InputError(f"line {number}: id must be a string or an integer, got {str(line_id)[:40]}"))
    unknown = sorted(set(data) - {"id", *PROBLEM_FIELDS, *OPTION_FIELDS})
    if unknown:
        return GoalLine(line_id, number, error=InputError(f"line {number}: unknown field {unknown[0]!r} "
                                                  f"(known: id, {', '.join(PROBLEM_FIELDS + OPTION_FIELDS)})"))
    return GoalLine(line_id, number, {k: v for k, v in data.items() if k != "id"})


def line_problem(line: GoalLine, defaults: BatchDefaults) -> Problem:
    """The problem of one line: its fields over the defaults, checked against the scene."""
    f, base = line.fields, defaults.problem
    if "goal" not in f and "goal" not in base:
        raise InputError("missing field 'goal'")
    if "start" not in f and "start" not in defaults.robot:
        raise InputError("missing field 'start' (the scene has no default start: give --start or a start per line)")
    changes: dict[str, Any] = {"goal": read_goal(f.get("goal", base.get("goal")))}
    if "suspicious" in f:
        changes["suspicious"] = read_suspicious(f["suspicious"], defaults.hazard_radius)
    if "home" in f:
        changes["home"] = read_ids(f["home"], "home", "place")
    if "movable" in f:
        changes["movable"] = tuple(dict.fromkeys(read_ids(f["movable"], "movable", "object")))
        if changes["movable"]:
            changes["domain"] = "retrieval"  # the domain whose actions move them
    changes["robot"] = _robot(f.get("start"), defaults, changes.get("suspicious", base.get("suspicious", {})))
    return Problem(**{**base, **changes})


def _robot(start: Any, defaults: BatchDefaults, hazards: Mapping[str, float]) -> Robot:
    """The defaults' robot at the line's start: [x, y(, z)], or a place or object id (a clear
    point in the place, or beside the object, as `--start` takes)."""
    if start is None:
        return Robot(**defaults.robot)
    if not isinstance(start, str):
        return Robot(**{**defaults.robot, "start": read_start(start, "start")})
    from sgplan.motion.starts import clear_start

    body = Robot(**{**defaults.robot, "start": (0.0, 0.0, 0.0)})  # clear_start reads its size only
    scene = defaults.problem["scene"]
    if start not in scene.place_index and start not in scene.object_index:
        raise InputError(f"start: {start!r} is neither a place nor an object of the scene")
    return replace(body, start=(*clear_start(scene, body, start, hazards), 0.0))


def line_options(line: GoalLine, problem: Problem, defaults: SolveOptions) -> SolveOptions:
    """The solve options of one line: its own over the defaults, each in the range the command
    line accepts."""
    changes = {name: SPECS[name].check(name, line.fields[name]) for name in (*RANGES, *CHOICES) if name in line.fields}
    if "search" in line.fields:
        if not isinstance(line.fields["search"], str):
            raise InputError(f"search must be a Fast Downward alias or search string, got {str(line.fields['search'])[:40]}")
        from sgplan.task.searchcheck import check_search

        check_search(line.fields["search"], defaults.driver)  # bad input (2), not a failed planner call (3)
        changes["search"] = line.fields["search"]
    objects = _objects(line.fields.get("objects", defaults.objects), problem)  # the default's ids too
    return replace(defaults, **changes, objects=objects)


def _objects(v: Any, problem: Problem) -> str | tuple[str, ...]:
    """A mode (incremental, all, goal) or a list of the problem's suspicious object ids."""
    if isinstance(v, str) and v in OBJECT_MODES:
        return v
    if not isinstance(v, (list, tuple)) or not all(isinstance(o, str) for o in v):
        raise InputError(f"objects must be one of {', '.join(OBJECT_MODES)} or a list of object ids, got {str(v)[:40]}")
    missing = [o for o in v if o not in problem.suspicious]
    if missing:
        raise InputError(f"objects: {missing[0]!r} is not a suspicious object of the problem")
    return tuple(dict.fromkeys(v))


class BatchSolver:
    """The scene, its `SceneContext` and the planner worker, kept across the lines of a batch."""

    def __init__(self, defaults: BatchDefaults, task_planner: TaskPlanner) -> None:
        self.defaults = defaults
        self.task_planner = task_planner
        self.context: SceneContext | None = None  # built for the first line's robot body

    def _context(self, problem: Problem) -> SceneContext:
        if self.context is None or not self.context.fits(problem.scene, problem.robot):
            self.context = SceneContext(problem.scene, problem.robot, around=self.defaults.around)
        return self.context

    def solve(self, line: GoalLine) -> BatchItem:
        """Solve one line; bad input and failed planner calls become the item's error."""
        if line.error is not None:
            return BatchItem(line.id, error=line.error, number=line.number)
        try:
            problem = line_problem(line, self.defaults)
            options = line_options(line, problem, self.defaults.options)
            result = solve(problem, options, task_planner=self.task_planner, context=self._context(problem))
            return BatchItem(line.id, result, problem=problem, number=line.number)
        except SgplanError as e:  # a bad line, or a planner call that failed: reported, the batch goes on
            return BatchItem(line.id, error=type(e)(f"line {line.number}: {e}"), number=line.number)


def solve_many(defaults: BatchDefaults | Problem, lines: Iterable[bytes | str | Mapping[str, Any]],
               options: SolveOptions | None = None, task_planner: TaskPlanner | None = None) -> Iterator[BatchItem]:
    """Solve every line (JSON text, or an object with the same fields) on the problem's scene;
    yields one `BatchItem` per non-blank line, in input order, as each is solved.

    ``defaults``: a problem (every field a line leaves out comes from it; ``options`` are the
    default solve options) or a `BatchDefaults`. ``task_planner``: the planner worker pool to
    use; without it the generator owns one until it is exhausted or closed.
    """
    if isinstance(defaults, Problem):
        defaults = BatchDefaults.of_problem(defaults, options or SolveOptions())
    elif options is not None:
        defaults = replace(defaults, options=options)
    if task_planner is None:
        with TaskPlanner() as own:
            own.prestart()
            yield from solve_many(defaults, lines, task_planner=own)
        return
    solver = BatchSolver(defaults, task_planner)
    for line in read_lines(lines):
        yield solver.solve(line)
