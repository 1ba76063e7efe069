"""The interactive view (`sgplan show FILE -o view.html`): one self-contained HTML file (Bokeh,
its JavaScript inline, nothing fetched) that opens offline. Pan and zoom; hover a place, object
or region for its id, label, terrain and region; a checkbox per layer; a box that finds an id
and centres it. On a large scene the place graph and the place outlines, which cannot be seen
at the overview's zoom, are drawn only once zoomed in. Bokeh is imported only here, so no other
command pays for it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from sgplan.render import view_data as data
from sgplan.render.canvas import Box
from sgplan.render.style import AVOID_COLOUR, EXPLAIN_COLOURS, GOAL_COLOUR

if TYPE_CHECKING:
    from sgplan.render.figure import Subject

DETAIL_PLACES = 10_000  # from this many places the overview draws the places as one picture
MANY_REGIONS = 60  # from this many regions, their marks wait until zoomed in
DETAIL_SPAN = 150.0  # m: the view span below which the detail layers are drawn
HAND = "#1f4fd1"

# Layer visibility: a layer shows when its box is ticked; its detail renderers (place outlines,
# edges, region marks on a large scene) only when the view is narrower than `limit`, its coarse
# ones (the places as one picture) only when it is wider. One function for both events.
_VISIBILITY = """
const span = Math.max(xr.end - xr.start, yr.end - yr.start);
for (let i = 0; i < names.length; i++) {
  const on = boxes.active.includes(i);
  for (const r of layers[names[i]]) r.visible = on;
  for (const r of detail[names[i]] || []) r.visible = on && span < limit;
  for (const r of coarse[names[i]] || []) r.visible = on && span >= limit;
}
"""
# Find an id among the places, objects and regions; centre it and ring it.
_FIND = """
const want = finder.value.trim();
for (const src of sources) {
  const i = src.data.id.indexOf(want);
  if (i < 0) continue;
  const x = src.data.x[i], y = src.data.y[i];
  const half = Math.min(Math.max(xr.end - xr.start, yr.end - yr.start), 40) / 2;
  xr.setv({start: x - half, end: x + half});
  yr.setv({start: y - half, end: y + half});
  found.data = {x: [x], y: [y]};
  status.text = want + " at " + x.toFixed(2) + ", " + y.toFixed(2);
  return;
}
found.data = {x: [], y: []};
status.text = want ? "no place, object or region " + want : "";
"""


def view_html(s: Subject, title: str | None, frame: Box | None) -> bytes:
    """The view of `s` as the bytes of one HTML file."""
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    layout = _layout(s, title or s.scene.name, frame)
    return file_html(layout, resources=INLINE, title=title or s.scene.name).encode()


@dataclass
class _Layers:
    """The renderers of each layer by name: those always shown with it, its detail (drawn only
    zoomed in) and its coarse ones (drawn only zoomed out); the sources the find box searches."""

    always: dict[str, list] = field(default_factory=dict)
    detail: dict[str, list] = field(default_factory=dict)
    coarse: dict[str, list] = field(default_factory=dict)
    sources: list = field(default_factory=list)

    def add(self, name: str, always: list = (), detail: list = (), coarse: list = ()) -> None:  # type: ignore[assignment]
        for group, rs in ((self.always, always), (self.detail, detail), (self.coarse, coarse)):
            group.setdefault(name, []).extend(rs)

    def names(self) -> list[str]:
        return [n for n in self.always if self.always[n] or self.detail.get(n) or self.coarse.get(n)]


def _layout(s: Subject, title: str, frame: Box | None) -> Any:
    from bokeh.layouts import column, row
    from bokeh.models import CheckboxGroup, Div, TextInput

    plot = _plot(s, title, frame)
    layers = _layers(plot, s)
    _legend_beside(plot)
    names = layers.names()
    boxes = CheckboxGroup(labels=names, active=list(range(len(names))), inline=True, name="layers")
    _zoom_levels(plot, layers, names, boxes)
    finder, status = TextInput(placeholder="find an id", name="find", width=180), Div(text="", name="status")
    _find(plot, finder, status, layers.sources)
    return column(row(finder, status), boxes, plot)


def _zoom_levels(plot: Any, layers: _Layers, names: list[str], boxes: Any) -> None:
    """Who shows at the first paint, and the callback that keeps it so on ticks and zooms."""
    from bokeh.models import CustomJS

    pick = {k: {n: getattr(layers, k).get(n, []) for n in names} for k in ("always", "detail", "coarse")}
    show = CustomJS(args=dict(boxes=boxes, names=names, layers=pick["always"], detail=pick["detail"], coarse=pick["coarse"],
                              limit=DETAIL_SPAN, xr=plot.x_range, yr=plot.y_range), code=_VISIBILITY)
    boxes.js_on_change("active", show)
    for r in (plot.x_range, plot.y_range):
        r.js_on_change("end", show)
    span = max(plot.x_range.end - plot.x_range.start, plot.y_range.end - plot.y_range.start)
    for rs in pick["detail"].values():
        for r in rs:
            r.visible = span < DETAIL_SPAN
    for rs in pick["coarse"].values():
        for r in rs:
            r.visible = span >= DETAIL_SPAN


def _find(plot: Any, finder: Any, status: Any, sources: list) -> None:
    from bokeh.models import ColumnDataSource, CustomJS

    found = ColumnDataSource(dict(x=[], y=[]), name="found")
    plot.scatter("x", "y", source=found, marker="circle", size=28, fill_color=None, line_color="#ff6600", line_width=3)
    finder.js_on_change("value", CustomJS(args=dict(finder=finder, sources=sources, xr=plot.x_range, yr=plot.y_range,
                                                    found=found, status=status), code=_FIND))


def _plot(s: Subject, title: str, frame: Box | None) -> Any:
    """The map at its scene's aspect (the ranges padded so a metre is as wide as it is high)."""
    from bokeh.models import Range1d
    from bokeh.plotting import figure

    x0, y0, x1, y1 = frame or s.scene.bounds
    pad = 0.02 * max(x1 - x0, y1 - y0, 1e-3)
    x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
    width, height = 1000, int(min(max(1000 * (y1 - y0) / (x1 - x0), 400), 720))
    grow = ((y1 - y0) * width / height - (x1 - x0)) / 2  # > 0: widen x, < 0: heighten y
    x0, x1 = (x0 - grow, x1 + grow) if grow > 0 else (x0, x1)
    y0, y1 = (y0, y1) if grow > 0 else (y0 + grow * height / width, y1 - grow * height / width)
    counts = f"{len(s.scene.places):,} places, {len(s.scene.edges):,} edges, {len(s.scene.objects):,} objects"
    plot = figure(title=f"{title}: {counts}", frame_width=width, frame_height=height, match_aspect=True,
                  tools="pan,wheel_zoom,box_zoom,reset,save", active_scroll="wheel_zoom", name="map",
                  x_range=Range1d(x0, x1), y_range=Range1d(y0, y1))
    plot.xaxis.axis_label, plot.yaxis.axis_label = "x [m]", "y [m]"
    plot.grid.visible = False
    return plot


