"""Pictures of scenes, problems and plans: PNG, SVG or PDF (matplotlib, `figure`), or the
interactive HTML view (Bokeh, `interactive`, imported only for `.html`). The format is the
output's extension (`formats`).

Everything is drawn with collections (one artist per layer, not one per place) so a city of
~18,000 places renders in a few seconds.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sgplan.io import atomic_write_bytes
from sgplan.render.canvas import Box
from sgplan.render.formats import FORMATS, picture_format
from sgplan.render.style import BLOCKED, EXPLAIN_COLOURS, TERRAIN_COLOURS, terrain_colour
from sgplan.scene.model import SceneGraph

if TYPE_CHECKING:
    from sgplan.plan import Plan
    from sgplan.problem import Problem

__all__ = ["BLOCKED", "EXPLAIN_COLOURS", "FORMATS", "TERRAIN_COLOURS", "Drawing", "Marked", "picture_format",
           "render", "render_bytes", "render_png", "terrain_colour"]


@dataclass(frozen=True)
class Marked:
    """One reason of a plan's explanation as drawn: its kind, the ids (places, objects) it marked,
    and the pixel box of those marks on the overview (x0, y0, x1, y1 from the top left of the PNG)."""

    kind: str
    ids: tuple[str, ...]
    box: tuple[int, int, int, int] | None


@dataclass(frozen=True)
class Drawing:
    """What `render` drew beyond the scene: each reason of the plan's explanation, and the insets
    (their titles, and the ids each is about)."""

    explained: tuple[Marked, ...] = ()
    insets: tuple[tuple[str, tuple[str, ...]], ...] = ()


def render(scene: SceneGraph, out: str | Path, **how: Any) -> Drawing:
    """Draw `scene` (see `render_bytes`) to `out`, in the format its extension names."""
    data, drawing = render_bytes(scene, picture_format(out), **how)
    atomic_write_bytes(out, data)  # temp file beside `out`, then os.replace
    return drawing


def render_png(scene: SceneGraph, **how: Any) -> tuple[bytes, Drawing]:
    return render_bytes(scene, "png", **how)


def render_bytes(
    scene: SceneGraph,
    fmt: str = "png",
    *,
    problem: Problem | None = None,
    plan: Plan | None = None,
    highlight_places: Iterable[str] = (),
    place_path: Sequence[str] = (),
    title: str | None = None,
    dpi: int = 150,
    frame: Box | None = None,
    change: Any = None,
) -> tuple[bytes, Drawing]:
    """`scene` (and the problem's start, goal and hazards, the plan's trajectory and steps, the
    reasons it is not solved) as the bytes of a `fmt` file, and what was drawn beyond the scene.
    `frame`: show only this box (x0, y0, x1, y1) of the scene; `change`: a repair's old route and
    what changed (`sgplan.render.change.change_of`)."""
    from sgplan.render.figure import subject

    s = subject(scene, problem, plan, tuple(highlight_places), tuple(place_path), change)
    if fmt == "html":
        from sgplan.render.interactive import view_html

        return view_html(s, title, frame), Drawing()
    return _still(s, fmt, title, dpi, frame)


def _still(s: Any, fmt: str, title: str | None, dpi: int, frame: Box | None) -> tuple[bytes, Drawing]:
    from sgplan.render.figure import figure
    from sgplan.render.formats import figure_bytes

    fig, main, found = figure(s, frame, title, dpi)
    data = figure_bytes(fig, fmt, dpi)
    marked = tuple(Marked(r.kind, r.ids, _pixel_box(fig, main, list(r.points))) for r in s.reasons)
    return data, Drawing(marked, tuple((w.title, w.ids) for w in found))


def _pixel_box(fig: Any, ax: Any, xy: list) -> tuple[int, int, int, int] | None:
    """The extent of these data points in the saved PNG's pixels, from its top left (None: no points)."""
    import numpy as np

    if not xy:
        return None
    px = ax.transData.transform(np.asarray(xy, dtype=float))
    height = fig.bbox.height
    (x0, y0), (x1, y1) = px.min(axis=0), px.max(axis=0)
    return (int(x0), int(height - y1), int(np.ceil(x1)), int(np.ceil(height - y0)))
