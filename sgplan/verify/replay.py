"""The replay of a plan's motion steps: the state (robot, hand, objects, safe set, visits) and
one method per kind of step, each raising `Violation` at the first rule it breaks."""

from __future__ import annotations

import math
from collections.abc import Iterator, MutableMapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.plan import FollowPath, InspectObject, Pick, PlaceObject
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph, SceneObject
from sgplan.space import MESH_PREFIX, object_obstacle, too_close
from sgplan.verify.geometry import Geometry, Segments, bulk, segment_geoms
from sgplan.verify.index import SceneIndex
from sgplan.verify.visits import by_entry, visit_order

XY = tuple[float, float]


class Violation(Exception):
    def __init__(self, step: int | None, message: str) -> None:
        super().__init__(message)
        self.step = step
        self.message = message


def fmt(p: XY) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


class Positions(MutableMapping[str, XY]):
    """Object id -> where it stands: the scene's position unless the replay moved it, read on use
    (not a dict of every object made per replay)."""

    def __init__(self, scene: SceneGraph) -> None:
        self.scene, self.moved = scene, {}

    def __getitem__(self, oid: str) -> XY:
        xy = self.moved.get(oid)
        return xy if xy is not None else self.scene.object_index[oid].xy

    def __setitem__(self, oid: str, xy: XY) -> None:
        self.moved[oid] = xy

    def __delitem__(self, oid: str) -> None:
        raise TypeError("objects are never removed from a replay")

    def __iter__(self) -> Iterator[str]:
        return (o.id for o in self.scene.objects)

    def __len__(self) -> int:
        return len(self.scene.objects)

    def __contains__(self, oid: object) -> bool:
        return oid in self.scene.object_index


@dataclass
class State:
    pos: XY
    positions: MutableMapping[str, XY]
    held: str | None = None
    safe: set[str] = field(default_factory=set)
    safe_order: list[str] = field(default_factory=list)
    visited: list[int] = field(default_factory=list)
    visited_set: set[int] = field(default_factory=set)


