"""The tri-level planner with the incremental object solver (the paper's Algorithm 1).

compile (relaxed by default) → skeletons from Fast Downward → refinement with place search and
OMPL → on failure the next skeleton, or new facts learnt from the motion level (blocking objects,
failed motions) and a new task. Every plan is verified on the full scene before it is returned.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

from sgplan.compile import CompiledTask, Feedback, compile_problem
from sgplan.compile.names import decode
from sgplan.compile.costs import RouteCosts
from sgplan.errors import InputError, PlannerError, PlannerTimeout
from sgplan.goals import Clauses, Formula, format_goal, read_goal
from sgplan.motion import MotionPlanner, SceneContext
from sgplan.plan import Action, MotionStep, Plan, path_length
from sgplan.problem import Problem
from sgplan.solve.attempt import Attempt, Verified, plan_actions
from sgplan.solve.explain import Reason, Timeout, dnf, learnt_facts
from sgplan.solve.narrow import Narrowed, narrow
from sgplan.choices import OBJECT_MODES, SolveOptions
from sgplan.solve.learn import Classes, Learnt
from sgplan.solve.reachability import check_goal
from sgplan.solve.state import Doing, Effort, Knowledge, Progress, Setting, Stats
from sgplan.task import GroundAction, PlannerConfig, PlannerResult, PlannerStatus, TaskPlanner, iter_skeletons
from sgplan.task.search import search_plan
from sgplan.verify import verify_plan


@dataclass(frozen=True)
class SolveResult:
    plan: Plan
    task: CompiledTask | None
    place_path: tuple[str, ...] = ()


def solve(
    problem: Problem, options: SolveOptions = SolveOptions(), progress: Progress | None = None,
    task_planner: TaskPlanner | None = None, context: SceneContext | None = None, first: Sequence[Action] = (),
) -> SolveResult:
    """Solve `problem`; the returned plan's status is solved, infeasible or timeout.

    ``task_planner``: the Fast Downward worker pool to use (a benchmark shares one over many solves);
    without it the solve starts its own and closes it before returning. ``context``: the motion
    level's structures of the problem's scene (`SceneContext`), kept by a caller that solves
    several goals on one scene; without it the solve builds what it needs and drops it after.
    ``first``: a skeleton (PDDL actions, e.g. what an earlier plan had left to do) refined before
    the task planner's own, so that a plan close to it is found first (`sgplan.repair`).
    """
    if task_planner is None:
        with TaskPlanner() as own:
            own.prestart()  # the worker starts up while the goal is checked and the task compiled
            return solve(problem, options, progress, own, context, first)
    run = _run(problem, options, progress, task_planner, context, first)
    return run.before_planning() or run.search()


def refine_skeleton(problem: Problem, actions: Sequence[Action], options: SolveOptions = SolveOptions(),
                    context: SceneContext | None = None) -> SolveResult | None:
    """`actions` (a skeleton of an earlier task of the same domain and encoding) refined and
    verified on `problem`, with no task planner call: the solved result, or None when the skeleton
    does not fit the task compiled for `problem`, does not refine or does not verify."""
    run = _run(problem, replace(options, encoding=_encoding_of(actions, options.encoding)), None, None, context, actions)
    done = run.before_planning()
    if done is not None:
        return done if done.plan.status == "solved" else None
    got = run.first_skeleton(run.compiled())
    return got if isinstance(got, SolveResult) and got.plan.status == "solved" else None


def _encoding_of(actions: Sequence[Action], default: str) -> str:
    """The encoding whose move actions a skeleton uses (relaxed moves are named moveRelaxed*)."""
    moves = [a.name for a in actions if a.name.lower().startswith("move")]
    if not moves:
        return "relaxed" if default == "auto" else default
    return "relaxed" if moves[0].lower().startswith("moverelaxed") else "direct"


def _run(problem: Problem, options: SolveOptions, progress: Progress | None, task_planner: TaskPlanner | None,
         context: SceneContext | None, first: Sequence[Action]) -> _Run:
    t0 = time.perf_counter()
    original = read_goal(problem.goal, problem.scene, problem.suspicious)
    if options.encoding == "auto":
        from sgplan.solve.auto import choose_encoding

        options = replace(options, encoding=choose_encoding(problem, original))
    if isinstance(options.objects, str) and options.objects not in OBJECT_MODES:
        raise InputError(f"objects must be one of {', '.join(OBJECT_MODES)} or a list of object ids, got {options.objects!r}")
    planner = MotionPlanner(problem.scene, problem.robot, seed=options.seed, ompl_time=options.ompl_time,
                            state_space=options.state_space, context=context)
    route = RouteCosts(problem.scene, planner.index, t0 + options.time_limit)
    setting = Setting(problem, options, progress or (lambda _msg: None), task_planner, planner, t0, original, route)
    known = Knowledge(problem, setting.mode, Classes(problem))
    if first:  # the objects it acts on join the first task, so that its symbols exist there
        named = {_object_of(a) for act in first for a in act.args}
        known.feedback = Feedback(objects=frozenset(o for o in named if o in problem.scene.object_index))
    return _Run(setting, Stats(encoding=options.encoding), known, Effort(options.max_skeletons, options.samples), Doing(), first=tuple(first))


@dataclass
class _Run:
    """One solve: the tasks compiled in turn, each planned, its skeletons refined (`Attempt`), what
    they taught carried to the next (`Knowledge`), until a plan verifies, a proof or the time limit."""

    setting: Setting
    stats: Stats
    known: Knowledge
    effort: Effort
    doing: Doing
    goal: Formula = True
    dropped: tuple[Reason, ...] = ()  # why the goal clauses dropped before planning cannot hold
    terms: Clauses | None = None  # the goal's DNF, which numbers the clauses reasons name
    narrowed: Narrowed | None = None  # the goal clauses the task level plans for (set by search)
    task: CompiledTask | None = None
    first: tuple[Action, ...] = ()  # a skeleton to refine before the task planner's (`solve`'s `first`)

    def __post_init__(self) -> None:
        self.attempt = Attempt(self.setting, self.stats, self.known, self.effort, self.doing)  # the parts each skeleton reads and adds to

    def finish(self, status: str, message: str, skeleton: Sequence[GroundAction] = (), motion: Sequence[MotionStep] = (),
               places: Sequence[str] = (), why: Sequence[Reason] = (), found: PlannerResult | None = None) -> SolveResult:
        task = self.task
        plan = Plan(
            status=status,
            actions=plan_actions(skeleton, task) if task is not None and skeleton else (),
            motion=tuple(motion),
            stats={**self.stats.as_dict(time.perf_counter() - self.setting.t0, task), **_quality(motion, found)},
            message=message,
            explanation=() if status == "solved" else tuple(dict.fromkeys([*why, *self.known.reasons(task), *self.dropped])),
        )
        return SolveResult(plan=plan, task=task, place_path=tuple(places))

    def solved(self, got: Verified) -> SolveResult:
        o = got.outcome
        assert o.motion is not None
        return self.finish("solved", "plan verified on the full scene", got.skeleton, o.motion, o.place_path, found=got.found)

    def timeout(self, message: str) -> SolveResult:
        objects = self.task.objects if self.task else ()
        d = self.doing
        return self.finish("timeout", message, why=[Timeout(d.what, d.clause, places=d.places, objects=objects, message=message)])

    def out_of_time(self) -> SolveResult | None:
        if time.perf_counter() >= self.setting.deadline:
            return self.timeout(f"time limit of {self.setting.options.time_limit:g} s reached")
        return None

    def before_planning(self) -> SolveResult | None:
        """Simplify the goal with what holds before any planner call; a result when that decides it."""
        checked = check_goal(self.setting.problem, self.setting.original)
        self.dropped = checked.reasons
        if checked.goal is None:
            return self.finish("infeasible", f"no plan: {checked.message}")
        if checked.at_start and verify_plan(Plan(status="solved"), self.setting.problem, context=self.setting.planner.context).valid:
            return self.finish("solved", "the goal holds at the start: nothing to do")
        self.goal = checked.goal
        self.terms = dnf(self.setting.original)
        return None

    def search(self) -> SolveResult:
        """Compile, plan, refine, learn, until a plan verifies, the task is proved unsolvable or time runs out."""
        self.narrowed = narrow(self.goal, self.setting.problem, self.setting.options.width)
        while True:
            doing = self.doing
            doing.what = f"compiling task {self.stats.tasks_compiled + 1}"
            # A task works on every clause at once: one to name only when the goal has one.
            doing.clause, doing.places = (0 if self.terms is not None and len(self.terms) == 1 else None), ()
            late = self.out_of_time()
            if late is not None:
                return late
            try:
                task = self.compiled()
            except PlannerTimeout as e:  # the drive estimates of a huge task outlasted the limit
                return self.timeout(str(e))
            got = self.one_task(task)
            if isinstance(got, SolveResult):
                return got
            if isinstance(got, Learnt):
                self.known.take(got, self.stats)
                continue
            done = self.stuck(task, got)
            if done is not None:
                return done

    def compiled(self) -> CompiledTask:
        """Compile the next task, of the goal as `planned()` says."""
        tc = time.perf_counter()
        encoding = self.setting.options.encoding
        self.task = compile_problem(self.planned(), encoding, objects=self.setting.base_objects, feedback=self.known.feedback,
                                    route=self.setting.route)
        self.stats.time_compile += time.perf_counter() - tc
        self.stats.tasks_compiled += 1
        self.setting.say(f"task {self.stats.tasks_compiled}: {len(self.task.places)} places, {len(self.task.objects)} objects ({encoding})")
        return self.task

    def first_skeleton(self, task: CompiledTask) -> SolveResult | Learnt | bool | None:
        """Refine `first` on the first task (once): what `skeleton` says, or None when it does
        not fit the task (a name the task lacks, another encoding)."""
        found, self.first = _fitted(self.first, task), ()
        if found is None:
            return None
        return self.skeleton(PlannerResult(PlannerStatus.SOLVED, found, None, 0.0, (), None, "the earlier plan's skeleton"), task)

    def skeleton(self, found: PlannerResult, task: CompiledTask) -> SolveResult | Learnt | bool:
        got = self.attempt.skeleton(found, task, self.goal, self.terms)
        return self.solved(got) if isinstance(got, Verified) else got

    def planned(self) -> Problem:
        """What the task level plans for: the reachable clauses, the nearest of them when there are
        many (`sgplan.solve.narrow`). Plans are still verified on the full goal."""
        goal = self.narrowed.goal if self.narrowed is not None else self.goal
        return self.setting.problem if goal is self.setting.original else replace(self.setting.problem, goal=format_goal(goal))

    def widen(self) -> None:
        """The narrowed goal's task has no plan: plan again with twice the clauses."""
        assert self.narrowed is not None
        old = self.narrowed
        while self.narrowed.goal == old.goal and not self.narrowed.whole:  # each `or` keeps one more at least
            self.narrowed = narrow(self.goal, self.setting.problem, 2 * self.narrowed.width)
        self.setting.say(f"no plan with the nearest alternatives of the goal: planning with {self.narrowed.width}")

    def one_task(self, task: CompiledTask) -> SolveResult | Learnt | _Exhausted:
        """Skeletons of one task in turn: a result, new facts for the next task, or how it ended."""
        ended = _Exhausted()
        if self.first:
            got = self.first_skeleton(task)
            if isinstance(got, (SolveResult, Learnt)):
                return got
            ended = ended if got is None else replace(ended, tried=1, uncertain=got)
        self.doing.what = (f"planning task {self.stats.tasks_compiled} ({len(task.places)} places, {len(task.objects)} objects)"
                                   " with Fast Downward")
        for res in _skeletons(self.setting, self.effort.max_skeletons, task):
            done = self.planner_said(res, ended)
            if done is not None:
                return done
            got = self.skeleton(res, task)
            if isinstance(got, (SolveResult, Learnt)):
                return got
            ended = replace(ended, tried=ended.tried + 1, uncertain=ended.uncertain or got)
            late = self.out_of_time()
            if late is not None:
                return late
        return ended

    def planner_said(self, res: PlannerResult, ended: _Exhausted) -> SolveResult | _Exhausted | None:
        """A task planner answer counted: None for a skeleton, else the result or how the task ended."""
        if res.commands:  # a call was made (not "no time left")
            self.stats.planner_calls += 1
        self.stats.time_task += res.wall_time
        if res.status == PlannerStatus.TIMEOUT:
            return self.timeout(f"time limit reached at the task level ({res.message})")
        if res.status == PlannerStatus.UNSOLVABLE:
            return replace(ended, unsolvable=True)
        if res.status == PlannerStatus.INCOMPLETE:
            self.stats.failures.append(f"the task planner gave up without a plan ({res.message})")
            return replace(ended, uncertain=True, gave_up=True)
        if res.status != PlannerStatus.SOLVED or res.plan is None:
            raise PlannerError(res.message)
        return None

    def stuck(self, task: CompiledTask, ended: _Exhausted) -> SolveResult | None:
        """A task whose skeletons taught nothing new. Proved unsolvable (its first call, or every
        skeleton failing on geometry): infeasible. Otherwise no object joins that the motion level
        did not name: the next task tries more skeletons, with more samples per pose. A task of
        the nearest clauses only proves nothing about the others: the next one takes more."""
        if (ended.unsolvable or ended.gave_up) and self.narrowed is not None and not self.narrowed.whole:
            self.widen()
            return None
        if ended.unsolvable and (self.known.drop_guessed_moves(task) | self.known.drop_guessed_poses()):
            ended = replace(ended, uncertain=True)
        if ended.unsolvable and not ended.uncertain:
            why = self.stats.failures[-1] if self.stats.failures and ended.tried else "the task planner proved the task unsolvable"
            return self.infeasible(task, why)
        if ended.gave_up and not ended.tried:
            # the same task would get the same incomplete search again: no budget helps, and no proof either
            return self.infeasible(task, self.stats.failures[-1])
        late = self.out_of_time()
        if late is not None:
            return late
        effort = self.effort
        effort.max_skeletons *= 2
        effort.samples = min(effort.samples * 2, self.setting.options.max_samples)
        self.setting.say(f"no progress: {effort.max_skeletons} skeletons per task, {effort.samples} samples per pose")
        return None

    def infeasible(self, task: CompiledTask, why: str) -> SolveResult:
        known = self.known
        return self.finish("infeasible", f"no plan: {why}", why=[learnt_facts(known.feedback, task, f"no plan: {why}", known.proofs)])


