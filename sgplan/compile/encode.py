"""compile_problem: a Problem -> a CompiledTask (PDDL domain + problem + symbol map)."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.compile.costs import RouteCosts, direct_costs, pose_anchors, relaxed_costs
from sgplan.compile.names import START_POSE, SymbolMap, pddl_name
from sgplan.compile.pddl import ENCODINGS, domain_requirements, domain_text, format_formula, problem_text
from sgplan.compile.prune import PlaceSelection, direct_places, relaxed_places, with_places
from sgplan.compile.task import CompiledTask, Feedback, PoseSymbol
from sgplan.errors import InputError
from sgplan.goals import OBJECT_AT_PLACE, PREDICATES, SAFE, VISITED_PLACE, Atom, Formula, Imply, Not, atoms_of, objects_of, read_goal, visited
from sgplan.problem import Problem
from sgplan.scene.model import Place


def _rename(f: Formula, symbols: SymbolMap) -> Formula:
    """The formula over PDDL names."""
    if isinstance(f, Atom):
        return Atom(f.pred, tuple(symbols.name(k, a) for k, a in zip(PREDICATES[f.pred], f.args)))
    if isinstance(f, Not):
        return Not(_rename(f.arg, symbols))
    if isinstance(f, Imply):
        return Imply(_rename(f.left, symbols), _rename(f.right, symbols))
    return type(f)(tuple(_rename(a, symbols) for a in f.args))  # type: ignore[call-arg, union-attr]


def _kept_objects(problem: Problem, goal: Formula, objects: str | Sequence[str], feedback: Feedback) -> tuple[str, ...]:
    scene = problem.scene
    # Safe needs a suspicious object; ObjectAtPlace of a movable one is dynamic
    acting = [*problem.suspicious, *problem.movable]
    goal_objs = [o for o in objects_of(goal) if o in acting]
    if objects == "goal":
        chosen: list[str] = list(goal_objs)
    elif objects == "all":
        chosen = acting
    elif isinstance(objects, str):
        raise InputError(f"objects must be 'goal', 'all' or a list of object ids, got {objects!r}")
    else:
        chosen = [*goal_objs, *objects]  # the goal's Safe objects must exist in the PDDL
    chosen += sorted(feedback.objects) + sorted({b[0] for b in feedback.blocks} | {o for o, _q in feedback.pose_blockers})
    if problem.progress.holding is not None:  # the hand starts full: the task must know with what
        chosen.append(problem.progress.holding)
    out: dict[str, None] = {}
    for o in chosen:
        if o not in scene.object_index:
            raise InputError(f"unknown object id {o!r}")
        out.setdefault(o, None)
    return tuple(out)


_HAND_REASONS = ("static:PlacePose", f"static:{OBJECT_AT_PLACE}")
_Near = tuple[BaseGeometry, float]  # a pose's geometry and the distance within which places reach it


@dataclass(frozen=True)
class _Hand:
    """Movable objects of a retrieval task: the place each starts in and where it may be put."""

    start: Mapping[str, str]
    targets: Mapping[str, tuple[str, ...]]

    def places(self) -> dict[str, str]:
        """Places the hand's static facts name, with the reason they are kept."""
        out = {p: _HAND_REASONS[0] for ts in self.targets.values() for p in ts}
        out.update({p: _HAND_REASONS[1] for p in self.start.values()})
        return out


def _hand(problem: Problem, goal: Formula, objs: Sequence[str], dropped: Mapping[str, str]) -> _Hand:
    """Targets: the goal's places for the object or, for an object the goal does not place (an
    obstruction to set aside), its own place and that place's neighbours; never a place pruned
    by Remark 1, which the robot must not enter."""
    scene = problem.scene
    start: dict[str, str] = {}
    targets: dict[str, tuple[str, ...]] = {}
    if problem.domain != "retrieval":
        return _Hand(start, targets)
    wanted = [a.args for a in atoms_of(goal) if a.pred == OBJECT_AT_PLACE]
    held = problem.progress.holding
    for o in objs:
        if o not in problem.movable or o in problem.progress.placed:  # put down: the domain picks an object once
            continue
        if o == held:  # in the hand: put down near where the robot is, unless the goal says where
            home = problem.start_place
        else:
            home = scene.place_at(*scene.object_index[o].xy) or _stand_in(problem, o, {p for oo, p in wanted if oo == o}, dropped)
            if home is None:  # no place within reach: the object cannot be picked
                continue
            start[o] = home.id
        cand = [p for oo, p in wanted if oo == o] or [home.id, *scene.neighbors(home.id)]
        targets[o] = tuple(p for p in dict.fromkeys(cand) if scene.place_index[p].traversable and p not in dropped)
    return _Hand(start, targets)


