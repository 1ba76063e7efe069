"""A second, independent check of a solved plan with plain shapely, for the QA scripts.

It shares no geometry code with `sgplan.verify` or `sgplan.motion` (only the file readers and
the goal evaluator): free space is the union of the traversable place polygons near the path,
objects are their footprints (or disks) grown by the robot radius where they stand at that step,
hazards are disks around suspicious objects not yet inspected, and a place is visited when the
path reaches into its interior. It is coarser than the verifier on purpose (contact within
`SLACK` is allowed), so a plan it rejects that the verifier accepts is worth a look. The mesh
layer is not modelled: plans on problems with a mesh are checked without it.

    check(plan, problem) -> None (agrees the plan is valid) or one line saying what is wrong
"""

from __future__ import annotations

import math
from typing import Any

import shapely
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry

SLACK = 1e-4  # metres of contact or overshoot tolerated (the verifier's default is 1e-6)


def _clearance(obj: Any, xy: tuple[float, float], robot: Any) -> BaseGeometry:
    """The region the robot's centre must stay out of for `obj` standing at `xy`."""
    if obj.footprint:
        dx, dy = xy[0] - obj.position[0], xy[1] - obj.position[1]
        return shapely.Polygon([(x + dx, y + dy) for x, y in obj.footprint]).buffer(robot.radius)
    return Point(xy).buffer(obj.radius + robot.radius, 64)


def _extent(obj: Any) -> float:
    """How far the object reaches from its position."""
    pts = obj.footprint or ()
    return max([obj.radius, *(math.dist(q, obj.position[:2]) for q in pts)])


def _blocks(obj: Any, robot: Any) -> bool:
    return obj.z_range is None or obj.z_range[0] < robot.height


class _World:
    def __init__(self, problem: Any) -> None:
        self.p = problem
        self.scene = problem.scene
        self.polys = [pl.polygon for pl in self.scene.places]
        self.tree = shapely.STRtree(self.polys)
        self.pos = {o.id: tuple(o.position[:2]) for o in self.scene.objects}
        self.held: str | None = None
        self.safe: set[str] = set()
        self.visited: set[str] = set()
        self.reported = False
        self.at = tuple(problem.robot.start[:2])

    def free_violation(self, geom: BaseGeometry) -> str | None:
        near = [self.polys[i] for i in self.tree.query(geom.buffer(1.0)).tolist() if self.scene.places[i].traversable]
        outside = geom.difference(shapely.union_all(near).buffer(SLACK)) if near else geom
        if outside.length > 10 * SLACK or (isinstance(geom, Point) and not outside.is_empty):
            return f"leaves traversable space near {outside.representative_point()}"
        robot = self.p.robot
        for o in self.scene.objects:
            if o.id == self.held or not _blocks(o, robot):
                continue
            if geom.distance(Point(self.pos[o.id])) > _extent(o) + robot.radius + SLACK:
                continue
            if geom.intersects(_clearance(o, self.pos[o.id], robot).buffer(-SLACK)):
                return f"comes within the robot radius of object {o.id}"
        for o, h in self.p.suspicious.items():
            if o not in self.safe and o != self.held and geom.intersects(Point(self.pos[o]).buffer(h - SLACK, 64)):
                return f"enters the hazard disk of {o}"
        return None

    def visit(self, geom: BaseGeometry) -> None:
        for i in self.tree.query(geom, predicate="intersects").tolist():
            inner = self.polys[i].buffer(-SLACK)
            if inner.is_empty or geom.intersects(inner):
                self.visited.add(self.scene.places[i].id)

    def step(self, m: Any) -> str | None:
        kind = type(m).__name__
        if kind == "FollowPath":
            pts = [tuple(q) for q in m.path]
            if math.dist(pts[0], self.at) > SLACK:
                return f"path starts at {pts[0]}, robot at {self.at}"
            geom = LineString(pts) if len(pts) > 1 else Point(pts[0])
            bad = self.free_violation(geom)
            self.visit(geom)
            self.at = pts[-1]
            return bad
        if kind == "InspectObject":
            if math.dist(self.at, self.pos[m.object]) > self.p.robot.inspect_range + SLACK:
                return f"inspects {m.object} from too far"
            self.safe.add(m.object)
        elif kind == "Pick":
            if self.held is not None or math.dist(self.at, self.pos[m.object]) > self.p.robot.reach + SLACK:
                return f"cannot pick {m.object}"
            self.held = m.object
        elif kind == "PlaceObject":
            if self.held != m.object or math.dist(self.at, tuple(m.position)) > self.p.robot.reach + SLACK:
                return f"cannot place {m.object}"
            self.pos[m.object] = tuple(m.position)
            self.held = None
        elif kind == "Report":
            self.reported = self.reported or any(
                self.scene.place_index[h].polygon.buffer(SLACK).contains(Point(self.at)) for h in self.p.home)
        return None

    def atoms(self) -> set[Any]:
        from sgplan.goals import object_at, reported, safe, visited

        out = {visited(p) for p in self.visited} | {safe(o) for o in self.safe}
        for o, xy in self.pos.items():
            if o != self.held:
                for i in self.tree.query(Point(xy), predicate="intersects").tolist():
                    out.add(object_at(o, self.scene.places[i].id))
        return out | ({reported()} if self.reported else set())


def check(plan: Any, problem: Any) -> str | None:
    """None when the plan stays in free space and meets the goal, else what is wrong."""
    from sgplan.goals import evaluate, read_goal

    w = _World(problem)
    w.visit(Point(w.at))
    for k, m in enumerate(plan.motion):
        bad = w.step(m)
        if bad:
            return f"step {k} ({type(m).__name__}): {bad}"
    if not evaluate(read_goal(problem.goal, problem.scene, problem.suspicious), w.atoms()):
        return "goal not satisfied on the final state"
    return None
