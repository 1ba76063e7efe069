"""What a problem and a plan name, on one canvas: the goal's places and objects, the visited
places (those of the problem's progress apart), the kept places and place path, the trajectory,
the start, picks and puts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from sgplan.render.canvas import XY, Canvas
from sgplan.render.goal import GoalIds
from sgplan.render.layers import rings
from sgplan.render.style import AVOID_COLOUR, GOAL_COLOUR

if TYPE_CHECKING:
    from sgplan.plan import Plan
    from sgplan.problem import Problem
    from sgplan.scene.model import SceneGraph

HAND = "#1f4fd1"


@dataclass(frozen=True)
class Steps:
    """A plan's motion as drawn: the paths driven, the places they visit, the objects inspected,
    (robot xy, object) of each pick and (robot xy, object, put xy) of each put, in order; and
    what the problem's progress says was visited and inspected before it."""

    trajectory: tuple[tuple[XY, ...], ...] = ()
    visited: tuple[str, ...] = ()
    inspected: frozenset[str] = frozenset()
    picks: tuple[tuple[XY, str], ...] = ()
    puts: tuple[tuple[XY, str, XY], ...] = ()
    visited_before: tuple[str, ...] = ()  # the problem's progress: done before the plan starts
    inspected_before: frozenset[str] = frozenset()


def as_progressed(scene: SceneGraph, problem: Problem | None) -> SceneGraph:
    """`scene` as the problem's progress leaves it: each object put down where it was put, the
    one in the hand at the robot's start (what the planner starts from, not the scene file)."""
    if problem is None or not (problem.progress.placed or problem.progress.holding):
        return scene
    now = dict(problem.progress.placed)
    if problem.progress.holding is not None:
        now[problem.progress.holding] = problem.robot.start_xy
    return scene.with_objects(_moved(o, now[o.id]) if o.id in now else o for o in scene.objects)


def _moved(o: Any, xy: XY) -> Any:
    poly = o.footprint_at(xy)  # the object's own translation of its footprint
    footprint = None if poly is None else tuple(poly.exterior.coords)[:-1]
    return replace(o, position=(xy[0], xy[1], o.position[2]), footprint=footprint)


def plan_steps(plan: Plan | None, problem: Problem | None) -> Steps:
    if problem is None:
        return Steps()
    steps = Steps() if plan is None else _plan_steps(plan, problem)
    return replace(steps, visited_before=problem.progress.visited, inspected_before=frozenset(problem.progress.inspected))


def _plan_steps(plan: Plan, problem: Problem) -> Steps:
    from sgplan.plan import FollowPath, InspectObject, Pick, PlaceObject
    from sgplan.verify import visited_places

    traj = tuple(tuple(m.path) for m in plan.motion if isinstance(m, FollowPath))
    visited = (problem.start_place.id, *visited_places(problem.scene, [xy for path in traj for xy in path])) if traj else ()
    picks, puts, here = [], [], problem.robot.start_xy
    for m in plan.motion:
        if isinstance(m, FollowPath):
            here = m.path[-1]
        elif isinstance(m, Pick):
            picks.append((here, m.object))
        elif isinstance(m, PlaceObject):
            puts.append((here, m.object, m.position))
    inspected = frozenset(m.object for m in plan.motion if isinstance(m, InspectObject))
    return Steps(traj, tuple(dict.fromkeys(visited)), inspected, tuple(picks), tuple(puts))


