"""A still picture: the overview (the scene, or the frame the user asked for) with the legend
beside it, and under it one inset per window (what a plan's explanation names, or a solved
plan's steps on a large scene), each outlined and numbered on the overview. The figure is
built on its own Agg canvas, never through pyplot: no global matplotlib state, no display."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sgplan.render.canvas import XY, Box, Canvas, canvas, positions, write_ids
from sgplan.render.change import CHANGED, Change, change_windows, draw_change
from sgplan.render.explain import Named, draw_explanation, named
from sgplan.render.focus import MAX_INSETS, Window, merged, reason_windows, step_windows
from sgplan.render.goal import GoalIds, goal_ids
from sgplan.render.layers import (draw_hazards, draw_mesh, draw_objects, draw_place_graph, draw_places,
                                  scene_colours, terrain_legend)
from sgplan.render.plan_layers import (Steps, as_progressed, draw_goal, draw_highlights, draw_manipulation, draw_trajectory,
                                       draw_visits, plan_steps)
from sgplan.render.style import EXPLAIN_COLOURS, GOAL_COLOUR, LABEL_COLOUR
from sgplan.scene.model import SceneGraph

if TYPE_CHECKING:
    from sgplan.plan import Plan
    from sgplan.problem import Problem

INSET_COLUMNS = 3
INSET_HEIGHTS = (5.5, 4.6, 3.4)  # in, for one, two and three or more insets a row
LEGEND_WIDTH = 26  # characters a legend line holds at its font size


@dataclass(frozen=True)
class Subject:
    """What one picture draws: the scene and what the problem and the plan name on it."""

    scene: SceneGraph
    problem: Problem | None
    plan: Plan | None
    pos: dict[str, XY]
    goal: GoalIds
    steps: Steps
    reasons: tuple[Named, ...]
    highlight_places: tuple[str, ...] = ()
    place_path: tuple[str, ...] = ()
    change: Change | None = None  # a repaired plan's old route and what changed

    @property
    def labels(self) -> list[tuple[XY, str, str]]:
        """(where, id, colour) of what the goal and the plan name."""
        goal = [*self.goal.places, *self.goal.objects, *self.goal.regions]
        held = [self.problem.progress.holding] if self.problem is not None and self.problem.progress.holding else []
        plan = [*sorted(self.steps.inspected), *(o for _h, o in self.steps.picks), *held]
        changed = [(xy, i, CHANGED) for i, xy in self.change.points(self.scene)] if self.change is not None else []
        return [(xy, i, colour) for ids, colour in ((goal, GOAL_COLOUR), (plan, LABEL_COLOUR))
                for i, xy in positions(self.scene, self.pos, ids)] + changed


def subject(scene: SceneGraph, problem: Problem | None, plan: Plan | None,
            highlight_places: Sequence[str] = (), place_path: Sequence[str] = (), change: Change | None = None) -> Subject:
    scene = as_progressed(scene, problem)
    pos = {p.id: p.centroid for p in scene.places}
    reasons = named(scene, plan.explanation, pos) if plan is not None else ()
    return Subject(scene, problem, plan, pos, goal_ids(problem), plan_steps(plan, problem), reasons,
                   tuple(highlight_places), tuple(place_path), change)


def windows(s: Subject) -> list[Window]:
    """The insets: one per reason of a plan that is not solved, else the solved plan's steps."""
    if s.plan is None:
        return []
    start = s.problem.robot.start_xy if s.problem is not None else None
    found = reason_windows(s.reasons, start) if s.plan.status != "solved" else step_windows(s.scene, s.steps)
    return [_within(w, s.scene.bounds) for w in merged(found + change_windows(s.change, s.scene))[:MAX_INSETS]]


def _within(w: Window, bounds: Box) -> Window:
    """`w` cut to the scene's bounds: windows merged around reasons far apart outgrow the scene,
    and their outline on the overview then ran through it as a stray line."""
    x0, y0, x1, y1 = max(w.box[0], bounds[0]), max(w.box[1], bounds[1]), min(w.box[2], bounds[2]), min(w.box[3], bounds[3])
    return Window((x0, y0, x1, y1), w.title, w.ids) if x0 < x1 and y0 < y1 else w


def draw(c: Canvas, s: Subject, colours: dict[tuple[str, bool], str]) -> list:
    """Every layer on one canvas, bottom to top; returns the legend entries."""
    draw_places(c, colours)
    draw_place_graph(c)
    legend = draw_visits(c, s.steps)
    legend += draw_highlights(c, s.highlight_places, s.place_path)
    legend += draw_goal(c, s.goal)
    legend += draw_objects(c, s.problem.robot.height if s.problem is not None else 1.0)
    legend += draw_mesh(c)
    legend += draw_hazards(c, s.problem, set(s.steps.inspected), s.steps.inspected_before)
    legend += draw_manipulation(c, s.steps)
    legend += draw_trajectory(c, s.steps, s.problem)
    legend += draw_change(c, s.change) if s.change is not None else []
    return legend + draw_explanation(c, s.reasons)


