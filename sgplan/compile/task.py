"""The compiled planning task: PDDL text plus everything needed to map a plan back to the scene."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from sgplan.compile.actions import ActionSpec, spec_of
from sgplan.compile.names import SymbolMap
from sgplan.goals import Formula, format_goal
from sgplan.io import write_file_set

SYMBOLS_FORMAT = "sgplan-symbols/1"


@dataclass(frozen=True)
class Feedback:
    """What refinement learnt; the next compile adds it to the task."""

    objects: frozenset[str] = frozenset()  # extra scene object ids to include
    blocks: frozenset[tuple[str, str, str]] = frozenset()  # (object id, pose name, pose name)
    failed_motions: frozenset[tuple[str, str]] = frozenset()  # (pose name, pose name)
    # Whole classes: no move enters a dead pose; none enters the pose of (object, pose) while the
    # object is neither safe nor moved (it occupies every spot of that pose).
    dead_poses: frozenset[str] = frozenset()  # pose names
    pose_blockers: frozenset[tuple[str, str]] = frozenset()  # (object id, pose name)

    def merge(self, other: Feedback) -> Feedback:
        return Feedback(self.objects | other.objects, self.blocks | other.blocks, self.failed_motions | other.failed_motions,
                        self.dead_poses | other.dead_poses, self.pose_blockers | other.pose_blockers)


@dataclass(frozen=True)
class PoseSymbol:
    """An optimistic pose: the start pose, a pose somewhere in `place`, one that inspects or grasps
    `object`, or one from which `object` can be put into `place`."""

    name: str
    kind: Literal["start", "place", "inspect", "grasp", "put"]
    place: str | None = None
    object: str | None = None


def _frozen(m: Mapping[Any, Any]) -> Mapping[Any, Any]:
    return MappingProxyType(dict(m))


@dataclass(frozen=True)
class CompiledTask:
    encoding: str
    domain_pddl: str
    problem_pddl: str
    symbols: SymbolMap
    places: tuple[str, ...]  # kept place ids
    place_reasons: Mapping[str, str]  # id -> "start" | "goal" | "static:HomeBase" | "all"
    dropped_places: Mapping[str, str]  # goal places pruned, and why
    objects: tuple[str, ...]  # kept object ids
    poses: Mapping[str, PoseSymbol]  # pose name -> symbol
    goal: Formula  # the problem's goal over scene ids (what a plan must satisfy)
    goal_source: str = ""  # the goal as the problem wrote it (quantifiers over labels unexpanded)
    task_goal: Formula | bool = True  # the goal the PDDL encodes (after pruning), over scene ids
    start_pose: str = "q0"
    feedback: Feedback = field(default_factory=Feedback)
    domain: str = "inspection"

    def __post_init__(self) -> None:
        for k in ("place_reasons", "dropped_places", "poses"):
            object.__setattr__(self, k, _frozen(getattr(self, k)))

    def action(self, name: str) -> ActionSpec:
        """What the ground action `name` means (its domain and encoding are this task's)."""
        return spec_of(name, self.domain, self.encoding)

    def place_of(self, pddl_name: str) -> str:
        return self.symbols.scene_id(pddl_name, "place")

    def object_of(self, pddl_name: str) -> str:
        return self.symbols.scene_id(pddl_name, "object")

    def pose(self, pddl_name: str) -> PoseSymbol:
        from sgplan.errors import InputError

        try:
            return self.poses[pddl_name.lower()]
        except KeyError:
            raise InputError(f"PDDL name {pddl_name!r} is not a pose of the compiled task") from None

    def pose_of_place(self, place_id: str) -> str:
        return self.symbols.name("pose", place_id)

    def symbols_json(self) -> dict[str, Any]:
        return {
            "format": SYMBOLS_FORMAT,
            "domain": self.domain,
            "encoding": self.encoding,
            "symbols": self.symbols.to_json(),
            "poses": {n: {"kind": p.kind, "place": p.place, "object": p.object} for n, p in self.poses.items()},
            "start_pose": self.start_pose,
            "places": list(self.places),
            "place_reasons": dict(self.place_reasons),
            "dropped_places": dict(self.dropped_places),
            "objects": list(self.objects),
            "goal_source": self.goal_source,
            "goal": format_goal(self.goal),
            "task_goal": self.task_goal if isinstance(self.task_goal, bool) else format_goal(self.task_goal),
        }

    def write(self, directory: str | Path) -> None:
        """domain.pddl, problem.pddl and symbols.json, replaced as one set (never a new domain
        beside an old symbol map)."""
        write_file_set(directory, {
            "domain.pddl": self.domain_pddl.encode("utf-8"),
            "problem.pddl": self.problem_pddl.encode("utf-8"),
            "symbols.json": (json.dumps(self.symbols_json(), indent=1) + "\n").encode("utf-8"),
        })
