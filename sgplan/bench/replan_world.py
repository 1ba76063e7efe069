"""The start of a replanning episode: the scene the robot knows, the places it does not know yet,
its start and its goal, all reproducible from the map and the seed.

Places appear in two ways. On mp3d the map grows along the real robot trajectory its AGENTS layer
holds (1,445 poses, read with spark_dsg): the robot knows the places within `SENSOR_RANGE_M` of
the poses so far, and each `new-places` event moves it `POSES_PER_EVENT` poses on. On the other
maps a stretch of the shortest place path to the goal is held back at the start (the robot plans
a detour) and appears later: a shorter way opens.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Point

from sgplan.bench.replan_events import Event, Rigid, object_record, place_record
from sgplan.errors import InputError
from sgplan.goals import And, format_goal, object_at, safe, visited
from sgplan.problem import Problem, Robot
from sgplan.scene import searches
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]
SENSOR_RANGE_M = 2.0  # mp3d: places whose centre lies this close to a pose so far are known
POSES_PER_EVENT = 250
TRAJECTORY_MAP = "mp3d"
RETRIEVAL_EVERY = 3  # every third seed asks to move an object, on these maps:
RETRIEVAL_MAPS = ("office", "city", "b45")  # (mp3d's standing objects mostly cover their places)


@dataclass(frozen=True)
class Reserve:
    """What the robot does not know yet: `full` is the whole scene; `known` the place ids in force."""

    full: SceneGraph
    known: frozenset[str]
    withheld: tuple[str, ...] = ()  # places held back, all revealed by one event
    poses: tuple[XY, ...] = ()  # mp3d: the trajectory
    pose_index: int = 0  # the poses seen so far
    frame: Rigid | None = None  # loop closures since the start: `full`'s frame to the scene's

    def next_places(self) -> tuple[str, ...]:
        if self.poses:
            seen = _places_near(self.full, self.poses[: min(len(self.poses), self.pose_index + POSES_PER_EVENT)])
            return tuple(sorted(seen - self.known))
        return tuple(p for p in self.withheld if p not in self.known)

    def moved_on(self, revealed: Iterable[str]) -> Reserve:
        index = min(len(self.poses), self.pose_index + POSES_PER_EVENT) if self.poses else 0
        return replace(self, known=self.known | frozenset(revealed), pose_index=index)

    def after(self, t: Rigid) -> Reserve:
        return replace(self, frame=t if self.frame is None else _compose(self.frame, t))


def _compose(first: Rigid, then: Rigid) -> Rigid:
    """One Rigid doing `first` then `then` (about the first's centre)."""
    c0 = first.centre
    moved = then.apply(first.apply(c0))
    return Rigid(first.theta + then.theta, (moved[0] - c0[0], moved[1] - c0[1]), c0)


def reveal(res: Reserve, scene: SceneGraph, gone: Iterable[str] = (), robot: tuple[XY, float] | None = None) -> tuple[Event, Reserve] | None:
    """The `new-places` event: the next places of `res` added to `scene` with their edges to
    what is known and their objects (none the episode saw disappear, none on the robot: `robot`
    is where it stands and its radius), in the scene's frame."""
    new = [p for p in res.next_places() if p not in scene.place_index]
    if not new:
        return None
    full, have, added = res.full, set(scene.place_index) | set(new), set(new)
    places = [_place_rec(full.place_index[p], res.frame) for p in new]
    edges = [[a, b] for a, b in full.edges if (a in added or b in added) and a in have and b in have]
    skip = set(gone) | set(scene.object_index)
    if robot is not None:  # perception does not see an object where the robot stands
        here = Point(robot[0])
        skip |= {o.id for o in full.objects if o.place in added and _on(o, res.frame, here, robot[1])}
    objects = [_object_rec(o, res.frame) for o in full.objects if o.place in added and o.id not in skip]
    changes = {"places": {"add": places}, "edges": {"add": edges}, **({"objects": {"add": objects}} if objects else {})}
    return Event("new-places", changes=changes, note=f"{len(new)} places"), res.moved_on(new)


def _on(o: Any, t: Rigid | None, here: Point, radius: float) -> bool:
    """Whether object `o` (moved by `t`) may reach within the robot's clearance of `here`
    (its footprint's farthest corner counted from its position), plus 0.3 m."""
    xy = o.xy if t is None else t.apply(o.xy)
    extent = 0.0 if o.footprint is None else max(math.dist(o.xy, c) for c in o.footprint)
    return Point(xy).distance(here) < o.clearance(radius) + extent + 0.3


def _place_rec(p: Any, t: Rigid | None) -> dict[str, Any]:
    if t is None:
        return place_record(p)
    import shapely

    return place_record(p, polygon=shapely.transform(p.polygon, t.coords))


def _object_rec(o: Any, t: Rigid | None) -> dict[str, Any]:
    if t is None:
        return object_record(o)
    xy = t.apply(o.xy)
    fp = None if o.footprint is None else tuple(t.apply(c) for c in o.footprint)
    return object_record(replace(o, position=(xy[0], xy[1], o.position[2]), footprint=fp))


def subscene(full: SceneGraph, ids: Iterable[str]) -> SceneGraph:
    """The places `ids` of `full`, the edges between them and the objects standing on them."""
    keep = set(ids)
    places = [p for p in full.places if p.id in keep]
    edges = tuple((a, b) for a, b in full.edges if a in keep and b in keep)
    objects = [o for o in full.objects if (o.place in keep) or (o.place is None and full.place_at(*o.xy) is None)]
    return SceneGraph.assemble(full.name, places, edges, objects, full.regions, dict(full.metadata))


# --- the trajectory (mp3d's AGENTS layer) --------------------------------------------------
def trajectory(path: str | Path) -> tuple[XY, ...]:
    """The (x, y) of the agent poses of a Spark-DSG file, in time order."""
    from sgplan.scene.hydra import read_dsg

    graph = read_dsg(path)
    if not graph.has_layer("AGENTS"):
        raise InputError(f"{path}: no AGENTS layer (no robot trajectory to grow the map along)")
    nodes = [n for lp in graph.layer_partitions if lp.id == graph.get_layer_id("AGENTS") for n in lp.nodes]
    nodes.sort(key=lambda n: (n.id.category, n.id.category_id))
    return tuple((float(n.attributes.position[0]), float(n.attributes.position[1])) for n in nodes)


def _places_near(scene: SceneGraph, poses: Sequence[XY]) -> set[str]:
    if not poses:
        return set()
    c = np.array([p.centroid for p in scene.places])
    q = np.asarray(poses)[:: max(1, len(poses) // 400)]  # every few poses: they are ~0.1 m apart
    d2 = ((c[:, None, :] - q[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return {p.id for p, d in zip(scene.places, d2.tolist()) if d <= SENSOR_RANGE_M ** 2}


# --- hops and goals ------------------------------------------------------------------------
def hops_from(scene: SceneGraph, start: str, limit: int) -> dict[str, int]:
    """Traversable places within `limit` place-graph hops of `start`, with their hop count."""
    g = scene.place_graph
    ids = g.ids
    return {ids[i]: d for i, d in searches.hops(g.walk, g.pos[start], limit).items()}


def hop_path(scene: SceneGraph, start: str, target: str, banned: frozenset[str] = frozenset()) -> list[str]:
    """A fewest-hops place path from start to target avoiding `banned` ([] if none)."""
    g = scene.place_graph
    found = searches.fewest_steps(g.walk, g.pos[start], g.pos[target], {g.pos[p] for p in banned if p in g.pos})
    return [] if found is None else [g.ids[i] for i in found]


def held_back(scene: SceneGraph, start: str, targets: Sequence[str], protect: frozenset[str]) -> tuple[str, ...]:
    """A stretch of the fewest-hops path to the last target (alone, or with the places beside
    it) whose absence leaves every target reachable but the last one at least two hops farther:
    the robot detours, and the stretch appearing later opens a shorter way."""
    path = hop_path(scene, start, targets[-1])
    n = len(path)
    for lo, hi in ((n // 3, 2 * n // 3), (n // 2 - 1, n // 2 + 1)):
        core = [p for p in path[max(1, lo):min(n - 1, hi)] if p not in protect]
        band = {nb for p in core for nb in scene.adjacency[p]} - set(path[:max(1, lo)]) - set(path[min(n - 1, hi):]) - protect
        for cut in (frozenset(core), frozenset(core) | band):
            if cut and all(hop_path(scene, start, t, cut) for t in targets) \
                    and len(hop_path(scene, start, targets[-1], cut)) >= n + 2:
                return tuple(sorted(cut))
    return ()


@dataclass(frozen=True)
class Start:
    """An episode's first problem and what it holds back."""

    problem: Problem
    reserve: Reserve
    kind: str  # inspection | retrieval


def episode_start(map_name: str, base: Problem, seed: int, poses: tuple[XY, ...] = ()) -> Start | None:
    """The episode of `seed` on `base` (the map's problem); None when the draw gives no goal."""
    rng = np.random.default_rng(seed)
    full = base.scene
    known: frozenset[str] = frozenset(p.id for p in full.places)
    index = 0
    if poses:
        index = int(rng.integers(len(poses) // 4, len(poses) // 2))
        known = frozenset(_places_near(full, poses[:index]))
    scene = full if not poses else subscene(full, known)
    start = _start_point(scene, base, rng, poses[index - 1] if poses else None)
    if start is None:
        return None
    retrieval = seed % RETRIEVAL_EVERY == 1 and map_name in RETRIEVAL_MAPS
    made = _goal(scene, base, start, rng, retrieval)
    if made is None:
        return None
    goal, targets, named = made
    here = scene.place_at(*start)
    assert here is not None  # _start_point checked it
    withheld = () if poses else held_back(full, here.id, targets, named | _object_places(full, base, named))
    if withheld:
        scene = subscene(full, known - set(withheld))
    prob = _problem(base, scene, start, goal, retrieval, map_name, seed)
    return Start(prob, Reserve(full, frozenset(p.id for p in scene.places), withheld, poses, index), "retrieval" if retrieval else "inspection")


def _object_places(full: SceneGraph, base: Problem, named: frozenset[str]) -> frozenset[str]:
    """Places under the goal's objects and the suspicious ones: never held back."""
    ids = set(named) | set(base.suspicious)
    return frozenset(o.place for o in full.objects if o.id in ids and o.place)


def _problem(base: Problem, scene: SceneGraph, start: XY, goal: str, retrieval: bool, map_name: str, seed: int) -> Problem:
    from sgplan.bench.realcases import standing_objects

    robot = replace(base.robot, start=(start[0], start[1], 0.0))
    sus = {o: h for o, h in base.suspicious.items() if o in scene.object_index}
    movable = standing_objects(scene) if retrieval else ()
    return Problem(scene=scene, robot=robot, goal=goal, suspicious=sus, domain="retrieval" if retrieval else "inspection",
                   movable=movable, name=f"{map_name}-replan-{seed}")


def _start_point(scene: SceneGraph, base: Problem, rng: np.random.Generator, pose: XY | None) -> XY | None:
    """A place centroid clear of every object and hazard (by 0.5 m more): on mp3d the nearest
    such to the pose the robot has reached, else a random place's (tried one by one, not all
    of them tested first)."""
    from sgplan.motion.freespace import point_free

    places = [p for p in scene.places if p.traversable]
    if pose is not None:  # mp3d: where the robot is on its trajectory, when it is clear
        order = sorted(range(len(places)), key=lambda k: math.dist(places[k].centroid, pose))[:200]
    else:
        order = rng.permutation(len(places)).tolist()[:200]
    hazards = {o: h + 0.5 for o, h in base.suspicious.items() if o in scene.object_index}
    for k in order:
        p = places[k]
        if scene.place_at(*p.centroid) is p and point_free(scene, base.robot, p.centroid, hazards=hazards):
            return p.centroid
    return None


def _goal(scene: SceneGraph, base: Problem, start: XY, rng: np.random.Generator,
          retrieval: bool) -> tuple[str, list[str], frozenset[str]] | None:
    """(goal, the places it sends the robot to, the ids it names): two places 8-40 hops away and
    a suspicious object to inspect, or an object to bring 1-4 hops away and a place to visit."""
    here = scene.place_at(*start)
    assert here is not None
    depth = hops_from(scene, here.id, 40)
    far = sorted(p for p, d in depth.items() if d >= 8) or sorted(p for p, d in depth.items() if d >= 2)
    if len(far) < 2:
        return None
    a, b = (far[i] for i in rng.choice(len(far), size=2, replace=False).tolist())
    if retrieval:
        return _retrieval_goal(scene, depth, rng, b)
    near = sorted(o for o in base.suspicious if o in scene.object_index and scene.object_index[o].place in depth)
    lits = [visited(a), visited(b)] + ([safe(near[int(rng.integers(len(near)))])] if near else [])
    return format_goal(And(tuple(lits))), [a, b], frozenset([a, b, *near])


def _retrieval_goal(scene: SceneGraph, depth: dict[str, int], rng: np.random.Generator,
                    b: str) -> tuple[str, list[str], frozenset[str]] | None:
    from sgplan.bench.realcases import standing_objects

    objs = sorted(o for o in standing_objects(scene) if scene.object_index[o].place in depth
                  and not scene.objects_intersecting(Point(scene.object_index[o].xy), 0.0)[1:])
    if not objs:
        return None
    obj = objs[int(rng.integers(len(objs)))]
    home = scene.place_at(*scene.object_index[obj].xy)
    assert home is not None  # standing_objects checked it
    dest = sorted(p for p, d in hops_from(scene, home.id, 4).items() if d >= 1) or [home.id]
    p = dest[int(rng.integers(len(dest)))]
    return format_goal(And((object_at(obj, p), visited(b)))), [p, b], frozenset([obj, p, b])
