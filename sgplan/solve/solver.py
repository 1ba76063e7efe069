"""The tri-level planner with the incremental object solver (the paper's Algorithm 1).

compile (relaxed by default) → skeletons from Fast Downward → refinement with place search and
OMPL → on failure the next skeleton, or new facts learnt from the motion level (blocking objects,
failed motions) and a new task. Every plan is verified on the full scene before it is returned.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from sgplan.compile import CompiledTask, Feedback, compile_problem
from sgplan.compile.prune import static_goal_values
from sgplan.errors import InputError, PlannerError
from sgplan.goals import Atom, Formula, atoms_of, format_goal, read_goal, substitute
from sgplan.motion import MotionPlanner, MotionResult, SceneContext
from sgplan.motion.streams import free_part
from sgplan.plan import Action, MotionStep, Plan
from sgplan.problem import Problem
from sgplan.solve.consistency import forbidden_places
from sgplan.solve.reachability import reachable_goal
from sgplan.solve.refine import RefineOptions, RefineOutcome, refine
from sgplan.task import GroundAction, PlannerConfig, PlannerStatus, TaskPlanner, iter_skeletons
from sgplan.verify import start_visits, verify_plan

OBJECT_MODES = ("incremental", "all", "goal")
Progress = Callable[[str], None]


@dataclass(frozen=True)
class SolveOptions:
    encoding: str = "relaxed"  # relaxed | direct | auto (sgplan.solve.auto chooses before planning)
    objects: str | tuple[str, ...] = "incremental"  # a mode or an explicit id list
    time_limit: float = 60.0
    seed: int = 0
    search: str = "lama-first"
    planner_time_limit: float = 30.0  # per Fast Downward call, capped by what is left of time_limit
    max_skeletons: int = 5  # per compiled task, before giving up on it
    distinct: str = "actions"  # how skeletons of one task differ (sgplan.task.DISTINCT)
    samples: int = 3  # per optimistic pose, first try
    max_samples: int = 12  # adaptive: doubled up to this before a skeleton's motions are given up
    motion_budget: int = 60
    ompl_time: float = 1.0
    state_space: str = "rv2"
    driver: Path | None = None  # Fast Downward driver; None: the one from up-fast-downward


@dataclass(frozen=True)
class SolveResult:
    plan: Plan
    task: CompiledTask | None
    place_path: tuple[str, ...] = ()


@dataclass
class _Stats:
    # Running totals; written once into the plan's stats.
    encoding: str = ""  # the one planned with (what `auto` chose)
    planner_calls: int = 0
    skeletons_tried: int = 0
    tasks_compiled: int = 0
    objects_added: list[str] = field(default_factory=list)
    motion_calls: int = 0
    ompl_calls: int = 0
    time_compile: float = 0.0
    time_task: float = 0.0
    time_mid: float = 0.0
    time_low: float = 0.0
    time_refine: float = 0.0
    time_verify: float = 0.0
    failures: list[str] = field(default_factory=list)

    def as_dict(self, total: float, task: CompiledTask | None) -> dict[str, Any]:
        return {
            "encoding": self.encoding,
            "time_total": round(total, 4),
            "time_compile": round(self.time_compile, 4),
            "time_task": round(self.time_task, 4),
            "time_refine": round(self.time_refine, 4),
            "time_mid": round(self.time_mid, 4),
            "time_low": round(self.time_low, 4),
            "time_verify": round(self.time_verify, 4),
            "planner_calls": self.planner_calls,
            "skeletons_tried": self.skeletons_tried,
            "tasks_compiled": self.tasks_compiled,
            "objects_added": list(self.objects_added),
            "motion_calls": self.motion_calls,
            "ompl_calls": self.ompl_calls,
            "kept_places": len(task.places) if task else 0,
            "kept_objects": len(task.objects) if task else 0,
            "failures": self.failures[-5:],
        }


def _symbolic_final_state(skeleton: Sequence[GroundAction], task: CompiledTask, problem: Problem) -> tuple[set[Atom], set[str]]:
    """Atoms (over scene ids) the skeleton makes true, and the places it names as parameters."""
    true: set[Atom] = {Atom("VisitedPlace", (problem.start_place.id,))}
    # ObjectAtPlace of a fixed object keeps its scene value; a movable one's changes with pick/place
    true |= {a for a, v in static_goal_values(task.goal, problem).items() if v}
    true |= {a for a, v in static_goal_values(task.goal, problem, initially=True).items() if v}
    params: set[str] = set()
    for act in skeleton:
        spec = task.action(act.name)
        arg = lambda pos: task.symbols.scene_id(act.args[pos])  # noqa: E731
        if spec.visits is not None:
            true.add(Atom("VisitedPlace", (arg(spec.visits),)))
            params.add(arg(spec.visits))
        if spec.effect == "inspect" and spec.object is not None:
            true.add(Atom("Safe", (arg(spec.object),)))
        if spec.effect == "report":
            true.add(Atom("Reported", ()))
        if spec.place is not None:
            params.add(arg(spec.place))
        if spec.carries == "take" and spec.object is not None:
            true = {a for a in true if not (a.pred == "ObjectAtPlace" and a.args[0] == arg(spec.object))}
        if spec.carries == "release" and spec.object is not None and spec.object_place is not None:
            true.add(Atom("ObjectAtPlace", (arg(spec.object), arg(spec.object_place))))
    return true, params


def _visited_at_start(problem: Problem) -> dict[Atom, bool]:
    """Every place the verifier counts as visited at time 0 (overlapping places, a start on a
    shared boundary), not only the start place the task level starts in."""
    return {Atom("VisitedPlace", (p,)): True for p in start_visits(problem.scene, problem.robot.start_xy)}


def _covered(problem: Problem, goal: Formula) -> dict[Atom, bool]:
    """The goal's places that fixed objects (and the mesh) cover entirely, as never visited: the
    robot's centre can never enter them, and a skeleton through one would only fail to refine,
    at every sample count, before the next clause is tried."""
    scene, robot = problem.scene, problem.robot
    out: dict[Atom, bool] = {}
    for a in atoms_of(goal):
        if a.pred != "VisitedPlace":
            continue
        poly = scene.place_index[a.args[0]].polygon
        crowded = scene.objects_intersecting(poly, robot.radius) or len(scene.mesh_obstacles)
        if crowded and free_part(scene, robot, poly, carried=frozenset(problem.movable)).is_empty:
            out[a] = False
    return out


def _actions(skeleton: Sequence[GroundAction], task: CompiledTask) -> tuple[Action, ...]:
    # Fast Downward lower-cases names; the plan spells them as the domain file does.
    return tuple(Action(task.action(a.name).name, tuple(a.args)) for a in skeleton)


def solve(
    problem: Problem, options: SolveOptions = SolveOptions(), progress: Progress | None = None,
    task_planner: TaskPlanner | None = None, context: SceneContext | None = None,
) -> SolveResult:
    """Solve `problem`; the returned plan's status is solved, infeasible or timeout.

    ``task_planner``: the Fast Downward worker pool to use (a benchmark shares one over many solves);
    without it the solve starts its own and closes it before returning. ``context``: the motion
    level's structures of the problem's scene (`SceneContext`), kept by a caller that solves
    several goals on one scene; without it the solve builds what it needs and drops it after.
    """
    if task_planner is None:
        with TaskPlanner() as own:
            own.prestart()  # the worker starts up while the goal is checked and the task compiled
            return solve(problem, options, progress, own, context)
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    deadline = t0 + options.time_limit
    original = read_goal(problem.goal, problem.scene, problem.suspicious)
    if options.encoding == "auto":
        from sgplan.solve.auto import choose_encoding

        options = replace(options, encoding=choose_encoding(problem, original))
    if isinstance(options.objects, str) and options.objects not in OBJECT_MODES:
        raise InputError(f"objects must be one of {', '.join(OBJECT_MODES)} or a list of object ids, got {options.objects!r}")
    mode = options.objects if isinstance(options.objects, str) else "explicit"
    base_objects: str | Sequence[str] = {"incremental": "goal", "goal": "goal", "all": "all"}.get(mode, options.objects)  # type: ignore[arg-type]
    planner = MotionPlanner(problem.scene, problem.robot, seed=options.seed, ompl_time=options.ompl_time,
                            state_space=options.state_space, context=context)
    stats = _Stats(encoding=options.encoding)
    motion_cache: dict[tuple, MotionResult] = {}  # every motion planned in this solve, failures too
    feedback = Feedback()
    task: CompiledTask | None = None

    def finish(status: str, message: str, skeleton: Sequence[GroundAction] = (), motion: Sequence[MotionStep] = (), places: Sequence[str] = ()) -> SolveResult:
        plan = Plan(
            status=status,
            actions=_actions(skeleton, task) if task is not None and skeleton else (),
            motion=tuple(motion),
            stats=stats.as_dict(time.perf_counter() - t0, task),
            message=message,
        )
        return SolveResult(plan=plan, task=task, place_path=tuple(places))

    at_start = substitute(original, {**_covered(problem, original), **_visited_at_start(problem)})
    if at_start is False:
        return finish("infeasible", "no plan: every goal clause avoids a place whose interior holds the start "
                                    "or asks to visit a place that fixed objects cover")
    if at_start is True and verify_plan(Plan(status="solved"), problem).valid:
        return finish("solved", "the goal holds at the start: nothing to do")
    reachable = reachable_goal(original if at_start is True else at_start, problem.scene, problem.start_place.id)
    if reachable is None:
        return finish("infeasible", "no plan: every goal clause asks to reach a place that only avoided places lead to")
    goal: Formula = reachable
    # The task level plans for the reachable clauses; plans are still verified on the full goal.
    planned = problem if goal is original else replace(problem, goal=format_goal(goal))

    while True:
        if time.perf_counter() >= deadline:
            return finish("timeout", f"time limit of {options.time_limit:g} s reached")
        tc = time.perf_counter()
        task = compile_problem(planned, options.encoding, objects=base_objects, feedback=feedback)
        stats.time_compile += time.perf_counter() - tc
        stats.tasks_compiled += 1
        say(f"task {stats.tasks_compiled}: {len(task.places)} places, {len(task.objects)} objects ({options.encoding})")
        learnt: Feedback | None = None
        config = PlannerConfig(search=options.search, time_limit=options.planner_time_limit, driver=options.driver)
        skeletons = iter_skeletons(task.domain_pddl, task.problem_pddl, config, max_skeletons=options.max_skeletons,
                                   planner=task_planner, budget=lambda: deadline - time.perf_counter(), distinct=options.distinct)
        for res in skeletons:
            if res.commands:  # a call was made (not "no time left")
                stats.planner_calls += 1
            stats.time_task += res.wall_time
            if res.status == PlannerStatus.TIMEOUT:
                return finish("timeout", f"time limit reached at the task level ({res.message})")
            if res.status == PlannerStatus.UNSOLVABLE:
                break
            if res.status == PlannerStatus.INCOMPLETE:
                stats.failures.append(f"the task planner gave up without a plan ({res.message})")
                break
            if res.status != PlannerStatus.SOLVED or res.plan is None:
                raise PlannerError(res.message)
            skeleton = tuple(res.plan)
            stats.skeletons_tried += 1
            say(f"skeleton {stats.skeletons_tried}: {len(skeleton)} actions; refining")
            true, params = _symbolic_final_state(skeleton, task, problem)
            forbidden = forbidden_places(goal, true, params)
            if forbidden is None:
                stats.failures.append(f"skeleton {stats.skeletons_tried} does not reach the goal symbolically")
                continue
            outcome = _refine_adaptively(skeleton, task, problem, planner, forbidden, options, stats, deadline, say, motion_cache)
            if outcome.motion is not None:
                tv = time.perf_counter()
                candidate = Plan(status="solved", actions=_actions(skeleton, task), motion=outcome.motion)
                verdict = verify_plan(candidate, problem)
                stats.time_verify += time.perf_counter() - tv
                if verdict.valid:
                    return finish("solved", "plan verified on the full scene", skeleton, outcome.motion, outcome.place_path)
                stats.failures.append(f"skeleton {stats.skeletons_tried} refined but failed verification: {verdict.violation}")
                continue
            stats.failures.append(f"skeleton {stats.skeletons_tried}: {outcome.reason}")
            learnt = _learn(feedback, outcome, task, mode, options.encoding, stats)
            if learnt is not None:
                break
            if time.perf_counter() >= deadline:
                return finish("timeout", f"time limit of {options.time_limit:g} s reached")
        if learnt is None:
            rest = frozenset([*problem.suspicious, *problem.movable]) - set(task.objects)
            if mode == "incremental" and rest:
                # Stuck with nothing to blame: the paper's solver ends with every object in the
                # task, so a blocker the motion level could not name still gets its chance.
                say(f"no progress: adding the {len(rest)} remaining suspicious or movable objects")
                stats.objects_added.extend(sorted(rest))
                feedback = feedback.merge(Feedback(objects=rest))
                continue
            why = stats.failures[-1] if stats.failures else "the task planner proved the task unsolvable"
            return finish("infeasible", f"no plan: {why}")
        feedback = learnt


def _refine_adaptively(
    skeleton: tuple[GroundAction, ...], task: CompiledTask, problem: Problem, planner: MotionPlanner,
    forbidden: frozenset[str], options: SolveOptions, stats: _Stats, deadline: float, say: Progress,
    cache: dict[tuple, MotionResult],
) -> RefineOutcome:
    """Refine one skeleton, as PDDLStream's adaptive algorithm: a failure with nothing to blame
    that came from sampling or planning time (not geometry) is retried with more samples before
    the skeleton's motions are given up."""
    samples = options.samples
    while True:
        outcome = refine(
            skeleton, task, problem, planner, forbidden,
            RefineOptions(samples=samples, budget=options.motion_budget * samples // options.samples,
                          seed=options.seed + 7919 * stats.skeletons_tried + samples, deadline=deadline),
            cache=cache,
        )
        stats.motion_calls += outcome.motion_calls
        stats.ompl_calls += outcome.ompl_calls
        stats.time_mid += outcome.time_mid
        stats.time_low += outcome.time_low
        stats.time_refine += outcome.time_total
        done = outcome.motion is not None or outcome.new_objects or outcome.blocks or not outcome.uncertain
        if done or samples * 2 > options.max_samples or time.perf_counter() >= deadline:
            return outcome
        samples *= 2
        say(f"skeleton {stats.skeletons_tried}: retrying with {samples} samples per pose")


def _learn(feedback: Feedback, outcome: RefineOutcome, task: CompiledTask, mode: str, encoding: str, stats: _Stats) -> Feedback | None:
    """New facts for the next task, or None when the motion level taught nothing new."""
    add: frozenset[str] = frozenset()
    if mode == "incremental":
        add = outcome.new_objects - set(task.objects) - feedback.objects
    allowed = set(task.objects) | add  # a Blocks fact brings its object into the task
    # Free space is the same in both directions at one step, so a hazard that blocks q1 -> q2
    # blocks q2 -> q1 too.
    blocks = {(o, a, b) for o, a, b in outcome.blocks if o in allowed}
    blocks = (blocks | {(o, b, a) for o, a, b in blocks}) - feedback.blocks
    failed = outcome.failed_motions
    if mode != "incremental" and encoding == "relaxed":
        # Objects may not join the task: a motion they block is simply not available.
        failed = failed | outcome.blocked_outside
    failed = failed - feedback.failed_motions
    if not (add or blocks or failed):
        return None
    stats.objects_added.extend(sorted(add))
    return feedback.merge(Feedback(objects=add, blocks=frozenset(blocks), failed_motions=failed))
