"""`sgplan info FILE`: counts for a scene or problem file, or its nodes one per row (`--list`)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, POINT, FiniteFloat, example
from sgplan.errors import InputError

if TYPE_CHECKING:
    from sgplan.problem import Problem
    from sgplan.scene.listing import Query, Row
    from sgplan.scene.model import SceneGraph

LISTS = {"places": "place", "objects": "object", "regions": "region"}


@click.command(epilog=example("sgplan info problems/alley.problem.json", "sgplan generate grid --seed 1 -o - | sgplan info -",
                              "sgplan info problems/scenes/b45_mesh_places.json --list regions --label lounge --json",
                              "sgplan info problems/b45.problem.json --list objects --near -18.7,-4.2 --within 3"))
@click.argument("file", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print the counts as one JSON object (with --list: one JSON object per line).")
@click.option("--list", "layer", type=click.Choice(list(LISTS)), default=None,
              help="List the nodes of one layer: id, label, position, region (objects: their place, and for a problem "
                   "whether suspicious or movable).")
@click.option("--label", default=None, help="With --list: only nodes with this label (whole label, case-insensitive).")
@click.option("--near", type=POINT, default=None, help="With --list: sort by distance from X,Y.")
@click.option("--within", type=FiniteFloat(0.0, 1e7), default=None, help="With --near: only nodes at most this many metres away.")
@paused_command
def command(file: str, as_json: bool, layer: str | None, label: str | None, near: tuple[float, float] | None,
            within: float | None) -> None:
    """Print places, edges, objects, regions, components and traversable area of FILE (`-`: stdin;
    for a problem with a mesh, also the number of obstacles cut from it); with --list, its nodes."""
    from sgplan.load import load_any
    from sgplan.scene.listing import Query

    if layer is None and (label is not None or near is not None):
        raise InputError("--label and --near need --list places|objects|regions")
    if within is not None and near is None:
        raise InputError("--within needs --near X,Y")
    scene, prob = load_any(file)
    if layer is not None:
        _list(scene, prob, Query(LISTS[layer], label, near, within), as_json)
        return
    counts = scene.counts()
    if prob is not None:
        counts = {**counts, "suspicious": len(prob.suspicious), "start_place": prob.start_place.id}
        if prob.mesh is not None:  # connected obstacles cut from the mesh at the robot's height
            counts["mesh_obstacles"] = scene.mesh_obstacle_count
    if as_json:
        click.echo(json.dumps(counts))
        return
    _table(f"{scene.name} ({file})", ["quantity", "value"], [[k, f"{v:,.3f}" if isinstance(v, float) else str(v)] for k, v in counts.items()])


def _list(scene: SceneGraph, prob: Problem | None, q: Query, as_json: bool) -> None:
    from sgplan.scene.listing import label_hint, label_ids, rows

    if q.label is not None and not label_ids(scene, q.kind, q.label):
        raise InputError(f"--label: no {q.kind} is labelled {q.label!r}{label_hint(scene, q.kind, q.label)}")
    got = rows(scene, q, suspicious=None if prob is None else set(prob.suspicious), movable=() if prob is None else prob.movable)
    if as_json:
        for r in got:
            click.echo(json.dumps(r.to_json()))
        return
    if not got:
        click.echo(f"{scene.name}: no {q.kind} matches", err=True)
        return
    cols = _columns(got)
    _table(f"{scene.name}: {len(got)} {q.kind}{'s' if len(got) != 1 else ''}", cols, [[_cell(r, c) for c in cols] for r in got])


def _columns(got: list[Row]) -> list[str]:
    """The fields some row has, in Row's order: a column no row fills is left out."""
    present = {k for r in got for k in r.to_json()}
    return [c for c in ("id", "label", "position", "region", "traversable", "place", "places", "suspicious", "movable", "distance") if c in present]


def _cell(r: Row, column: str) -> str:
    v = r.to_json().get(column)
    if v is None:
        return ""
    if column == "position":
        return f"{v[0]:.2f}, {v[1]:.2f}"  # type: ignore[index]
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def _table(title: str, columns: list[str], body: list[list[str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title, min_width=len(title) + 4)  # a title wrapped mid-word to a narrow table reads badly
    for i, c in enumerate(columns):
        t.add_column(c, justify="right" if i and c in ("value", "places", "distance") else "left")
    for row in body:
        t.add_row(*row)
    Console().print(t)
