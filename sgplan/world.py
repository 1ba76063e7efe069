"""The scene a session holds in force (`sgplan.session`): loaded from a problem or a scene file,
changed by updates (a new snapshot or `changes`), with the motion context built for it and what a
request leaves out. An update of places or objects goes through `SceneInForce.update`, the one
place that moves the scene, the loaded problem, the defaults and the context together."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from sgplan.affects import on_scene
from sgplan.errors import InputError
from sgplan.motion.context import SceneContext
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph
from sgplan.solve.batch import PROBLEM_FIELDS, BatchDefaults, GoalLine, line_problem
from sgplan.solve import SolveOptions


@dataclass(frozen=True)
class World:
    """The scene in force and what a request leaves out (the loaded problem's fields, or a bare
    scene's: then a solve must give its start and goal)."""

    scene: SceneGraph
    defaults: BatchDefaults
    problem: Problem | None = None  # the loaded problem, on `scene`, while it still fits it


class SceneInForce:
    """The session's scene (`world`, None before a load) and its motion context (`context`,
    built on first use, carried over an update of objects)."""

    def __init__(self, options: SolveOptions) -> None:
        self.options = options
        self.world: World | None = None
        self.context: SceneContext | None = None

    def current(self) -> World:
        if self.world is None:
            raise InputError("no scene loaded: send a load request first")
        return self.world

    def load_problem(self, path: str | Path) -> Problem:
        """Hold this problem's scene; its fields become what later solves leave out."""
        from sgplan.problem import load_problem

        problem = load_problem(path)
        self.world = World(problem.scene, BatchDefaults.of_problem(problem, self.options), problem)
        self.context = None
        return problem

    def load_scene(self, path: str | Path) -> SceneGraph:
        """Hold this scene; later solves must give their start and goal."""
        from sgplan.scene.load import load_scene

        scene = load_scene(path)
        fields = {"scene": scene, "scene_path": Path(path).resolve(), "name": Path(path).stem}
        self.world = World(scene, BatchDefaults(fields, {}, self.options))
        self.context = None
        return scene

    def update(self, scene: str | Path | SceneGraph | None = None, changes: Any = None) -> tuple[SceneGraph, SceneGraph]:
        """Put a new snapshot (a path or a scene) or `changes` in force: the scene before and after."""
        from sgplan.scene.changes import apply_changes

        old = self.current().scene
        new = apply_changes(old, changes) if changes is not None else _snapshot(scene, old)
        self._put(new)
        return old, new

    def _put(self, new: SceneGraph) -> None:
        """`new` in force: the defaults and the loaded problem moved onto it."""
        w = self.current()
        defaults = replace(w.defaults, problem={**w.defaults.problem, "scene": new})
        try:
            problem = None if w.problem is None else on_scene(w.problem, new)
        except InputError:  # the loaded problem no longer fits (its start is blocked): requests must say more
            problem = None
        self.world = World(new, defaults, problem)
        self.context = None if self.context is None else self.context.updated(new)

    def context_for(self, problem: Problem, scene: SceneGraph) -> SceneContext | None:
        """The held context for `problem` on `scene` when the scene is the one in force (built, or
        rebuilt for another robot body, on first use); None for another scene."""
        try:
            on = on_scene(problem, scene) if scene is not problem.scene else problem
        except InputError:  # the problem no longer fits the scene: its verdict needs no context
            return None
        if self.world is None or on.scene is not self.world.scene:
            return None
        if self.context is None or not self.context.fits(on.scene, on.robot):
            self.context = SceneContext(on.scene, on.robot)
        return self.context

    def problem_file(self, path: str | Path) -> Problem:
        """A problem file read on the scene in force (its own scene, loaded and held, if none is)."""
        from sgplan.problem import load_problem

        if self.world is None:
            return self.load_problem(path)
        return load_problem(path, scene=self.world.scene)

    def request_problem(self, problem: str | Path | Problem | None, fields: dict[str, Any]) -> Problem:
        """The problem a request names: a Problem, a file on the scene in force, or the loaded
        problem (or the defaults) with the request's problem fields."""
        if isinstance(problem, Problem):
            return problem
        if problem is not None:
            return self.problem_file(problem)
        w = self.current()
        problem_fields = {k: v for k, v in fields.items() if k in PROBLEM_FIELDS}
        if not problem_fields and w.problem is not None:
            return w.problem
        return line_problem(GoalLine(0, 0, problem_fields), w.defaults)

    def counts(self) -> dict[str, Any]:
        """The sizes of the scene in force."""
        s = self.current().scene
        return {"name": s.name, "places": len(s.places), "edges": len(s.edges), "objects": len(s.objects), "regions": len(s.regions)}


def _snapshot(scene: str | Path | SceneGraph | None, old: SceneGraph) -> SceneGraph:
    from sgplan.scene.changes import carried_over
    from sgplan.scene.load import load_scene

    new = scene if isinstance(scene, SceneGraph) else load_scene(scene)  # type: ignore[arg-type]
    if old.mesh_obstacles and not new.mesh_obstacles:
        new = new.with_mesh_obstacles(old.mesh_obstacles)
    return carried_over(old, new)  # only objects changed: the held context carries over