def figure(s: Subject, frame: Box | None, title: str | None, dpi: int) -> tuple[Any, Any, list[Window]]:
    """The whole picture: (figure, overview axes, the insets' windows)."""
    colours = scene_colours(s.scene)
    found = windows(s)
    fig, main, insets = _layout(frame or s.scene.bounds, len(found), dpi)
    c = canvas(main, s.scene, s.pos, frame)
    legend = terrain_legend(s.scene, colours) + draw(c, s, colours)
    write_ids(c, s.labels)
    for i, (ax, w) in enumerate(zip(insets, found), 1):
        _inset(canvas(ax, s.scene, s.pos, w.box, inset=True), s, w, i, colours)
        _outline_window(main, w.box, i)
    _frame(main, s.scene, frame, title, legend)
    fig.tight_layout()
    return fig, main, found


def _inset(c: Canvas, s: Subject, w: Window, number: int, colours: dict[tuple[str, bool], str]) -> None:
    draw(c, s, colours)
    reason_ids = [(xy, i, EXPLAIN_COLOURS[r.kind]) for r in s.reasons for i, xy in positions(s.scene, s.pos, r.ids)]
    write_ids(c, [*reason_ids, *s.labels])
    x0, y0, x1, y1 = w.box
    c.ax.set_xlim(x0, x1)
    c.ax.set_ylim(y0, y1)
    c.ax.tick_params(labelsize=6)
    c.ax.set_title(f"{number}: {w.title}", fontsize=8, parse_math=False)


def _outline_window(ax: Any, box: Box, number: int) -> None:
    from matplotlib.patches import Rectangle

    x0, y0, x1, y1 = box
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="none", edgecolor="black", lw=1.0, zorder=12))
    ax.annotate(str(number), (x0, y1), xytext=(2, 2), textcoords="offset points", fontsize=8, zorder=12,
                bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="black", lw=0.6))


def _layout(box: Box, n: int, dpi: int) -> tuple[Any, Any, list[Any]]:
    """A figure on its own Agg canvas: the overview sized to the box's aspect (the legend takes
    ~3 in on the right; title and axis labels ~1.3 in), then rows of `n` insets."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x0, y0, x1, y1 = box
    w, h = max(x1 - x0, 1e-3), max(y1 - y0, 1e-3)
    width = 11.0
    height = min(max((width - 3.2) * h / w, 3.0), 16.0) + 1.3
    rows, inset = math.ceil(n / INSET_COLUMNS), INSET_HEIGHTS[min(max(n, 1), INSET_COLUMNS) - 1]
    fig = Figure(figsize=(width, height + rows * inset), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1 + rows, max(min(n, INSET_COLUMNS), 1), height_ratios=[height] + [inset] * rows)
    main = fig.add_subplot(grid[0, :])
    insets = [fig.add_subplot(grid[1 + i // INSET_COLUMNS, i % INSET_COLUMNS]) for i in range(n)]
    for ax in (main, *insets):
        ax.set_aspect("equal")
        ax.set_facecolor("white")
    return fig, main, insets


def _frame(ax: Any, scene: SceneGraph, frame: Box | None, title: str | None, legend: list) -> None:
    """Limits, labels, the title with the scene's counts, and the legend beside the axes."""
    from matplotlib.legend_handler import HandlerTuple

    x0, y0, x1, y1 = frame or scene.bounds
    pad = 0.0 if frame else 0.02 * max(max(x1 - x0, 1e-3), max(y1 - y0, 1e-3))
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.tick_params(labelsize=8)
    counts_txt = f"{len(scene.places):,} places, {len(scene.edges):,} edges, {len(scene.objects):,} objects"
    # Names come from files and perception labels: plain text, never mathtext (`$\frac{$`).
    ax.set_title(f"{title or scene.name}\n{counts_txt}", fontsize=10, parse_math=False)
    # wrapped: the legend stands in the ~3 in right of the axes, and a longer line was cut off
    labels = [textwrap.fill((h[0] if isinstance(h, tuple) else h).get_label(), LEGEND_WIDTH, break_long_words=False)
              for h in legend]
    leg = ax.legend(handles=legend, labels=labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                    frameon=False, handler_map={tuple: HandlerTuple(ndivide=1)})
    for text in leg.get_texts():
        text.set_parse_math(False)
