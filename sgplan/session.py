"""A warm planning session: one scene held with its motion context and a planner worker, changed
by updates, asked for plans, repairs, verdicts and differences (`sgplan serve` speaks it as JSON
lines; a Python robot stack may call `Session` directly).

Requests are mappings with an `op` and its fields (docs/changing-world.md lists them); `handle`
answers every one with a mapping, `{"ok": true, ...}` or `{"ok": false, "exit_code", "message"}`,
and never raises for a bad request, so a long-running caller goes on after one. A solved or
repaired plan is kept under its request's id (the newest `max_plans`, least recently used first
out, so memory stays flat) with the problem it answers, for later `repair`, `validate` and
`update` answers.
"""

from __future__ import annotations

import contextlib
import logging
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from sgplan.affects import Touched, on_scene, plan_affects
from sgplan.errors import EXIT_INTERNAL, InputError, SgplanError
from sgplan.plan import Plan, plan_from_dict
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph
from sgplan.solve.batch import OPTION_FIELDS, PROBLEM_FIELDS, GoalLine, line_options
from sgplan.solve import SolveOptions, solve
from sgplan.task import TaskPlanner
from sgplan.world import SceneInForce, World

if TYPE_CHECKING:
    from sgplan.verify import Verdict

DEFAULT_MAX_PLANS = 64
RequestId = str | int | None


@dataclass(frozen=True)
class HeldPlan:
    """A plan the session answered with, the problem (on the scene of that time) it is for, and
    whether it verifies on the scene in force (kept up to date by every update)."""

    plan: Plan
    problem: Problem
    valid: bool = True
    verified: bool = False  # the session solved or repaired it and the verifier passed it on `problem`


class HeldPlans(OrderedDict[RequestId, HeldPlan]):
    """The plans a session holds by request id: the newest `max_plans`, least recently used first out."""

    def __init__(self, max_plans: int) -> None:
        super().__init__()
        self.max_plans = max_plans

    def keep(self, rid: RequestId, held: HeldPlan) -> None:
        self[rid] = held
        self.move_to_end(rid)
        while len(self) > self.max_plans:
            self.popitem(last=False)

    def used(self, ref: Any, op: Any) -> HeldPlan:
        """The held plan `ref` names, now the most recently used."""
        if isinstance(ref, bool) or not isinstance(ref, (str, int)) or ref not in self:
            raise InputError(f"{op}: no held plan {str(ref)[:40]!r} (held: {len(self)}, the newest {self.max_plans} are kept)")
        self.move_to_end(ref)
        return self[ref]

    def recheck(self, touched: Touched, scene: SceneGraph, in_force: SceneInForce) -> list[RequestId]:
        """The held plans verified again where an update may have changed their verdict; the
        ids of those it broke (valid before, not now)."""
        broken = []
        for rid, held in self.items():
            if held.plan.status != "solved" or not touched.may_break(held.plan, held.problem):
                continue
            valid = plan_affects(held.plan, held.problem, scene, context=in_force.context_for(held.problem, scene)).valid
            if held.valid and not valid:
                broken.append(rid)
            self[rid] = replace(held, valid=valid)  # the same key: its place in the LRU order stays
        return broken