def _skeletons(setting: Setting, max_skeletons: int, task: CompiledTask) -> Iterator[PlannerResult]:
    """The task planner's skeletons of `task`, best first, within the solve's time."""
    options = setting.options
    how = search_plan(options.search, options.encoding)
    config = PlannerConfig(search=how.search, time_limit=options.planner_time_limit, driver=options.driver,
                           optimal=how.optimal, cap=how.cap, fallback=how.fallback)
    assert setting.task_planner is not None
    return iter_skeletons(task.domain_pddl, task.problem_pddl, config, max_skeletons=max_skeletons,
                          planner=setting.task_planner, budget=lambda: setting.deadline - time.perf_counter(), distinct=options.distinct)


def _quality(motion: Sequence[MotionStep], found: PlannerResult | None) -> dict[str, Any]:
    """How far the plan drives (metres), its skeleton's cost under the task's action costs, and
    whether the search proved that skeleton optimal for its task."""
    cost = found.cost if found is not None else None
    return {"path_length": round(path_length(motion), 3), "plan_cost": None if cost is None else int(cost),
            "cost_optimal": bool(found is not None and found.optimal)}


def _object_of(name: str) -> str | None:
    """The scene id of an object's PDDL name; None for any other name."""
    try:
        kind, scene_id = decode(name)
    except InputError:
        return None
    return scene_id if kind == "object" else None


def _fitted(actions: Sequence[Action], task: CompiledTask) -> tuple[GroundAction, ...] | None:
    """`actions` as ground actions of `task`, or None when one names an action or symbol it lacks."""
    out = []
    for a in actions:
        try:
            spec = task.action(a.name.lower())
        except InputError:
            return None
        if spec.arity != len(a.args) or not all(x in task.symbols or x.lower() == task.start_pose for x in a.args):
            return None
        out.append(GroundAction(a.name.lower(), tuple(x.lower() for x in a.args)))
    return tuple(out)


@dataclass(frozen=True)
class _Exhausted:
    """How a task's skeletons ended without a plan or new facts."""

    tried: int = 0  # skeletons refined
    unsolvable: bool = False  # the task planner found no (further) skeleton
    uncertain: bool = False  # some failure came from sampling, time or the task planner giving up
    gave_up: bool = False  # the task planner's search ended without a plan and without a proof
