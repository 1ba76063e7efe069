"""The tri-level planner with the incremental object solver (the paper's Algorithm 1).

compile (relaxed by default) → skeletons from Fast Downward → refinement with place search and
OMPL → on failure the next skeleton, or new facts learnt from the motion level (blocking objects,
failed motions) and a new task. Every plan is verified on the full scene before it is returned.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from sgplan.compile import CompiledTask, Feedback, compile_problem
from sgplan.compile.names import decode
from sgplan.compile.actions import apply_goal_effect
from sgplan.compile.costs import RouteCosts
from sgplan.compile.prune import static_goal_values
from sgplan.errors import InputError, PlannerError, PlannerTimeout
from sgplan.goals import Atom, Clauses, Formula, format_goal, read_goal, visited
from sgplan.motion import MotionPlanner, MotionResult, SceneContext
from sgplan.motion.blocking import separated
from sgplan.motion.streams import PoseCover
from sgplan.plan import Action, MotionStep, Plan, path_length
from sgplan.problem import Problem
from sgplan.solve.consistency import forbidden_places
from sgplan.solve.explain import Reason, Timeout, clause_of, dnf, learnt_facts
from sgplan.solve.narrow import Narrowed, narrow
from sgplan.solve.options import OBJECT_MODES, SolveOptions
from sgplan.solve.learn import Classes, Learnt, add_counts, blocked_reasons, learn, no_pose_reasons
from sgplan.solve.reachability import check_goal, progress_values
from sgplan.solve.refine import RefineOptions, RefineOutcome, refine
from sgplan.task import GroundAction, PlannerConfig, PlannerResult, PlannerStatus, TaskPlanner, iter_skeletons
from sgplan.task.search import search_plan
from sgplan.verify import verify_plan

XY = tuple[float, float]
Progress = Callable[[str], None]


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
    facts_learnt: dict[str, int] = field(default_factory=dict)  # kind -> facts added to the tasks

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
            "facts_learnt": dict(sorted(self.facts_learnt.items())),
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
    true: set[Atom] = {visited(problem.start_place.id)}
    # ObjectAtPlace of a fixed object keeps its scene value; a movable one's changes with pick/place
    true |= {a for a, v in static_goal_values(task.goal, problem).items() if v}
    true |= {a for a, v in static_goal_values(task.goal, problem, initially=True).items() if v}
    true |= set(progress_values(problem))  # what is already done holds whatever the plan does
    params: set[str] = set()
    for act in skeleton:
        spec = task.action(act.name)
        arg = lambda pos: task.symbols.scene_id(act.args[pos])  # noqa: E731
        true = apply_goal_effect(true, spec, arg)
        params |= {arg(pos) for pos in (spec.visits, spec.place) if pos is not None}
    return true, params


def _quality(motion: Sequence[MotionStep], found: PlannerResult | None) -> dict[str, Any]:
    """How far the plan drives (metres), its skeleton's cost under the task's action costs, and
    whether the search proved that skeleton optimal for its task."""
    cost = found.cost if found is not None else None
    return {"path_length": round(path_length(motion), 3), "plan_cost": None if cost is None else int(cost),
            "cost_optimal": bool(found is not None and found.optimal)}


def _actions(skeleton: Sequence[GroundAction], task: CompiledTask) -> tuple[Action, ...]:
    # Fast Downward lower-cases names; the plan spells them as the domain file does.
    return tuple(Action(task.action(a.name).name, tuple(a.args)) for a in skeleton)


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
    return _Run(problem, options, progress or (lambda _msg: None), task_planner, planner, t0, original, first=tuple(first))


@dataclass
class _Run:
    """The mutable state of one solve: the tasks compiled so far, what they learnt, the stats."""

    problem: Problem
    options: SolveOptions
    say: Progress
    task_planner: TaskPlanner | None  # None: no planner call (`refine_skeleton`)
    planner: MotionPlanner
    t0: float
    original: Formula
    goal: Formula = True
    stats: _Stats = field(default_factory=_Stats)
    motion_cache: dict[tuple, MotionResult] = field(default_factory=dict)  # every motion planned in this solve, failures too
    region_cache: dict[tuple, Any] = field(default_factory=dict)  # pose regions per scene state (`sgplan.motion.regions`)
    feedback: Feedback = field(default_factory=Feedback)
    task: CompiledTask | None = None
    classes: Classes | None = None
    proofs: set[tuple[str, str]] = field(default_factory=set)  # moves shown impossible with only fixed obstacles
    covers: dict[str, PoseCover] = field(default_factory=dict)  # poses without a free spot, and why
    firm: set[str] = field(default_factory=set)  # poses whose guesses were given up: refinement guesses no more on them
    ends: dict[tuple[str, str], tuple[XY, XY]] = field(default_factory=dict)  # failed moves' end points
    max_skeletons: int = 0  # per task, grown when a task's skeletons taught nothing
    doing: str = "checking the goal before planning"  # what a time-out reports
    clause: int | None = None  # the goal clause the skeleton being refined satisfies, for a time-out
    places: tuple[str, ...] = ()  # that skeleton's place parameters
    dropped: tuple[Reason, ...] = ()  # why the goal clauses dropped before planning cannot hold
    terms: Clauses | None = None  # the goal's DNF, which numbers the clauses reasons name
    samples: int = 0
    narrowed: Narrowed | None = None  # the goal clauses the task level plans for (set by search)
    first: tuple[Action, ...] = ()  # a skeleton to refine before the task planner's (`solve`'s `first`)

    def __post_init__(self) -> None:
        if self.first:  # the objects it acts on join the first task, so that its symbols exist there
            named = {_object_of(a) for act in self.first for a in act.args}
            self.feedback = Feedback(objects=frozenset(o for o in named if o in self.problem.scene.object_index))
        self.deadline = self.t0 + self.options.time_limit
        self.mode = self.options.objects if isinstance(self.options.objects, str) else "explicit"
        self.stats.encoding = self.options.encoding
        self.classes = Classes(self.problem)
        self.max_skeletons, self.samples = self.options.max_skeletons, self.options.samples
        self.route = RouteCosts(self.problem.scene, self.planner.index, self.deadline)  # drive estimates, shared by the solve's tasks

    def finish(self, status: str, message: str, skeleton: Sequence[GroundAction] = (), motion: Sequence[MotionStep] = (),
               places: Sequence[str] = (), why: Sequence[Reason] = (), found: PlannerResult | None = None) -> SolveResult:
        task = self.task
        plan = Plan(
            status=status,
            actions=_actions(skeleton, task) if task is not None and skeleton else (),
            motion=tuple(motion),
            stats={**self.stats.as_dict(time.perf_counter() - self.t0, task), **_quality(motion, found)},
            message=message,
            explanation=() if status == "solved" else tuple(dict.fromkeys([*why, *self.learnt_reasons(), *self.dropped])),
        )
        return SolveResult(plan=plan, task=task, place_path=tuple(places))

    def learnt_reasons(self) -> list[Reason]:
        """What the motion level proved: poses without a free spot, moves without a trajectory."""
        if self.task is None or self.classes is None:
            return []
        return [*no_pose_reasons(self.problem, self.task, self.covers), *blocked_reasons(self.classes, self.task, self.proofs, self.ends)]

    def timeout(self, message: str) -> SolveResult:
        objects = self.task.objects if self.task else ()
        return self.finish("timeout", message, why=[Timeout(self.doing, self.clause, places=self.places, objects=objects, message=message)])

    def before_planning(self) -> SolveResult | None:
        """Simplify the goal with what holds before any planner call; a result when that decides it."""
        checked = check_goal(self.problem, self.original)
        self.dropped = checked.reasons
        if checked.goal is None:
            return self.finish("infeasible", f"no plan: {checked.message}")
        if checked.at_start and verify_plan(Plan(status="solved"), self.problem, context=self.planner.context).valid:
            return self.finish("solved", "the goal holds at the start: nothing to do")
        self.goal = checked.goal
        self.terms = dnf(self.original)
        return None

    def search(self) -> SolveResult:
        """Compile, plan, refine, learn, until a plan verifies, the task is proved unsolvable or time runs out."""
        base_objects = self.base_objects
        self.narrowed = narrow(self.goal, self.problem, self.options.width)
        while True:
            planned = self.planned()
            self.doing = f"compiling task {self.stats.tasks_compiled + 1}"
            # A task works on every clause at once: one to name only when the goal has one.
            self.clause, self.places = (0 if self.terms is not None and len(self.terms) == 1 else None), ()
            if time.perf_counter() >= self.deadline:
                return self.timeout(f"time limit of {self.options.time_limit:g} s reached")
            try:
                task = self.compiled(planned, base_objects)
            except PlannerTimeout as e:  # the drive estimates of a huge task outlasted the limit
                return self.timeout(str(e))
            got = self.one_task(task)
            if isinstance(got, SolveResult):
                return got
            if isinstance(got, Learnt):
                self.take(got)
                continue
            done = self.stuck(self.task, got)
            if done is not None:
                return done

    @property
    def base_objects(self) -> Any:
        """The objects every task of this solve has (the feedback adds the others)."""
        return {"incremental": "goal", "goal": "goal", "all": "all"}.get(self.mode, self.options.objects)

    def compiled(self, planned: Problem | None = None, objects: Any = None) -> CompiledTask:
        """Compile the next task (of `planned`, by default the goal as `planned()` says)."""
        tc = time.perf_counter()
        self.task = compile_problem(planned or self.planned(), self.options.encoding, objects=objects or self.base_objects, feedback=self.feedback,
                                    route=self.route)
        self.stats.time_compile += time.perf_counter() - tc
        self.stats.tasks_compiled += 1
        self.say(f"task {self.stats.tasks_compiled}: {len(self.task.places)} places, {len(self.task.objects)} objects ({self.options.encoding})")
        return self.task

    def first_skeleton(self, task: CompiledTask) -> SolveResult | Learnt | bool | None:
        """Refine `first` on the first task (once): what `skeleton` says, or None when it does
        not fit the task (a name the task lacks, another encoding)."""
        found, self.first = _fitted(self.first, task), ()
        if found is None:
            return None
        return self.skeleton(PlannerResult(PlannerStatus.SOLVED, found, None, 0.0, (), None, "the earlier plan's skeleton"), task)

    def planned(self) -> Problem:
        """What the task level plans for: the reachable clauses, the nearest of them when there are
        many (`sgplan.solve.narrow`). Plans are still verified on the full goal."""
        goal = self.narrowed.goal if self.narrowed is not None else self.goal
        return self.problem if goal is self.original else replace(self.problem, goal=format_goal(goal))

    def widen(self) -> None:
        """The narrowed goal's task has no plan: plan again with twice the clauses."""
        assert self.narrowed is not None
        old = self.narrowed
        while self.narrowed.goal == old.goal and not self.narrowed.whole:  # each `or` keeps one more at least
            self.narrowed = narrow(self.goal, self.problem, 2 * self.narrowed.width)
        self.say(f"no plan with the nearest alternatives of the goal: planning with {self.narrowed.width}")

    def one_task(self, task: CompiledTask) -> SolveResult | Learnt | _Exhausted:
        """Skeletons of one task in turn: a result, new facts for the next task, or how it ended."""
        how = search_plan(self.options.search, self.options.encoding)
        config = PlannerConfig(search=how.search, time_limit=self.options.planner_time_limit, driver=self.options.driver,
                               optimal=how.optimal, cap=how.cap, fallback=how.fallback)
        skeletons = iter_skeletons(task.domain_pddl, task.problem_pddl, config, max_skeletons=self.max_skeletons,
                                   planner=self.task_planner, budget=lambda: self.deadline - time.perf_counter(),
                                   distinct=self.options.distinct)
        ended = _Exhausted()
        if self.first:
            got = self.first_skeleton(task)
            if isinstance(got, (SolveResult, Learnt)):
                return got
            ended = ended if got is None else replace(ended, tried=1, uncertain=got)
        self.doing = f"planning task {self.stats.tasks_compiled} ({len(task.places)} places, {len(task.objects)} objects) with Fast Downward"
        assert self.task_planner is not None
        for res in skeletons:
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
            got = self.skeleton(res, task)
            if isinstance(got, (SolveResult, Learnt)):
                return got
            ended = replace(ended, tried=ended.tried + 1, uncertain=ended.uncertain or got)
            if time.perf_counter() >= self.deadline:
                return self.timeout(f"time limit of {self.options.time_limit:g} s reached")
        return ended

    def skeleton(self, found: PlannerResult, task: CompiledTask) -> SolveResult | Learnt | bool:
        """Refine one skeleton: the verified plan, new facts, or whether its failure was uncertain."""
        stats = self.stats
        skeleton = tuple(found.plan or ())
        stats.skeletons_tried += 1
        self.say(f"skeleton {stats.skeletons_tried}: {len(skeleton)} actions; refining")
        self.doing = f"refining skeleton {stats.skeletons_tried} of task {stats.tasks_compiled} ({len(skeleton)} actions)"
        true, params = _symbolic_final_state(skeleton, task, self.problem)
        self.clause, self.places = clause_of(self.terms, true), tuple(sorted(params))
        forbidden = forbidden_places(self.goal, true, params)
        if forbidden is None:
            stats.failures.append(f"skeleton {stats.skeletons_tried} does not reach the goal symbolically")
            return False
        outcome = self.refine(skeleton, task, forbidden)
        if outcome.motion is not None:
            tv = time.perf_counter()
            candidate = Plan(status="solved", actions=_actions(skeleton, task), motion=outcome.motion)
            verdict = verify_plan(candidate, self.problem, context=self.planner.context)  # its scene index kept across goals
            stats.time_verify += time.perf_counter() - tv
            if verdict.valid:
                return self.finish("solved", "plan verified on the full scene", skeleton, outcome.motion, outcome.place_path,
                                   found=found)
            stats.failures.append(f"skeleton {stats.skeletons_tried} refined but failed verification: {verdict.violation}")
            return True
        stats.failures.append(f"skeleton {stats.skeletons_tried}: {outcome.reason}")
        self.covers.update(outcome.no_pose)
        self.ends.update(outcome.failed_ends)
        assert self.classes is not None
        learnt = learn(self.feedback, outcome, task, self.mode, self.classes)
        return outcome.uncertain if learnt is None else learnt

    def refine(self, skeleton: tuple[GroundAction, ...], task: CompiledTask, forbidden: frozenset[str]) -> RefineOutcome:
        """Refine one skeleton, as PDDLStream's adaptive algorithm: a failure with nothing to blame
        that came from sampling or planning time (not geometry) is retried with more samples before
        the skeleton's motions are given up."""
        options, stats = self.options, self.stats
        samples = self.samples
        while True:
            outcome = refine(
                skeleton, task, self.problem, self.planner, forbidden,
                RefineOptions(samples=samples, budget=options.motion_budget * samples // options.samples,
                              seed=options.seed + 7919 * stats.skeletons_tried + samples, deadline=self.deadline,
                              last=samples * 2 > options.max_samples, firm=frozenset(self.firm)),
                cache=self.motion_cache, regions=self.region_cache,
            )
            stats.motion_calls += outcome.motion_calls
            stats.ompl_calls += outcome.ompl_calls
            stats.time_mid += outcome.time_mid
            stats.time_low += outcome.time_low
            stats.time_refine += outcome.time_total
            # A skeleton whose own put-down objects took a pose's room gets no more samples: the
            # next skeleton puts them elsewhere sooner (the retries cost a goal's 30 s on the apartment).
            done = (outcome.motion is not None or outcome.new_objects or outcome.blocks or outcome.no_pose
                    or not outcome.uncertain or outcome.crowded)
            if done or samples * 2 > options.max_samples or time.perf_counter() >= self.deadline:
                return outcome
            samples *= 2
            self.say(f"skeleton {stats.skeletons_tried}: retrying with {samples} samples per pose")

    def take(self, learnt: Learnt) -> None:
        self.stats.objects_added.extend(sorted(learnt.feedback.objects))
        self.stats.facts_learnt = add_counts(self.stats.facts_learnt, learnt)
        self.proofs |= learnt.proofs
        self.feedback = self.feedback.merge(learnt.feedback)

    def guessed_moves(self, task: CompiledTask) -> frozenset[tuple[str, str]]:
        """The failed moves learnt without a proof: their poses are not cut apart by the fixed
        obstacles. With the objects fixed by the mode (goal, a list), a move that objects outside the
        task block is unavailable by that mode's rule, so none is a guess there."""
        failed = self.feedback.failed_motions
        if not (self.problem.suspicious or self.problem.movable):
            return frozenset()  # only fixed obstacles: nothing could join the task and open the way
        if not failed or self.mode not in ("incremental", "all"):
            return frozenset()
        proved = set(self.proofs)
        if self.classes is not None and self.classes.usable:
            proved |= separated(self.classes.labels(task, None))
        return failed - proved

    def stuck(self, task: CompiledTask, ended: _Exhausted) -> SolveResult | None:
        """A task whose skeletons taught nothing new. Proved unsolvable (its first call, or every
        skeleton failing on geometry): infeasible. Otherwise no object joins that the motion level
        did not name: the next task tries more skeletons, with more samples per pose. A task of
        the nearest clauses only proves nothing about the others: the next one takes more."""
        if (ended.unsolvable or ended.gave_up) and self.narrowed is not None and not self.narrowed.whole:
            self.widen()
            return None
        moves = self.guessed_moves(task) if ended.unsolvable else frozenset()
        if moves:
            # A failed move with nothing to blame and no fixed-only cut between its poses proves
            # nothing (several hazards together, or sampling): the next task may use it again.
            self.feedback = replace(self.feedback, failed_motions=self.feedback.failed_motions - moves)
            ended = replace(ended, uncertain=True)
        guessed = frozenset(q for q, c in self.covers.items() if c.sampled) & self.feedback.dead_poses
        if ended.unsolvable and guessed:
            # A pose the sampler gave up on may still have a spot, so this proof is no proof:
            # the next task plans with those poses again (and samples them anew when it uses them).
            self.feedback = replace(self.feedback, dead_poses=self.feedback.dead_poses - guessed)
            self.firm |= guessed
            ended = replace(ended, uncertain=True)
        if ended.unsolvable and not ended.uncertain:
            why = self.stats.failures[-1] if self.stats.failures and ended.tried else "the task planner proved the task unsolvable"
            return self.finish("infeasible", f"no plan: {why}", why=[learnt_facts(self.feedback, task, f"no plan: {why}", self.proofs)])
        if ended.gave_up and not ended.tried:
            # the same task would get the same incomplete search again: no budget helps, and no proof either
            why = self.stats.failures[-1]
            return self.finish("infeasible", f"no plan: {why}", why=[learnt_facts(self.feedback, task, f"no plan: {why}", self.proofs)])
        if time.perf_counter() >= self.deadline:
            return self.timeout(f"time limit of {self.options.time_limit:g} s reached")
        self.max_skeletons *= 2
        self.samples = min(self.samples * 2, self.options.max_samples)
        self.say(f"no progress: {self.max_skeletons} skeletons per task, {self.samples} samples per pose")
        return None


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
