"""compile_problem: a Problem -> a CompiledTask (PDDL domain + problem + symbol map)."""

from __future__ import annotations

import re
from collections.abc import Sequence

from shapely.geometry import Point

from sgplan.compile.names import START_POSE, SymbolMap, pddl_name
from sgplan.compile.pddl import ENCODINGS, domain_requirements, domain_text, format_formula, problem_text
from sgplan.compile.prune import PlaceSelection, direct_places, relaxed_places
from sgplan.compile.task import CompiledTask, Feedback, PoseSymbol
from sgplan.errors import InputError
from sgplan.goals import Atom, Formula, Imply, Not, objects_of, parse_goal, check_goal, visited
from sgplan.problem import Problem


def _rename(f: Formula, symbols: SymbolMap) -> Formula:
    """The formula over PDDL names."""
    if isinstance(f, Atom):
        kinds = {"VisitedPlace": ("place",), "Safe": ("object",), "Reported": ()}[f.pred]
        return Atom(f.pred, tuple(symbols.name(k, a) for k, a in zip(kinds, f.args)))
    if isinstance(f, Not):
        return Not(_rename(f.arg, symbols))
    if isinstance(f, Imply):
        return Imply(_rename(f.left, symbols), _rename(f.right, symbols))
    return type(f)(tuple(_rename(a, symbols) for a in f.args))  # type: ignore[call-arg, union-attr]


def _kept_objects(problem: Problem, goal: Formula, objects: str | Sequence[str], feedback: Feedback) -> tuple[str, ...]:
    scene = problem.scene
    goal_objs = [o for o in objects_of(goal) if o in problem.suspicious]  # Safe needs suspicious
    if objects == "goal":
        chosen: list[str] = list(goal_objs)
    elif objects == "all":
        chosen = list(problem.suspicious)
    elif isinstance(objects, str):
        raise InputError(f"objects must be 'goal', 'all' or a list of object ids, got {objects!r}")
    else:
        chosen = [*goal_objs, *objects]  # the goal's Safe objects must exist in the PDDL
    chosen += sorted(feedback.objects) + sorted({b[0] for b in feedback.blocks})
    out: dict[str, None] = {}
    for o in chosen:
        if o not in scene.object_index:
            raise InputError(f"unknown object id {o!r}")
        out.setdefault(o, None)
    return tuple(out)


def compile_problem(
    problem: Problem,
    encoding: str = "relaxed",
    objects: str | Sequence[str] = "goal",
    feedback: Feedback = Feedback(),
) -> CompiledTask:
    """Encode `problem` as PDDL with the `encoding` domain (direct | relaxed)."""
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding {encoding!r} (known: {', '.join(ENCODINGS)})")
    scene = problem.scene
    goal = parse_goal(problem.goal)
    check_goal(goal, scene, problem.suspicious)
    sel: PlaceSelection = relaxed_places(problem, goal) if encoding == "relaxed" else direct_places(problem, goal)
    kept_objs = _kept_objects(problem, goal, objects, feedback)
    start = problem.start_place.id
    pidx = scene.place_index

    entries: dict[str, tuple[str, str]] = {}
    poses: dict[str, PoseSymbol] = {START_POSE: PoseSymbol(START_POSE, "start", start, None)}
    entries[START_POSE] = ("start-pose", start)
    place_pose: dict[str, str] = {}
    for p in sel.places:
        entries[pddl_name("place", p)] = ("place", p)
        if pidx[p].traversable:  # the robot can never stand in a non-traversable place
            q = pddl_name("pose", p)
            entries[q] = ("pose", p)
            poses[q] = PoseSymbol(q, "place", p, None)
            place_pose[p] = q
    inspect_pose: dict[str, str] = {}
    for o in kept_objs:
        entries[pddl_name("object", o)] = ("object", o)
        q = pddl_name("inspect-pose", o)
        entries[q] = ("inspect-pose", o)
        poses[q] = PoseSymbol(q, "inspect", None, o)
        inspect_pose[o] = q
    symbols = SymbolMap(entries)
    P = lambda p: symbols.name("place", p)  # noqa: E731
    O = lambda o: symbols.name("object", o)  # noqa: E731

    init: list[tuple[str, ...]] = [("AtPose", START_POSE), ("PoseIn", START_POSE, P(start)), ("VisitedPlace", P(start))]
    init += [("PoseIn", q, P(p)) for p, q in place_pose.items()]
    for o in kept_objs:
        if o in problem.suspicious:
            init.append(("Suspicious", O(o)))
        init.append(("InspectPose", O(o), inspect_pose[o]))
    init += [("HomeBase", P(h)) for h in dict.fromkeys(problem.home)]

    def check_pose(name: str, what: str) -> str:
        if name.lower() not in poses:
            raise InputError(f"feedback {what}: {name!r} is not a pose of the compiled task")
        return name.lower()

    for o, qa, qb in sorted(feedback.blocks):
        init.append(("Blocks", O(o), check_pose(qa, "blocks"), check_pose(qb, "blocks")))
    failed = {(check_pose(a, "failed motion"), check_pose(b, "failed motion")) for a, b in feedback.failed_motions}
    if encoding == "relaxed":
        init += [("MotionFailed", a, b) for a, b in sorted(failed)]
    else:
        init += [("Motion", a, b) for a, b in _direct_motions(problem, place_pose, inspect_pose) if (a, b) not in failed]

    if isinstance(sel.goal, bool):
        # (VisitedPlace start) holds initially: a trivially true goal; its negation cannot be reached
        g: Formula = visited(start) if sel.goal else Not(visited(start))
    else:
        g = sel.goal
    goal_text = format_formula(_rename(g, symbols))
    objs = {
        "place": [P(p) for p in sel.places],
        "pose": list(poses),
        "obj": [O(o) for o in kept_objs],
    }
    domain = domain_text(encoding, problem.domain)
    pname = "sgplan-" + re.sub(r"[^a-z0-9_-]+", "-", problem.name.lower())
    text = problem_text(pname, encoding, objs, init, goal_text, domain_requirements(domain), problem.domain)
    return CompiledTask(
        encoding=encoding,
        domain_pddl=domain,
        problem_pddl=text,
        symbols=symbols,
        places=sel.places,
        place_reasons=sel.reasons,
        dropped_places=sel.dropped,
        objects=kept_objs,
        poses=poses,
        goal=goal,
        task_goal=sel.goal,
        start_pose=START_POSE,
        feedback=feedback,
        domain=problem.domain,
    )


def _direct_motions(problem: Problem, place_pose: dict[str, str], inspect_pose: dict[str, str]) -> list[tuple[str, str]]:
    """Motion facts of the direct encoding, both directions, without repeats."""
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
    for nb in scene.graph.adj[start]:
        if nb in place_pose:
            both(START_POSE, place_pose[nb])
    r = problem.robot.inspect_range
    for o, qi in inspect_pose.items():
        near = scene.places_near(Point(scene.object_index[o].xy), r)
        for p in near:
            if p.id in place_pose:
                both(qi, place_pose[p.id])
                if p.id == start:
                    both(qi, START_POSE)
    return list(out)