class Session(contextlib.AbstractContextManager["Session"]):
    """See the module docstring. Use as a context manager, or call `close()`: it ends the planner
    worker, so no process outlives the session. The scene in force is `in_force`
    (`sgplan.world.SceneInForce`), the held plans `plans`."""

    def __init__(self, *, max_plans: int = DEFAULT_MAX_PLANS, options: SolveOptions = SolveOptions(),
                 task_planner: TaskPlanner | None = None) -> None:
        if not (isinstance(max_plans, int) and max_plans >= 1):
            raise InputError(f"max_plans must be a positive integer, got {max_plans!r}")
        self.max_plans, self.options = max_plans, options
        self._own_planner = task_planner is None
        self.task_planner = TaskPlanner() if task_planner is None else task_planner
        self.in_force = SceneInForce(options)
        self.plans = HeldPlans(max_plans)
        self.closed = False

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        if self._own_planner:
            self.task_planner.close()
        self.closed = True

    @property
    def world(self) -> World | None:
        """The scene in force and what requests leave out (None before a load)."""
        return self.in_force.world

    # --- requests --------------------------------------------------------------------------
    def handle(self, request: Any) -> dict[str, Any]:
        """The answer to one request (a mapping with `op`); errors become error answers."""
        rid = request.get("id") if isinstance(request, Mapping) else None
        try:
            if not isinstance(request, Mapping):
                raise InputError(f"a request must be a JSON object, got {str(request)[:40]}")
            return {"id": _check_id(rid), "ok": True, **_dispatch(self, request)}
        except SgplanError as e:
            return error_answer(rid, e.exit_code, str(e))
        except OSError as e:
            return error_answer(rid, 2, f"{e.filename + ': ' if e.filename else ''}{e.strerror or e}")
        except (RecursionError, MemoryError) as e:  # an input too deep or too large for this process
            return error_answer(rid, 2, f"request too large or too deeply nested ({type(e).__name__})")
        except Exception as e:  # a bug: answered as internal, logged in full, the session goes on
            logging.getLogger("sgplan").debug("internal error", exc_info=True)
            return error_answer(rid, EXIT_INTERNAL, f"internal error: {type(e).__name__}: {e}")

    # --- the Python API --------------------------------------------------------------------
    def load_problem(self, path: str | Path) -> Problem:
        """Hold this problem's scene; its fields become what later solves leave out."""
        return self.in_force.load_problem(path)

    def load_scene(self, path: str | Path) -> SceneGraph:
        """Hold this scene; later solves must give their start and goal."""
        return self.in_force.load_scene(path)

    def update(self, *, scene: str | Path | SceneGraph | None = None, changes: Any = None) -> dict[str, Any]:
        """Put a new snapshot (a path or a scene) or `changes` in force; the answer has the
        `sgplan-diff/1` of what changed and the ids of the held plans it breaks."""
        from sgplan.scene.diff import diff_scenes

        old, new = self.in_force.update(scene, changes)
        diff = diff_scenes(old, new).to_json()
        touched = Touched.of(old, new, diff_scenes(old, new, 0.0, tolerance=0.0))
        return {"diff": diff, "broken": self.plans.recheck(touched, new, self.in_force), "scene": self.in_force.counts()}

    def solve(self, request_id: RequestId, problem: str | Path | Problem | None = None, **fields: Any) -> dict[str, Any]:
        """Solve a problem (a file, read on the scene in force, or a Problem) or the loaded one
        with `fields` (goal, start, suspicious, movable, home, solve options) over it; the plan
        is kept under `request_id`."""
        prob = self.in_force.request_problem(problem, fields)
        options = line_options(GoalLine(0, 0, fields), prob, self.options)
        result = solve(prob, options, task_planner=self.task_planner, context=self.in_force.context_for(prob, prob.scene))
        solved = result.plan.status == "solved"  # a solved plan was verified
        self.plans.keep(request_id, HeldPlan(result.plan, prob, solved, verified=solved))
        return {"status": result.plan.status, "plan": result.plan.to_dict()}

    def repair(self, request_id: RequestId, held: HeldPlan, done: int, *, at: tuple[float, float] | None = None,
               **fields: Any) -> dict[str, Any]:
        """Repair a plan whose first `done` motion steps were executed (on its problem's scene)
        for the scene in force, warm (`sgplan.repair.repair` with the held context and planner
        worker); the repaired plan is kept under `request_id` with its new problem."""
        from sgplan.repair import repair

        scene = self.in_force.current().scene
        options = line_options(GoalLine(0, 0, fields), held.problem, self.options)
        self.in_force.context_for(held.problem, scene)  # the context of the scene in force, built for this body
        r = repair(held.problem, held.plan, done, scene=scene, at=at, options=options, context=self.in_force.context,
                   task_planner=self.task_planner, verified=held.verified)
        solved = r.plan.status == "solved"
        self.plans.keep(request_id, HeldPlan(r.plan, r.problem, solved, verified=solved))
        return {"status": r.plan.status, "plan": r.plan.to_dict()}

    def verify(self, held: HeldPlan) -> Verdict:
        """The held plan's verdict on the scene in force."""
        from sgplan.verify import verify_plan

        problem = on_scene(held.problem, self.in_force.current().scene)
        return verify_plan(held.plan, problem, context=self.in_force.context_for(problem, problem.scene))

    def plan_of(self, r: Mapping[str, Any]) -> HeldPlan:
        """The request's `plan`: a held plan's id, or a plan object for the loaded problem."""
        if "plan" not in r:
            raise InputError(f"{r.get('op')}: missing field 'plan' (a held plan's id or a plan object)")
        ref = r["plan"]
        if isinstance(ref, Mapping):
            w = self.in_force.current()
            if w.problem is None:
                raise InputError(f"{r.get('op')}: a plan object needs a loaded problem (or 'problem')")
            return HeldPlan(plan_from_dict(dict(ref)), w.problem)
        return self.plans.used(ref, r.get("op"))


def _op_load(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, {"problem", "scene"})
    if ("problem" in r) == ("scene" in r):
        raise InputError("load: give either 'problem' (a problem file) or 'scene' (a scene file)")
    if "problem" in r:
        s.load_problem(_path(r, "problem"))
    else:
        s.load_scene(_path(r, "scene"))
    return {"scene": s.in_force.counts()}