def draw_visits(c: Canvas, steps: Steps) -> list:
    """The places the trajectory visits, tinted; those the progress visited before, hatched."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    index = c.scene.place_position
    legend = []
    before = [index[v] for v in dict.fromkeys(steps.visited_before) if v in index]
    if before:
        c.ax.add_collection(PolyCollection(rings(c.scene, sorted(before)), facecolors="none", edgecolors="#c07800",
                                           hatch="....", linewidths=0, zorder=1.45))
        legend.append(Patch(facecolor="none", edgecolor="#c07800", hatch="....", label=f"visited before ({len(before)})"))
    if steps.visited:
        c.ax.add_collection(PolyCollection(rings(c.scene, (index[v] for v in sorted(steps.visited))), facecolors="#ffb000",
                                           edgecolors="none", alpha=0.35, zorder=1.5))
        legend.append(Patch(facecolor="#ffb000", alpha=0.35, label=f"visited places ({len(steps.visited)})"))
    return legend


def draw_highlights(c: Canvas, highlight_places: Sequence[str], place_path: Sequence[str]) -> list:
    """The kept places outlined, and the place path dashed."""
    import numpy as np
    from matplotlib.lines import Line2D

    index = c.scene.place_position
    kept = [index[p] for p in dict.fromkeys(highlight_places) if p in index]
    legend = _outline(c, kept, "#7b2cbf", "-", f"kept places ({len(kept)})", 1.6) if kept else []
    pp = [c.pos[p] for p in place_path if p in c.pos]
    if len(pp) >= 2:
        a = np.array(pp)
        c.ax.plot(a[:, 0], a[:, 1], "--", color="#7b2cbf", lw=1.0, zorder=4)
        legend.append(Line2D([], [], ls="--", color="#7b2cbf", label="place path"))
    return legend


def _outline(c: Canvas, idx: list[int], colour: str, ls: str, label: str, lw: float, hatch: str | None = None) -> list:
    """Places outlined (and hatched), with a square on each at city scale where a place is a few
    pixels; returns the legend entry."""
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c.ax.add_collection(PolyCollection(rings(c.scene, idx), facecolors="none", edgecolors=colour, linestyles=ls,
                                       hatch=hatch, linewidths=lw * (0.65 if c.big else 1.0), zorder=3))
    patch = Patch(facecolor="none", edgecolor=colour, ls=ls, hatch=hatch, lw=lw, label=label)
    if not c.big:
        return [patch]
    xy = np.array([c.scene.places[i].centroid for i in idx])
    c.ax.scatter(xy[:, 0], xy[:, 1], marker="s", s=22, facecolors="none", edgecolors=colour, linewidths=1.2, zorder=3)
    return [(patch, Line2D([], [], marker="s", ls="", mfc="none", mec=colour, mew=1.2))]


def draw_goal(c: Canvas, goal: GoalIds) -> list:
    """The goal's places to visit (green), to avoid (grey, hatched), where objects must go
    (green, dashed) and its objects (green rings)."""
    index = c.scene.place_position
    legend: list = []
    for ids, colour, ls, hatch, what in ((goal.visit, GOAL_COLOUR, "-", None, "goal: visit"),
                                         (goal.avoid, AVOID_COLOUR, "-", "///", "goal: avoid"),
                                         (goal.targets, GOAL_COLOUR, "--", None, "goal: put at")):
        idx = [index[p] for p in ids if p in index]
        if idx:
            legend += _outline(c, idx, colour, ls, f"{what} ({len(idx)})", 2.0, hatch)
    return legend + _goal_objects(c, goal.objects)


def _goal_objects(c: Canvas, ids: Sequence[str]) -> list:
    from matplotlib.lines import Line2D

    objects = [c.scene.object_index[o] for o in ids if o in c.scene.object_index]
    if not objects:
        return []
    c.ax.scatter([o.xy[0] for o in objects], [o.xy[1] for o in objects], marker="o", s=110, facecolors="none",
                 edgecolors=GOAL_COLOUR, linewidths=1.8, zorder=8.8)
    return [Line2D([], [], marker="o", ms=9, ls="", mfc="none", mec=GOAL_COLOUR, mew=1.8, label=f"goal objects ({len(objects)})")]


def draw_trajectory(c: Canvas, steps: Steps, problem: Problem | None) -> list:
    """The trajectory in red and the robot's start as a star."""
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    legend = []
    paths = [np.asarray(p) for p in steps.trajectory if len(p) >= 2]
    if paths:
        c.ax.add_collection(LineCollection(paths, colors="#d00000", linewidths=1.4, zorder=7))
        legend.append(Line2D([], [], color="#d00000", lw=1.4, label=f"trajectory ({len(paths)} moves)"))
    if problem is not None:
        sx, sy = problem.robot.start_xy
        c.ax.plot([sx], [sy], marker="*", ms=14, mfc="#ffd700", mec="black", mew=0.8, ls="", zorder=9)
        legend.append(Line2D([], [], marker="*", ms=12, mfc="#ffd700", mec="black", ls="", label="robot start"))
    return legend


def _outline_patch(poly: Any, **style: Any) -> Any:
    from matplotlib.patches import Polygon as MplPolygon

    return MplPolygon(list(poly.exterior.coords), closed=True, **style)


def draw_manipulation(c: Canvas, steps: Steps) -> list:
    """Picked objects' old spots (hollow), where they were put (filled), the move between, and
    the robot's positions at each pick and put; returns the legend entries."""
    from matplotlib.lines import Line2D

    if not steps.picks:
        return []
    # the object's own outline (a box's footprint, a disk's circle), not a disk of its bounding
    # radius: a 1.8 m² box on mp3d became a 1 m disk that hid the put place
    for _here, oid in steps.picks:
        o = c.scene.object(oid)
        c.ax.add_patch(_outline_patch(o.outline_at(), facecolor="none", edgecolor=HAND, ls="--", lw=1.0, zorder=8))
    for _here, oid, pos in steps.puts:
        o = c.scene.object(oid)
        c.ax.add_patch(_outline_patch(o.outline_at(pos), facecolor=HAND, edgecolor="black", lw=0.6, zorder=8))
        c.ax.annotate("", xy=pos, xytext=o.xy, arrowprops=dict(arrowstyle="->", color=HAND, lw=1.0), zorder=8)
    c.ax.scatter([h[0] for h, _ in steps.picks], [h[1] for h, _ in steps.picks], marker="^", s=40, c=HAND, zorder=9.5)
    legend = [Line2D([], [], marker="o", ls="--", mfc="none", mec=HAND, color=HAND, label=f"picked from ({len(steps.picks)})"),
              Line2D([], [], marker="^", ls="", color=HAND, label="robot at a pick")]
    if steps.puts:
        c.ax.scatter([h[0] for h, _o, _p in steps.puts], [h[1] for h, _o, _p in steps.puts], marker="v", s=40, c=HAND, zorder=9.5)
        legend[1:1] = [Line2D([], [], marker="o", ls="", mfc=HAND, mec="black", label=f"put down ({len(steps.puts)})")]
        legend.append(Line2D([], [], marker="v", ls="", color=HAND, label="robot at a put"))
    return legend