def _legend_beside(plot: Any) -> None:
    """The legend right of the map (inside, it would cover it); a click on an entry hides it too."""
    legend = plot.legend[0]
    legend.click_policy = "hide"
    legend.label_text_font_size = "11px"
    plot.add_layout(legend, "right")


def _layers(plot: Any, s: Subject) -> _Layers:
    from sgplan.render.layers import scene_colours

    layers = _Layers()
    big = len(s.scene.places) >= DETAIL_PLACES
    hover = _places(plot, s.scene, scene_colours(s.scene), layers, big)
    edges = _edges(plot, s.scene)
    layers.add("edges", detail=edges) if big else layers.add("edges", always=edges)
    objects, object_src = _objects(plot, s)
    layers.add("objects", objects)
    layers.add("hazards", _hazards(plot, s))
    regions, region_src = _regions(plot, s)
    layers.add("regions", detail=regions) if len(s.scene.regions) >= MANY_REGIONS else layers.add("regions", regions)
    for name, draw in (("goal", _goal), ("plan", _plan), ("reasons", _reasons), ("change", _change)):
        layers.add(name, draw(plot, s))
    _place_hover(plot, *hover)
    _hover(plot, objects[-1:], [("object", "@id"), ("label", "@label"), ("place", "@place"), ("terrain", "@terrain"),
                                ("region", "@region")])
    _hover(plot, regions[-1:], [("region", "@id"), ("label", "@label")])
    layers.sources = [hover[0].data_source, object_src, region_src]
    return layers


