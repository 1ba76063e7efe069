"""Where to look: the windows a picture frames, around what a plan's explanation names (one per
reason), around the inspections, picks and puts of a solved plan on a large scene, and the
frame the user asks for (`--focus ID,...`, `--bbox X0,Y0,X1,Y1`)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from sgplan.errors import InputError
from sgplan.render.canvas import XY, Box, positions
from sgplan.render.explain import Named
from sgplan.render.plan_layers import Steps
from sgplan.scene.model import SceneGraph

MAX_INSETS = 6
MIN_SPAN = 8.0  # m: an inset shows at least a few robot lengths around what it is about
LARGE_SPAN = 120.0  # m: a solved plan's steps get insets on a scene wider than this


@dataclass(frozen=True)
class Window:
    """A part of the scene an inset shows, what it is about, and the ids it is about."""

    box: Box
    title: str
    ids: tuple[str, ...] = ()


def around(points: Iterable[XY], min_span: float = MIN_SPAN) -> Box | None:
    """A square box around the points, padded; None without points."""
    pts = list(points)
    if not pts:
        return None
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    span = max(max(xs) - min(xs), max(ys) - min(ys))
    half = max(span * 1.3, min_span) / 2
    return (cx - half, cy - half, cx + half, cy + half)


def reason_windows(reasons: Sequence[Named], start: XY | None) -> list[Window]:
    """One window per reason around what it names: for a cut, the cut places and the start
    (the goal place it separates may be anywhere), else all its points."""
    out = []
    for r in reasons:
        pts = list(r.focus)
        if r.kind == "cut" and start is not None and r.filled:
            pts.append(start)
        box = around(pts)
        if box is not None:
            out.append(Window(box, f"{r.kind} {', '.join(r.ids[:4])}{' ...' if len(r.ids) > 4 else ''}", r.ids))
    return out


def step_windows(scene: SceneGraph, steps: Steps) -> list[Window]:
    """On a scene wider than LARGE_SPAN, windows around the plan's inspections, picks and puts
    (the robot and the object), those that overlap merged."""
    x0, y0, x1, y1 = scene.bounds
    if max(x1 - x0, y1 - y0) <= LARGE_SPAN:
        return []
    objects = scene.object_index
    events = [([objects[o].xy], f"inspect {o}", (o,)) for o in sorted(steps.inspected) if o in objects]
    events += [([here, objects[o].xy], f"pick {o}", (o,)) for here, o in steps.picks if o in objects]
    events += [([here, put], f"put {o}", (o,)) for here, o, put in steps.puts]
    windows = [Window(b, title, ids) for pts, title, ids in events if (b := around(pts, 2 * MIN_SPAN)) is not None]
    return merged(windows)


def merged(windows: list[Window]) -> list[Window]:
    """The windows, those that overlap one (in order)."""
    out: list[Window] = []
    for w in windows:
        hit = next((i for i, o in enumerate(out) if _overlap(o.box, w.box)), None)
        if hit is None:
            out.append(w)
            continue
        o = out[hit]
        box = around([o.box[:2], o.box[2:], w.box[:2], w.box[2:]], 0.0)
        out[hit] = Window(box, f"{o.title}, {w.title}", (*o.ids, *w.ids))  # type: ignore[arg-type]
    return out


def _overlap(a: Box, b: Box) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def focus_box(scene: SceneGraph, pos: dict[str, XY], ids: Sequence[str]) -> Box:
    """The frame around these place, object or region ids; InputError for an id the scene has not."""
    found = dict(positions(scene, pos, ids))
    missing = [i for i in ids if i not in found]
    if missing:
        raise InputError(f"--focus: {missing[0]!r} is no place, object or region of the scene")
    index = scene.place_position
    pts = [xy for i in ids for xy in (_place_corners(scene, index[i]) if i in index else [found[i]])]
    box = around(pts)
    assert box is not None
    return box


def _place_corners(scene: SceneGraph, i: int) -> list[XY]:
    x0, y0, x1, y1 = scene.places[i].polygon.bounds
    return [(x0, y0), (x1, y1)]


def parse_bbox(text: str) -> Box:
    """`X0,Y0,X1,Y1` in metres, X0 < X1 and Y0 < Y1; InputError otherwise."""
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals) or vals[0] >= vals[2] or vals[1] >= vals[3]:
        raise InputError(f"--bbox: expected X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1, got {text[:60]!r}")
    return (vals[0], vals[1], vals[2], vals[3])


def parse_focus(text: str) -> tuple[str, ...]:
    ids = tuple(dict.fromkeys(i.strip() for i in text.split(",") if i.strip()))
    if not ids:
        raise InputError("--focus: expected ID[,ID...]")
    return ids
