"""One skeleton of a solve (`sgplan.solve.solver`): checked symbolically against the goal, refined
with PDDLStream's adaptive retries, verified on the full scene; a failure's facts learnt."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from sgplan.compile import CompiledTask
from sgplan.compile.actions import apply_goal_effect
from sgplan.compile.prune import static_goal_values
from sgplan.goals import Atom, Clauses, Formula, visited
from sgplan.plan import Action, Plan
from sgplan.problem import Problem
from sgplan.solve.consistency import forbidden_places
from sgplan.solve.explain import clause_of
from sgplan.solve.learn import Learnt, learn
from sgplan.solve.reachability import progress_values
from sgplan.solve.refine import RefineOptions, RefineOutcome, refine
from sgplan.solve.relaxation import never_free, with_never_free
from sgplan.solve.state import Doing, Effort, Knowledge, Setting, Stats
from sgplan.task import GroundAction, PlannerResult
from sgplan.verify import verify_plan


@dataclass(frozen=True)
class Verified:
    """A skeleton whose refinement verified on the full scene."""

    skeleton: tuple[GroundAction, ...]
    outcome: RefineOutcome
    found: PlannerResult


@dataclass(frozen=True)
class Attempt:
    """The parts of a solve one skeleton reads and adds to."""

    setting: Setting
    stats: Stats
    known: Knowledge
    effort: Effort
    doing: Doing

    def skeleton(self, found: PlannerResult, task: CompiledTask, goal: Formula, terms: Clauses | None) -> Verified | Learnt | bool:
        """Refine one skeleton: the verified plan, new facts, or whether its failure was uncertain."""
        stats = self.stats
        skeleton = tuple(found.plan or ())
        stats.skeletons_tried += 1
        self.setting.say(f"skeleton {stats.skeletons_tried}: {len(skeleton)} actions; refining")
        self.doing.what = f"refining skeleton {stats.skeletons_tried} of task {stats.tasks_compiled} ({len(skeleton)} actions)"
        true, params = _symbolic_final_state(skeleton, task, self.setting.problem)
        self.doing.clause, self.doing.places = clause_of(terms, true), tuple(sorted(params))
        forbidden = forbidden_places(goal, true, params)
        if forbidden is None:
            stats.failures.append(f"skeleton {stats.skeletons_tried} does not reach the goal symbolically")
            return False
        outcome = self._refine(skeleton, task, forbidden)
        if outcome.motion is not None:
            return self._verified(skeleton, task, outcome, found)
        stats.failures.append(f"skeleton {stats.skeletons_tried}: {outcome.reason}")
        outcome = with_never_free(outcome, never_free(self.setting.problem, task, self.setting.region_cache, outcome))
        known = self.known
        known.covers.update(outcome.no_pose)
        known.ends.update(outcome.failed_ends)
        learnt = learn(known.feedback, outcome, task, known.mode, known.classes)
        return outcome.uncertain if learnt is None else learnt

    def _verified(self, skeleton: tuple[GroundAction, ...], task: CompiledTask, outcome: RefineOutcome,
                  found: PlannerResult) -> Verified | bool:
        """The refined skeleton checked on the full scene; True (an uncertain failure) when it fails."""
        assert outcome.motion is not None
        tv = time.perf_counter()
        candidate = Plan(status="solved", actions=plan_actions(skeleton, task), motion=outcome.motion)
        verdict = verify_plan(candidate, self.setting.problem, context=self.setting.planner.context)  # its scene index kept across goals
        self.stats.time_verify += time.perf_counter() - tv
        if verdict.valid:
            return Verified(skeleton, outcome, found)
        self.stats.failures.append(f"skeleton {self.stats.skeletons_tried} refined but failed verification: {verdict.violation}")
        return True

    def _refine(self, skeleton: tuple[GroundAction, ...], task: CompiledTask, forbidden: frozenset[str]) -> RefineOutcome:
        """Refine one skeleton, as PDDLStream's adaptive algorithm: a failure with nothing to blame
        that came from sampling or planning time (not geometry) is retried with more samples before
        the skeleton's motions are given up."""
        setting, options, stats = self.setting, self.setting.options, self.stats
        samples = self.effort.samples
        while True:
            outcome = refine(
                skeleton, task, setting.problem, setting.planner, forbidden,
                RefineOptions(samples=samples, budget=options.motion_budget * samples // options.samples,
                              seed=options.seed + 7919 * stats.skeletons_tried + samples, deadline=setting.deadline,
                              last=samples * 2 > options.max_samples, firm=frozenset(self.known.firm)),
                cache=setting.motion_cache, regions=setting.region_cache,
            )
            self._count(outcome)
            # A skeleton whose own put-down objects took a pose's room gets no more samples: the
            # next skeleton puts them elsewhere sooner (more samples only repeat the clash).
            done = (outcome.motion is not None or outcome.new_objects or outcome.blocks or outcome.no_pose
                    or not outcome.uncertain or outcome.crowded)
            if done or samples * 2 > options.max_samples or time.perf_counter() >= setting.deadline:
                return outcome
            samples *= 2
            setting.say(f"skeleton {stats.skeletons_tried}: retrying with {samples} samples per pose")

    def _count(self, outcome: RefineOutcome) -> None:
        stats = self.stats
        stats.motion_calls += outcome.motion_calls
        stats.ompl_calls += outcome.ompl_calls
        stats.time_mid += outcome.time_mid
        stats.time_low += outcome.time_low
        stats.time_refine += outcome.time_total


def plan_actions(skeleton: Sequence[GroundAction], task: CompiledTask) -> tuple[Action, ...]:
    # Fast Downward lower-cases names; the plan spells them as the domain file does.
    return tuple(Action(task.action(a.name).name, tuple(a.args)) for a in skeleton)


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