def _place_hover(plot: Any, hover: Any, names: dict[str, list[str]]) -> None:
    """Terrain, region and its label looked up from the place's codes (see view_data.place_points)."""
    from bokeh.models import CustomJSHover, HoverTool

    look = {f"@{k}": CustomJSHover(args=dict(names=v), code="return value >= 0 ? names[value] : ''") for k, v in names.items()}
    plot.add_tools(HoverTool(renderers=[hover], point_policy="follow_mouse", formatters=look,
                             tooltips=[("place", "@id"), ("terrain", "@t{custom}"), ("region", "@g{custom}"),
                                       ("region label", "@l{custom}")]))


def _hover(plot: Any, renderers: list, tooltips: list) -> None:
    from bokeh.models import HoverTool

    if renderers:
        plot.add_tools(HoverTool(renderers=renderers, tooltips=tooltips, point_policy="follow_mouse"))


def _places(plot: Any, scene: Any, colours: dict, layers: _Layers, big: bool) -> tuple[Any, dict]:
    """Each terrain's places (rectangles as quads, other shapes as patches), the holes white, an
    invisible disk per place to hover; on a large scene the overview is one picture of them and
    the shapes wait until zoomed in. Returns the hover renderer and its code names."""
    from bokeh.models import ColumnDataSource

    shapes, keys = [], []
    for label, colour, quads, xs, ys in data.place_shapes(scene, colours):
        if len(quads["left"]):
            shapes.append(plot.quad(source=ColumnDataSource(quads), fill_color=colour, line_color="white", line_width=0.5))
        if xs:
            shapes.append(plot.patches(xs, ys, fill_color=colour, line_color="white", line_width=0.5))
        # the legend's entry: a glyph of its own, shown at every zoom (the shapes wait on a large scene)
        x, y = scene.bounds[:2]  # one empty box: the legend draws an entry from its glyph's first item
        keys.append(plot.quad(left=[x], right=[x], top=[y], bottom=[y], fill_color=colour, line_color="#999999",
                              legend_label=label))
    hx, hy = data.holes(scene)
    if hx:
        shapes.append(plot.patches(hx, hy, fill_color="white", line_color=None))
    cols, names = data.place_points(scene)
    hover = plot.circle("x", "y", radius="r", source=ColumnDataSource(cols, name="place_points"),
                        fill_alpha=0.0, line_alpha=0.0, name="places")
    if not big:
        layers.add("places", [*shapes, *keys, hover])
        return hover, names
    image, (x0, y0, dw, dh) = data.place_picture(scene, colours)
    picture = plot.image_rgba(image=[image], x=x0, y=y0, dw=dw, dh=dh)
    layers.add("places", [*keys, hover], detail=shapes, coarse=[picture])

    return hover, names


def _edges(plot: Any, scene: Any) -> list:
    from bokeh.models import ColumnDataSource

    if not scene.edges:
        return []
    src = ColumnDataSource(data.edge_segments(scene), name="edge_segments")
    return [plot.segment("x0", "y0", "x1", "y1", source=src, line_color="#3060a0", line_alpha=0.5, line_width=0.8,
                         name="edges")]


def _objects(plot: Any, s: Subject) -> tuple[list, Any]:
    from bokeh.models import ColumnDataSource

    src = ColumnDataSource(data.object_points(s.scene), name="object_points")
    boxes = [o.footprint for o in s.scene.objects if o.footprint is not None]
    out = []
    if boxes:
        xs = [[float(x) for x, _ in b] for b in boxes]
        ys = [[float(y) for _, y in b] for b in boxes]
        out.append(plot.patches(xs, ys, fill_color="#8b4513", line_color="black", line_width=0.5))
    disks = plot.circle("x", "y", radius="r", source=src, fill_color="#8b4513", fill_alpha=0.85, line_color="black",
                        line_width=0.5, name="objects", legend_label=f"objects ({len(s.scene.objects)})")
    return [*out, disks], src