def _stand_in(problem: Problem, obj: str, goal_places: set[str], dropped: Mapping[str, str]) -> Place | None:
    """For an object whose position lies in no place (beside a 3D place's disk), the place the
    task level puts it in: the traversable one nearest it within reach that no goal atom asks it
    to be in (so the task never thinks such an atom true before the object is moved) and that
    Remark 1 keeps. `pick` needs the object in some place; the verifier still says it is in none."""
    pt = Point(problem.scene.object_index[obj].xy)
    near = [p for p in problem.scene.places_near(pt, problem.robot.reach)
            if p.traversable and p.id not in goal_places and p.id not in dropped]
    return min(near, key=lambda p: p.polygon.distance(pt), default=None)


@dataclass
class _Symbols:
    """Names and optimistic poses of one task, filled in order."""

    entries: dict[str, tuple[str, str]] = field(default_factory=dict)
    poses: dict[str, PoseSymbol] = field(default_factory=dict)

    def add(self, kind: str, scene_id: str) -> str:
        name = pddl_name(kind, scene_id)
        if name in self.entries and self.entries[name] != (kind, scene_id):
            raise InputError(f"{kind} {scene_id!r} and {self.entries[name][1]!r} share the PDDL name {name!r}")
        self.entries[name] = (kind, scene_id)
        return name

    def pose(self, kind: str, scene_id: str, sym_kind: str, place: str | None, obj: str | None) -> str:
        q = self.add(kind, scene_id)
        self.poses[q] = PoseSymbol(q, sym_kind, place, obj)  # type: ignore[arg-type]
        return q


def compile_problem(
    problem: Problem,
    encoding: str = "relaxed",
    objects: str | Sequence[str] = "goal",
    feedback: Feedback = Feedback(),
    route: RouteCosts | None = None,
) -> CompiledTask:
    """Encode `problem` as PDDL with the `encoding` domain (direct | relaxed). `route`: the drive
    estimates of the problem's scene, kept by a caller that compiles several tasks on it."""
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding {encoding!r} (known: {', '.join(ENCODINGS)})")
    goal = read_goal(problem.goal, problem.scene, problem.suspicious)
    sel: PlaceSelection = relaxed_places(problem, goal) if encoding == "relaxed" else direct_places(problem, goal)
    kept_objs = _kept_objects(problem, goal, objects, feedback)
    hand = _hand(problem, goal, kept_objs, sel.dropped)
    sel = with_places(sel, hand.places())
    syms, init = _symbols_and_init(problem, sel, kept_objs, hand, encoding, feedback)
    symbols = SymbolMap(syms.entries)
    start = problem.start_place.id
    if isinstance(sel.goal, bool):
        # (VisitedPlace start) holds initially: a trivially true goal; its negation cannot be reached
        g: Formula = visited(start) if sel.goal else Not(visited(start))
    else:
        g = sel.goal
    objs = {
        "place": [symbols.name("place", p) for p in sel.places],
        "pose": list(syms.poses),
        "obj": [symbols.name("object", o) for o in kept_objs],
    }
    domain = domain_text(encoding, problem.domain)
    pname = "sgplan-" + re.sub(r"[^a-z0-9_-]+", "-", problem.name.lower())
    goal_text = format_formula(_rename(g, symbols))
    costs = _move_costs(problem, syms, init, encoding, route, sel.goal)
    text = problem_text(pname, encoding, objs, init, goal_text, domain_requirements(domain), problem.domain, costs)
    return CompiledTask(
        encoding=encoding,
        domain_pddl=domain,
        problem_pddl=text,
        symbols=symbols,
        places=sel.places,
        place_reasons=sel.reasons,
        dropped_places=sel.dropped,
        objects=kept_objs,
        poses=syms.poses,
        goal=goal,
        goal_source=problem.goal,
        task_goal=sel.goal,
        start_pose=START_POSE,
        feedback=feedback,
        domain=problem.domain,
    )


def _symbols_and_init(
    problem: Problem, sel: PlaceSelection, kept_objs: Sequence[str], hand: _Hand, encoding: str, feedback: Feedback
) -> tuple[_Symbols, list[tuple[str, ...]]]:
    syms = _Symbols()
    start = problem.start_place.id
    syms.entries[START_POSE] = ("start-pose", start)
    syms.poses[START_POSE] = PoseSymbol(START_POSE, "start", start, None)
    place_pose: dict[str, str] = {}
    for p in sel.places:
        syms.add("place", p)
        # The robot never stands in a non-traversable place; in the relaxed encoding it need not
        # stand in a place only the hand's facts name (it puts objects there from a put pose).
        hand_only = encoding == "relaxed" and sel.reasons[p] in _HAND_REASONS
        if problem.scene.place_index[p].traversable and not hand_only:
            place_pose[p] = syms.pose("pose", p, "place", p, None)
    P = lambda p: syms.add("place", p)  # noqa: E731
    O = lambda o: syms.add("object", o)  # noqa: E731
    init: list[tuple[str, ...]] = [("AtPose", START_POSE), ("PoseIn", START_POSE, P(start)), (VISITED_PLACE, P(start))]
    init += [("PoseIn", q, P(p)) for p, q in place_pose.items()]
    special: dict[str, _Near] = {}  # pose -> where a direct move may come from (places near it)
    for o in kept_objs:
        O(o)
        if o in problem.suspicious:
            init.append(("Suspicious", O(o)))
            if o in problem.progress.inspected:
                init.append((SAFE, O(o)))
        if o in problem.suspicious or problem.domain == "inspection":
            q = syms.pose("inspect-pose", o, "inspect", None, o)
            init.append(("InspectPose", O(o), q))
            special[q] = (Point(problem.scene.object_index[o].xy), problem.robot.inspect_range)
    init += _hand_facts(problem, hand, syms, special)
    init += [("HomeBase", P(h)) for h in dict.fromkeys(problem.home)]
    init += _motion_facts(problem, syms, place_pose, special, encoding, feedback)
    return syms, init