class Replay:
    def __init__(self, problem: Problem, tolerance: float, index: SceneIndex) -> None:
        self.problem = problem
        self.scene = problem.scene
        self.tol = tolerance
        self.R = problem.robot.radius
        self.index = index
        self.geo = Geometry(self.scene, tolerance, index)
        self.robot = problem.robot
        self.judge = True  # check free space; False: a history, replayed for what it did (`replay_steps`)
        self.only: set[int] | None = None  # without judging: the places whose visits count (None: all)
        pr = problem.progress  # the replay starts where the progress left the world
        self.state = State(pos=problem.robot.start_xy, positions=Positions(self.scene), held=pr.holding,
                           safe=set(pr.inspected), safe_order=list(pr.inspected))
        self.state.positions.update(pr.placed)
        self.moved: set[str] = set(pr.carried)  # objects whose position differs from the scene's
        self.reported = pr.reported

    # --- free space ----------------------------------------------------------------------
    def _object_hits(self, segs: list[BaseGeometry]) -> dict[int, tuple[str, float, float]]:
        """First colliding object per segment index: (object id, clearance, required)."""
        st = self.state
        hits: dict[int, tuple[str, float, float]] = {}
        arr = np.array(segs, dtype=object)
        static = self.index.obstacles  # objects at their scene positions below the robot's height, the mesh
        if static.tree is not None:
            si, oi = static.tree.query(arr, predicate="dwithin", distance=static.max_clear)
            if len(si):
                d = shapely.distance(arr[si], static.shapes[oi])
                bad = too_close(d, static.clear[oi], -self.tol)
                for s, o, dd in zip(si[bad].tolist(), oi[bad].tolist(), d[bad].tolist()):
                    ob = static.obstacles[o]
                    if ob.id in self.moved or ob.id == st.held:
                        continue
                    if s not in hits or dd < hits[s][1]:
                        hits[s] = (ob.id, dd, ob.radius)
        for oid in self.moved:  # moved objects: the same shape, at their current position
            ob = None if oid == st.held else object_obstacle(self.scene.object(oid), self.robot, st.positions[oid])
            if ob is None:
                continue
            d = shapely.distance(arr, ob.shape)
            for s in np.nonzero(too_close(d, ob.radius, -self.tol))[0].tolist():
                if s not in hits or d[s] < hits[s][1]:
                    hits[s] = (oid, float(d[s]), ob.radius)
        return hits

    def _hazard_hits(self, segs: list[BaseGeometry]) -> dict[int, tuple[str, float, float]]:
        st = self.state
        hits: dict[int, tuple[str, float, float]] = {}
        arr = np.array(segs, dtype=object)
        for oid, hz in self.problem.suspicious.items():
            if oid in st.safe or hz <= 0:
                continue
            # a held, un-inspected object carries its hazard along with the robot
            centre = st.pos if oid == st.held else st.positions[oid]
            d = shapely.distance(arr, Point(centre))
            for s in np.nonzero(too_close(d, hz, -self.tol))[0].tolist():
                if s not in hits:
                    hits[s] = (oid, float(d[s]), hz)
        return hits

    def _check_free(self, step: int, sg: Segments, what: str) -> None:
        """Raise at the first segment (lowest index) that leaves free space."""
        if not self.judge:
            return
        segs = sg.geoms
        problems = self.geo.off_places(sg)
        for s, (oid, d, need) in self._object_hits(segs).items():
            what_hit = "the mesh" if oid.startswith(MESH_PREFIX) else f"object {oid!r}"
            problems.setdefault(s, f"collides with {what_hit} (clearance {d:.3f} < {need:.3f})")
        for s, (oid, d, hz) in self._hazard_hits(segs).items():
            problems.setdefault(s, f"enters the hazard of un-inspected object {oid!r} (distance {d:.3f} < {hz:.3f})")
        if problems:
            s = min(problems)
            g = segs[s]
            if isinstance(g, Point):
                where = f"point {fmt((g.x, g.y))}"
            else:
                (ax, ay), (bx, by) = g.coords
                where = f"segment {s} {fmt((ax, ay))}->{fmt((bx, by))}"
            raise Violation(step, f"step {step} ({what}): {where} {problems[s]}")

    # --- steps ---------------------------------------------------------------------------
    def follow(self, step: int, m: FollowPath) -> None:
        st = self.state
        first = m.path[0]
        if math.dist(first, st.pos) > self.tol:
            raise Violation(step, f"step {step} (FollowPath): path starts at {fmt(first)} but the robot is at {fmt(st.pos)}")
        if not np.isfinite(np.asarray(m.path, dtype=float)).all():
            v = next(v for v in m.path if not all(math.isfinite(c) for c in v))
            raise Violation(step, f"step {step} (FollowPath): non-finite vertex {v!r}")
        if self.judge or self.only is None:
            sg = bulk(self.geo, m.path)
            self._check_free(step, sg, "FollowPath")
            new = visit_order(self.geo, sg, st.visited_set)
        else:
            new = self._visits_among(m.path, [i for i in self.only if i not in st.visited_set])
        for p in new:
            st.visited_set.add(p)
            st.visited.append(p)
        st.pos = m.path[-1]

    def _visits_among(self, path: Sequence[XY], places: list[int]) -> list[int]:
        """The places of `places` the path enters, in order of first entry, by the same test as
        every visit (`Geometry.entries`), asked only of the segments that meet each place."""
        if not places:
            return []
        geoms = segment_geoms(path)
        whole = shapely.linestrings(path) if len(path) > 1 else Point(path[0])
        hit = [i for i, ok in zip(places, shapely.intersects(self.geo.polys[places], whole).tolist()) if ok]
        pairs = [(s, i) for i in hit for s in np.nonzero(shapely.intersects(geoms, self.geo.polys[i]))[0].tolist()]
        if not pairs:
            return []
        si, pi = (np.array(v, dtype=np.int64) for v in zip(*pairs))
        return by_entry(*self.geo.entries(geoms, si, pi))

    def _object(self, step: int, kind: str, oid: str) -> None:
        if oid not in self.state.positions:
            raise Violation(step, f"step {step} ({kind}): unknown object {oid!r}")

    def inspect(self, step: int, m: InspectObject) -> None:
        st = self.state
        self._object(step, "InspectObject", m.object)
        if m.object not in self.problem.suspicious:
            raise Violation(step, f"step {step} (InspectObject): object {m.object!r} is not suspicious")
        d = math.dist(st.pos, st.positions[m.object] if m.object != st.held else st.pos)
        rng = self.problem.robot.inspect_range
        if d > rng + self.tol:
            raise Violation(step, f"step {step} (InspectObject): object {m.object!r} is {d:.3f} m away, beyond inspect_range {rng:g}")
        self._check_free(step, bulk(self.geo, [st.pos]), "InspectObject")  # e.g. a plan starting in a hazard
        if m.object not in st.safe:
            st.safe.add(m.object)
            st.safe_order.append(m.object)

    def _stands_at(self, step: int, kind: str, robot: XY | None) -> None:
        """A Pick or Place that says where the robot stands must say where it is."""
        if robot is not None and math.dist(robot, self.state.pos) > self.tol:
            raise Violation(step, f"step {step} ({kind}): robot given at {fmt(robot)} but it is at {fmt(self.state.pos)}")

    def pick(self, step: int, m: Pick) -> None:
        st = self.state
        self._object(step, "Pick", m.object)
        self._stands_at(step, "Pick", m.robot)
        if st.held is not None:
            raise Violation(step, f"step {step} (Pick): the hand already holds {st.held!r}")
        if m.object not in self.problem.movable:
            raise Violation(step, f"step {step} (Pick): object {m.object!r} is not movable")
        if m.object in self.problem.suspicious and m.object not in st.safe:
            raise Violation(step, f"step {step} (Pick): object {m.object!r} is suspicious and not inspected")
        d = math.dist(st.pos, st.positions[m.object])
        reach = self.problem.robot.reach
        if d > reach + self.tol:
            raise Violation(step, f"step {step} (Pick): object {m.object!r} is {d:.3f} m away, beyond reach {reach:g}")
        st.held = m.object
        self.moved.add(m.object)

    def place(self, step: int, m: PlaceObject) -> None:
        st = self.state
        self._object(step, "Place", m.object)
        if st.held != m.object:
            raise Violation(step, f"step {step} (Place): object {m.object!r} is not held")
        self._stands_at(step, "Place", m.robot)
        pos = m.position
        if not all(math.isfinite(c) for c in pos):
            raise Violation(step, f"step {step} (Place): non-finite position {pos!r}")
        d = math.dist(st.pos, pos)
        reach = self.problem.robot.reach
        if d > reach + self.tol:
            raise Violation(step, f"step {step} (Place): position {fmt(pos)} is {d:.3f} m away, beyond reach {reach:g}")
        obj = self.scene.object(m.object)
        if too_close(shapely.distance(obj.shape_at(pos), Point(st.pos)), obj.clearance(self.R), -self.tol):
            raise Violation(step, f"step {step} (Place): object {m.object!r} at {fmt(pos)} would overlap the robot")
        for oid, q in st.positions.items():
            if oid != m.object and _overlap(obj, pos, self.scene.object(oid), q, self.tol):
                raise Violation(step, f"step {step} (Place): object {m.object!r} at {fmt(pos)} overlaps object {oid!r}")
        area = obj.footprint_at(pos) or (Point(pos).buffer(obj.radius, 32) if obj.radius > 0 else Point(pos))
        if not self.geo.covered(area):
            raise Violation(step, f"step {step} (Place): object {m.object!r} at {fmt(pos)} is not inside traversable space")
        st.positions[m.object] = pos
        st.held = None

    def report(self, step: int) -> None:
        pos = Point(self.state.pos)
        home = [self.scene.place_index[h] for h in self.problem.home]
        if not home:
            raise Violation(step, f"step {step} (Report): the problem has no home place to report at")
        if not any(p.traversable and p.polygon.distance(pos) <= self.tol for p in home):
            names = ", ".join(self.problem.home[:5])
            raise Violation(step, f"step {step} (Report): robot at {fmt(self.state.pos)} is in no home place ({names})")
        self.reported = True

    def final_positions(self) -> dict[str, XY]:
        """Where each object stands at the end; a held object stands in no place."""
        st = self.state
        return {o: xy for o, xy in st.positions.items() if o != st.held}


def _overlap(a: SceneObject, pa: XY, b: SceneObject, pb: XY, tol: float) -> bool:
    """Whether two objects at these positions overlap by more than the tolerance."""
    if a.footprint is None and b.footprint is None:
        return math.dist(pa, pb) < a.radius + b.radius - tol
    ga = a.shape_at(pa).buffer(a.clearance(0.0) - tol)
    gb = b.shape_at(pb).buffer(b.clearance(0.0))
    return bool(ga.intersects(gb))  # an empty ga (shrunk away by the tolerance) meets nothing