def _regions(plot: Any, s: Subject) -> tuple[list, Any]:
    from bokeh.models import ColumnDataSource

    src = ColumnDataSource(data.region_points(s.scene, s.pos), name="region_points")
    if not s.scene.regions:
        return [], src
    marks = plot.scatter("x", "y", source=src, marker="square", size=7, fill_color="white", line_color="#444444",
                         name="regions", legend_label=f"regions ({len(src.data['id'])})")
    if len(s.scene.regions) >= MANY_REGIONS:  # their ids on hover; thousands of texts would slow the page
        return [marks], src
    text = plot.text("x", "y", text="id", source=src, text_font_size="9px", text_color="#444444", text_align="center",
                     y_offset=-6)
    return [text, marks], src


def _hazards(plot: Any, s: Subject) -> list:
    susp = dict(s.problem.suspicious) if s.problem is not None else {}
    if not susp:
        return []
    objs = [s.scene.object(o) for o in susp]
    xs, ys = [o.xy[0] for o in objs], [o.xy[1] for o in objs]
    done = s.steps.inspected | s.steps.inspected_before  # a hazard inspected is gone: faint
    disks = plot.circle(xs, ys, radius=[susp[o.id] for o in objs], fill_color="#e61a1a",
                        fill_alpha=[0.07 if o.id in done else 0.25 for o in objs],
                        line_color="#cc0000", legend_label=f"hazards ({len(objs)})")
    cross = plot.scatter(xs, ys, marker="x", size=10, line_color="#d00000", line_width=2, legend_label=f"hazards ({len(objs)})")
    return [disks, cross]


def _goal(plot: Any, s: Subject) -> list:
    out = []
    for ids, colour, dash, what in ((s.goal.visit, GOAL_COLOUR, "solid", "goal: visit"),
                                    (s.goal.avoid, AVOID_COLOUR, "solid", "goal: avoid"),
                                    (s.goal.targets, GOAL_COLOUR, "dashed", "goal: put at")):
        xs, ys = data.outlines_of(s.scene, ids)
        if len(xs):
            out.append(plot.line(xs, ys, line_color=colour, line_width=3, line_dash=dash, legend_label=f"{what} ({len(ids)})"))
    objects = [s.scene.object_index[o] for o in s.goal.objects if o in s.scene.object_index]
    if objects:
        out.append(plot.scatter([o.xy[0] for o in objects], [o.xy[1] for o in objects], marker="circle", size=16,
                                fill_color=None, line_color=GOAL_COLOUR, line_width=3, legend_label=f"goal objects ({len(objects)})"))
    return out + _labels(plot, s.labels)


def _labels(plot: Any, labels: list) -> list:
    if not labels:
        return []
    return [plot.text([xy[0] for xy, _t, _c in labels], [xy[1] for xy, _t, _c in labels], text=[t for _xy, t, _c in labels],
                      text_color=[c for _xy, _t, c in labels], text_font_size="11px", x_offset=5, y_offset=-5,
                      text_font_style="bold")]


def _plan(plot: Any, s: Subject) -> list:
    out = []
    if s.problem is not None:
        sx, sy = s.problem.robot.start_xy
        out.append(plot.scatter([sx], [sy], marker="star", size=20, fill_color="#ffd700", line_color="black",
                                legend_label="robot start"))
    paths = [p for p in s.steps.trajectory if len(p) >= 2]
    if paths:
        out.append(plot.multi_line([[x for x, _ in p] for p in paths], [[y for _, y in p] for p in paths], line_color="#d00000",
                                   line_width=2.5, legend_label=f"trajectory ({len(paths)} moves)"))
    done = [s.scene.object(o).xy for o in sorted(s.steps.inspected) if o in s.scene.object_index]
    if done:
        out.append(plot.scatter([x for x, _ in done], [y for _, y in done], marker="circle", size=14, fill_color=None,
                                line_color="#00a000", line_width=3, legend_label=f"inspected ({len(done)})"))
    for marker, at, what in (("triangle", [h for h, _ in s.steps.picks], "robot at a pick"),
                             ("inverted_triangle", [h for h, _o, _p in s.steps.puts], "robot at a put")):
        if at:
            out.append(plot.scatter([x for x, _ in at], [y for _, y in at], marker=marker, size=11, fill_color=HAND,
                                    line_color=HAND, legend_label=f"{what} ({len(at)})"))
    return out