def _op_update(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, {"scene", "changes"})
    if ("scene" in r) == ("changes" in r):
        raise InputError("update: give either 'scene' (a new snapshot) or 'changes'")
    if "scene" in r:
        return s.update(scene=_path(r, "scene"))
    return s.update(changes=r["changes"])


def _op_solve(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, {"problem", *PROBLEM_FIELDS, *OPTION_FIELDS})
    fields = {k: v for k, v in r.items() if k not in ("id", "op", "problem")}
    problem = None if "problem" not in r else _path(r, "problem")
    return s.solve(r.get("id"), problem, **fields)


def _op_repair(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, {"plan", "done", "at", *OPTION_FIELDS})
    if "done" not in r:
        raise InputError("repair: missing field 'done' (the motion steps executed)")
    at = None if r.get("at") is None else _xy(r["at"], "repair: at")
    fields = {k: v for k, v in r.items() if k in OPTION_FIELDS}
    return s.repair(r.get("id"), s.plan_of(r), r["done"], at=at, **fields)


def _op_validate(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, {"plan", "problem"})
    held = s.plan_of(r)
    if "problem" in r:
        held = HeldPlan(held.plan, s.in_force.problem_file(_path(r, "problem")))
    v = s.verify(held)
    return {"valid": v.valid, "verdict": v.to_dict()}


def _op_diff(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    from sgplan.scene.diff import DEFAULT_MOVE_THRESHOLD, diff_scenes
    from sgplan.scene.load import load_scene

    _fields(r, {"scene", "old", "move_threshold"})
    new = load_scene(_path(r, "scene"))
    old = s.in_force.current().scene if "old" not in r else load_scene(_path(r, "old"))
    return {"diff": diff_scenes(old, new, r.get("move_threshold", DEFAULT_MOVE_THRESHOLD)).to_json()}


def _op_info(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, set())
    return {"scene": None if s.world is None else s.in_force.counts(), "plans": list(s.plans), "max_plans": s.max_plans,
            "invalid": [rid for rid, held in s.plans.items() if not held.valid],
            "problem": None if s.world is None or s.world.problem is None else s.world.problem.name}


def _op_shutdown(s: Session, r: Mapping[str, Any]) -> dict[str, Any]:
    _fields(r, set())
    s.close()
    return {"shutdown": True}


def _dispatch(session: Session, request: Mapping[str, Any]) -> dict[str, Any]:
    op = request.get("op")
    if op not in OPS:
        raise InputError(f"unknown op {str(op)[:40]!r} (expected one of {', '.join(OPS)})")
    return OPS[op](session, request)


OPS: dict[str, Callable[[Session, Mapping[str, Any]], dict[str, Any]]] = {
    "load": _op_load, "update": _op_update, "solve": _op_solve, "repair": _op_repair, "validate": _op_validate, "diff": _op_diff, "info": _op_info,
    "shutdown": _op_shutdown}


def error_answer(rid: Any, exit_code: int, message: str) -> dict[str, Any]:
    """An error answer: the request's id (when it has a usable one), the exit code, one line."""
    usable = rid if isinstance(rid, (str, int)) and not isinstance(rid, bool) else None
    return {"id": usable, "ok": False, "exit_code": exit_code, "message": " ".join(message.split())[:2000]}


def _check_id(rid: Any) -> RequestId:
    if rid is not None and (isinstance(rid, bool) or not isinstance(rid, (str, int))):
        raise InputError(f"id must be a string or an integer, got {str(rid)[:40]}")
    return rid  # type: ignore[no-any-return]


def _fields(r: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(r) - allowed - {"id", "op"})
    if unknown:
        raise InputError(f"{r.get('op')}: unknown field {unknown[0]!r}" + (f" (known: {', '.join(sorted(allowed))})" if allowed else ""))


def _xy(v: Any, what: str) -> tuple[float, float]:
    from sgplan.scene.native import MAX_COORD

    if not (isinstance(v, list) and len(v) == 2 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and abs(c) <= MAX_COORD for c in v)):  # NaN fails too
        raise InputError(f"{what} must be [x, y], two finite numbers, got {str(v)[:40]}")
    return (float(v[0]), float(v[1]))


def _path(r: Mapping[str, Any], key: str) -> str:
    v = r[key]
    if not isinstance(v, str) or not v or "\0" in v:
        raise InputError(f"{r.get('op')}: {key} must be a file path")
    return v


__all__ = ["Session", "HeldPlan", "HeldPlans", "World", "OPS", "error_answer"]
