"""The state of one skeleton being bound (`sgplan.solve.refine`): what stays fixed while it is
bound (`Binding`), the world after the actions so far (`World`), one move and the candidates it
has left (`Move`), and what the refinement found out on the way (`Findings`)."""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sgplan.compile import CompiledTask, PoseSymbol
from sgplan.motion.streams import PoseCover
from sgplan.plan import MotionStep
from sgplan.problem import Problem
from sgplan.solve.together import Together
from sgplan.task import GroundAction

XY = tuple[float, float]


@dataclass(frozen=True)
class Binding:
    """What one refinement works on: the skeleton, its task and problem, and its sampling rules."""

    skeleton: tuple[GroundAction, ...]
    task: CompiledTask
    problem: Problem
    forbidden: frozenset[str]
    samples: int  # candidate values per optimistic pose occurrence
    rng: random.Random
    regions: dict[tuple, Any]  # pose regions per scene state (`streams`), kept across skeletons
    firm: frozenset[str] = frozenset()  # see `RefineOptions.firm`
    last: bool = False  # see `RefineOptions.last`

    def together(self) -> Together:
        return Together(self.problem, self.task, self.skeleton, self.forbidden, self.regions, self.firm)

    def action_target(self, act: GroundAction) -> str:
        """The name of the pose a move action drives to (or any action's target argument)."""
        return arg(act, self.task.action(act.name).target)


@dataclass(frozen=True)
class World:
    """What the actions so far changed: inspected objects, the held one, the ones put down."""

    safe: frozenset[str] = frozenset()
    held: str | None = None
    placed: tuple[tuple[str, XY], ...] = ()  # moved objects at their new positions

    @property
    def carried(self) -> frozenset[str]:
        """Objects no longer at their scene position (the motion planner ignores them there)."""
        return frozenset([o for o, _ in self.placed] + ([self.held] if self.held else []))

    @property
    def placed_at(self) -> dict[str, XY]:
        return dict(self.placed)

    @property
    def held_set(self) -> frozenset[str]:
        return frozenset([self.held] if self.held else [])


@dataclass
class Move:
    """One move of the skeleton being bound: the state before it and the candidates left."""

    index: int
    here: XY
    world: World
    steps: tuple[MotionStep, ...]
    places: tuple[str, ...]
    action: GroundAction
    target: PoseSymbol
    hazards: Mapping[str, float]
    candidates: list[XY]
    tried: int = 0
    moved: bool = False  # some candidate motion succeeded (the failure, if any, came later)
    blockers: set[str] = field(default_factory=set)


@dataclass
class Findings:
    """What a refinement learnt so far; frozen into its `RefineOutcome` at the end."""

    new_objects: set[str] = field(default_factory=set)
    blocks: set[tuple[str, str, str]] = field(default_factory=set)
    failed: set[tuple[str, str]] = field(default_factory=set)
    outside: set[tuple[str, str]] = field(default_factory=set)  # motions blocked by objects not in the task
    no_pose: dict[str, PoseCover] = field(default_factory=dict)
    ends: dict[tuple[str, str], tuple[XY, XY]] = field(default_factory=dict)  # a failed motion's last query
    reason: str = ""
    uncertain: bool = False
    crowded: bool = False  # a pose had no candidate where objects put down earlier stand
    clash: bool = False  # objects the skeleton puts into one place do not all fit (`Together.choose`): stop
    clash_why: str = ""


def arg(act: GroundAction, position: int | None) -> str:
    assert position is not None, f"{act.name} has no such argument"
    return act.args[position]