def _move_costs(problem: Problem, syms: _Symbols, init: Sequence[tuple[str, ...]], encoding: str,
                route: RouteCosts | None, goal: Formula | bool) -> dict[tuple[str, str], int]:
    """The cost of every move the task can ground: between any two poses (relaxed), along each
    Motion fact (direct)."""
    anchors = pose_anchors(problem, syms.poses)
    if encoding == "relaxed":
        return relaxed_costs(anchors, route if route is not None else RouteCosts(problem.scene), syms.poses, goal)
    return direct_costs([(f[1], f[2]) for f in init if f[0] == "Motion"], anchors)


def _hand_facts(problem: Problem, hand: _Hand, syms: _Symbols, special: dict[str, _Near]) -> list[tuple[str, ...]]:
    """The hand starts empty, or holding the progress's object (picked already: moved); each
    movable object not in the hand has a grasp pose, and each one pose per target."""
    if problem.domain != "retrieval":
        return []
    held = problem.progress.holding
    facts: list[tuple[str, ...]] = [("Holding", syms.add("object", held)), ("Moved", syms.add("object", held))] if held else [("HandEmpty",)]
    reach = problem.robot.reach
    for o in hand.targets:
        ob = syms.add("object", o)
        facts.append(("Movable", ob))
        if o in hand.start:
            qg = syms.pose("grasp-pose", o, "grasp", None, o)
            special[qg] = (Point(problem.scene.object_index[o].xy), reach)
            facts += [("GraspPose", ob, qg), (OBJECT_AT_PLACE, ob, syms.add("place", hand.start[o]))]
        for p in hand.targets[o]:
            qp = syms.pose("put-pose", f"{o}@{p}", "put", p, o)
            special[qp] = (problem.scene.place_index[p].polygon, reach)
            facts.append(("PlacePose", ob, syms.add("place", p), qp))
    return facts


def _motion_facts(
    problem: Problem, syms: _Symbols, place_pose: Mapping[str, str], special: Mapping[str, _Near], encoding: str, feedback: Feedback
) -> list[tuple[str, ...]]:
    """Blocks facts learnt so far, and MotionFailed (relaxed) or the Motion graph (direct)."""

    def check_pose(name: str, what: str) -> str:
        if name.lower() not in syms.poses:
            raise InputError(f"feedback {what}: {name!r} is not a pose of the compiled task")
        return name.lower()

    init: list[tuple[str, ...]] = []
    blocks = {(o, check_pose(qa, "blocks"), check_pose(qb, "blocks")) for o, qa, qb in feedback.blocks}
    # A pose class holds for every move into the pose, from each pose of this task.
    blocks |= {(o, q, check_pose(qb, "pose blocker")) for o, qb in feedback.pose_blockers for q in syms.poses if q != qb.lower()}
    for o, qa, qb in sorted(blocks):
        init.append(("Blocks", syms.add("object", o), qa, qb))
    failed = {(check_pose(a, "failed motion"), check_pose(b, "failed motion")) for a, b in feedback.failed_motions}
    failed |= {(q, check_pose(d, "dead pose")) for d in feedback.dead_poses for q in syms.poses if q != d.lower()}
    if encoding == "relaxed":
        return init + [("MotionFailed", a, b) for a, b in sorted(failed)]
    motions = _direct_motions(problem, place_pose, special)
    return init + [("Motion", a, b) for a, b in motions if (a, b) not in failed]


def _direct_motions(problem: Problem, place_pose: Mapping[str, str], special: Mapping[str, _Near]) -> list[tuple[str, str]]:
    """Motion facts of the direct encoding, both directions, without repeats: along place-graph
    edges, and between each inspection, grasp or placement pose and the places near it."""
    scene = problem.scene
    out: dict[tuple[str, str], None] = {}

    def both(a: str, b: str) -> None:
        if a != b:
            out.setdefault((a, b), None)
            out.setdefault((b, a), None)

    for a, b in scene.edges:
        if a in place_pose and b in place_pose:
            both(place_pose[a], place_pose[b])
    start = problem.start_place.id
    both(START_POSE, place_pose[start])
    for nb in scene.adjacency[start]:
        if nb in place_pose:
            both(START_POSE, place_pose[nb])
    for qs, (geom, distance) in special.items():  # the places near are looked up here: relaxed needs none
        for p in (pl.id for pl in scene.places_near(geom, distance)):
            if p in place_pose:
                both(qs, place_pose[p])
                if p == start:
                    both(qs, START_POSE)
    return list(out)