def _reasons(plot: Any, s: Subject) -> list:
    from sgplan.render.style import EXPLAIN_LABELS

    out = []
    for r in s.reasons:
        colour = EXPLAIN_COLOURS[r.kind]
        xs, ys = data.outlines_of(s.scene, r.filled)
        if len(xs):
            out.append(plot.patch(xs, ys, fill_color=colour, fill_alpha=0.45, line_color=colour, line_width=2,
                                  legend_label=f"{EXPLAIN_LABELS[r.kind][0]} ({len(r.filled)})"))
        xs, ys = data.outlines_of(s.scene, r.outlined)
        if len(xs):
            out.append(plot.line(xs, ys, line_color=colour, line_width=3, line_dash="dashed"))
        if r.ends:
            (ax, ay), (bx, by) = r.ends
            out.append(plot.segment([ax], [ay], [bx], [by], line_color=colour, line_width=3, line_dash="dotted"))
    labels = [(xy, i, EXPLAIN_COLOURS[r.kind]) for r in s.reasons for i, xy in _where(s, r.ids)]
    return out + _labels(plot, labels)


def _where(s: Subject, ids: tuple[str, ...]) -> list:
    from sgplan.render.canvas import positions

    return positions(s.scene, s.pos, ids)


def _change(plot: Any, s: Subject) -> list:
    """A repair: the old plan's remaining route dashed, what changed outlined (sgplan.render.change)."""
    from sgplan.render.change import ADDED, CHANGED, OLD_ROUTE, REMOVED

    ch = s.change
    if ch is None:
        return []
    out = []
    paths = [p for p in ch.route if len(p) >= 2]
    if paths:
        out.append(plot.multi_line([[x for x, _ in p] for p in paths], [[y for _, y in p] for p in paths], line_color=OLD_ROUTE,
                                   line_width=2.5, line_dash="dashed", legend_label=f"old route, from step {ch.done}"))
    d = ch.diff
    for scene, ids, colour, dash, what in ((s.scene, d.places.added, ADDED, "solid", "places added"),
                                           (ch.old, d.places.removed, REMOVED, "dashed", "places removed"),
                                           (s.scene, [c.id for c in d.places.changed], CHANGED, "solid", "places changed")):
        xs, ys = data.outlines_of(scene, ids)
        if len(xs):
            out.append(plot.line(xs, ys, line_color=colour, line_width=3, line_dash=dash, legend_label=f"{what} ({len(ids)})"))
    for scene, ids, colour, what in ((s.scene, d.objects.added, ADDED, "objects added"), (ch.old, d.objects.removed, REMOVED, "objects removed"),
                                     (s.scene, [c.id for c in d.objects.changed], CHANGED, "objects changed"),
                                     (s.scene, [m.id for m in d.moved], CHANGED, "objects moved")):
        xy = [scene.object(i).xy for i in ids if i in scene.object_index]
        if xy:
            out.append(plot.scatter([x for x, _ in xy], [y for _, y in xy], marker="circle", size=16, fill_color=None,
                                    line_color=colour, line_width=3, legend_label=f"{what} ({len(xy)})"))
    if d.moved:
        out.append(plot.segment([m.from_xy[0] for m in d.moved], [m.from_xy[1] for m in d.moved], [m.to_xy[0] for m in d.moved],
                                [m.to_xy[1] for m in d.moved], line_color=CHANGED, line_width=2.5))
    return out + _labels(plot, [(xy, i, CHANGED) for i, xy in ch.points(s.scene)])
