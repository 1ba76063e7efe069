"""The motion level's per-scene structures, owned by the caller and reused across solves.

Building the integer place graph and the piece graph's scene part (which places meet, which
objects cut which places) costs more than a whole solve on a large map should.
None of it depends on the goal, so a caller that solves many goals on one scene (a benchmark,
a robot that replans) builds one `SceneContext` and passes it to every solve; the pieces and
crossings it computes for one goal's queries serve the next goal's too.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import TypeVar

from sgplan.errors import InputError
from sgplan.motion.pieces import FreePieces
from sgplan.motion.places import PlaceIndex
from sgplan.space import Robot
from sgplan.scene.model import SceneGraph

T = TypeVar("T")


class SceneContext:
    """PlaceIndex and FreePieces of one scene for one robot body, each built on first use.

    Only the robot's radius and height shape these structures, so problems that differ in the
    robot's start (or ranges) share a context. `around`: what each of them is built inside; the
    library touches no process-wide state, the command line passes its collector policy
    (`sgplan.collector.kept_build`).
    """

    def __init__(self, scene: SceneGraph, robot: Robot,
                 around: Callable[[], contextlib.AbstractContextManager[object]] = contextlib.nullcontext) -> None:
        self.scene = scene
        self.robot = robot
        self.around = around
        self._index: PlaceIndex | None = None
        self._pieces: FreePieces | None = None
        self._kept: dict[str, object] = {}
        self._places_only: set[str] = set()  # kept entries that depend on the places alone

    @property
    def index(self) -> PlaceIndex:
        if self._index is None:
            with self.around():
                self._index = PlaceIndex(self.scene)
        return self._index

    @property
    def pieces(self) -> FreePieces:
        if self._pieces is None:
            index = self.index
            with self.around():
                self._pieces = FreePieces(index, self.robot)
        return self._pieces

    def kept(self, key: str, build: Callable[[], T], *, places_only: bool = False) -> T:
        """What `build` makes of this scene and body, built once: a stage above motion (the
        verifier's indexes) keeps its own read-only structures here without this module
        knowing them. `places_only`: it depends on the places alone, and `updated` keeps it
        when only objects change."""
        if key not in self._kept:
            self._kept[key] = build()
            if places_only:
                self._places_only.add(key)
        return self._kept[key]  # type: ignore[return-value]

    def updated(self, scene: SceneGraph) -> SceneContext:
        """A context for `scene`, a later version of this one's. When only objects and places'
        flags changed (the shapes are shared: `SceneGraph.with_objects` and `with_place_flags`,
        which `apply_changes` uses), the place index, the piece graph of every place no change
        touches and the places-only kept entries carry over (sgplan.motion.incremental);
        otherwise it is built afresh on first use."""
        from sgplan.motion.incremental import changed_objects, flipped_places, same_shapes, updated_pieces

        new = SceneContext(scene, self.robot, self.around)
        if self._index is None or not same_shapes(self.scene, scene):
            return new
        flipped = flipped_places(self.scene, scene)
        new._index = self._index.with_traversable(scene)
        if self._pieces is not None:
            pieces = self._pieces.with_traversable(new._index, flipped)
            new._pieces = updated_pieces(pieces, new._index, changed_objects(self.scene, scene))
        new._kept = {k: self._kept[k] for k in self._places_only}
        new._places_only = set(self._places_only)
        return new

    def fits(self, scene: SceneGraph, robot: Robot) -> bool:
        return scene is self.scene and (robot.radius, robot.height) == (self.robot.radius, self.robot.height)

    def check(self, scene: SceneGraph, robot: Robot) -> SceneContext:
        """This context, if it was built for `scene` and a robot of the same body."""
        if not self.fits(scene, robot):
            raise InputError("the scene context was built for another scene or robot body")
        return self
