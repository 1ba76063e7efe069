"""A solve's state in small typed parts (`sgplan.solve.solver`): what it was asked (`Setting`,
frozen), what it is doing for a time-out to report (`Doing`), how hard it tries (`Effort`), its
running totals (`Stats`) and what the motion level taught it (`Knowledge`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from sgplan.compile import CompiledTask, Feedback
from sgplan.compile.costs import RouteCosts
from sgplan.goals import Formula
from sgplan.motion import MotionPlanner, MotionResult
from sgplan.motion.blocking import separated
from sgplan.motion.streams import PoseCover
from sgplan.problem import Problem
from sgplan.solve.explain import Reason
from sgplan.solve.learn import Classes, Learnt, add_counts, blocked_reasons, no_pose_reasons
from sgplan.choices import SolveOptions
from sgplan.task import TaskPlanner

XY = tuple[float, float]
Progress = Callable[[str], None]


@dataclass(frozen=True)
class Setting:
    """What one solve was asked, and what it built for it before the first task."""

    problem: Problem
    options: SolveOptions
    say: Progress
    task_planner: TaskPlanner | None  # None: no planner call (`refine_skeleton`)
    planner: MotionPlanner
    t0: float
    original: Formula  # the goal as the problem states it
    route: RouteCosts  # drive estimates, shared by the solve's tasks
    # Every motion planned in this solve, failures too, and the pose regions per scene state
    # (`sgplan.motion.regions`): caches the refinements of all its skeletons share.
    motion_cache: dict[tuple, MotionResult] = field(default_factory=dict)
    region_cache: dict[tuple, Any] = field(default_factory=dict)

    @property
    def deadline(self) -> float:
        return self.t0 + self.options.time_limit

    @property
    def mode(self) -> str:
        """How objects join the tasks: incremental, goal, all, or explicit (a list)."""
        return self.options.objects if isinstance(self.options.objects, str) else "explicit"

    @property
    def base_objects(self) -> Any:
        """The objects every task of this solve has (the feedback adds the others)."""
        return {"incremental": "goal", "goal": "goal", "all": "all"}.get(self.mode, self.options.objects)


@dataclass
class Doing:
    """What the solve is doing now, for a time-out to report."""

    what: str = "checking the goal before planning"
    clause: int | None = None  # the goal clause the skeleton being refined satisfies
    places: tuple[str, ...] = ()  # that skeleton's place parameters


@dataclass
class Effort:
    """How hard each task is tried: both grow when a task's skeletons taught nothing."""

    max_skeletons: int
    samples: int


@dataclass
class Stats:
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


@dataclass
class Knowledge:
    """What the motion level taught the solve: the facts of the next task and their proofs."""

    problem: Problem
    mode: str
    classes: Classes
    feedback: Feedback = field(default_factory=Feedback)
    proofs: set[tuple[str, str]] = field(default_factory=set)  # moves shown impossible with only fixed obstacles
    covers: dict[str, PoseCover] = field(default_factory=dict)  # poses without a free spot, and why
    firm: set[str] = field(default_factory=set)  # poses whose guesses were given up: refinement guesses no more on them
    ends: dict[tuple[str, str], tuple[XY, XY]] = field(default_factory=dict)  # failed moves' end points

    def take(self, learnt: Learnt, stats: Stats) -> None:
        stats.objects_added.extend(sorted(learnt.feedback.objects))
        stats.facts_learnt = add_counts(stats.facts_learnt, learnt)
        self.proofs |= learnt.proofs
        self.feedback = self.feedback.merge(learnt.feedback)

    def reasons(self, task: CompiledTask | None) -> list[Reason]:
        """What the motion level proved: poses without a free spot, moves without a trajectory."""
        if task is None:
            return []
        return [*no_pose_reasons(self.problem, task, self.covers), *blocked_reasons(self.classes, task, self.proofs, self.ends)]

    def drop_guessed_moves(self, task: CompiledTask) -> bool:
        """Forget the failed moves learnt without a proof (a failed move with nothing to blame and
        no fixed-only cut between its poses proves nothing: several hazards together, or
        sampling): the next task may use them again. Whether there were any."""
        moves = self._guessed_moves(task)
        if moves:
            self.feedback = replace(self.feedback, failed_motions=self.feedback.failed_motions - moves)
        return bool(moves)

    def _guessed_moves(self, task: CompiledTask) -> frozenset[tuple[str, str]]:
        """The failed moves learnt without a proof: their poses are not cut apart by the fixed
        obstacles. With the objects fixed by the mode (goal, a list), a move that objects outside the
        task block is unavailable by that mode's rule, so none is a guess there."""
        failed = self.feedback.failed_motions
        if not (self.problem.suspicious or self.problem.movable):
            return frozenset()  # only fixed obstacles: nothing could join the task and open the way
        if not failed or self.mode not in ("incremental", "all"):
            return frozenset()
        proved = set(self.proofs)
        if self.classes.usable:
            proved |= separated(self.classes.labels(task, None))
        return failed - proved

    def drop_guessed_poses(self) -> bool:
        """A pose the sampler gave up on may still have a spot, so a proof with it is no proof:
        the next task plans with those poses again (and samples them anew when it uses them).
        Whether there were any."""
        guessed = frozenset(q for q, c in self.covers.items() if c.sampled) & self.feedback.dead_poses
        if guessed:
            self.feedback = replace(self.feedback, dead_poses=self.feedback.dead_poses - guessed)
            self.firm |= guessed
        return bool(guessed)
