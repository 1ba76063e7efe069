"""`sgplan diff OLD NEW`: what changed between two scene graphs, by node id."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, FiniteFloat, example
from sgplan.errors import InputError

if TYPE_CHECKING:
    from sgplan.affects import Affects
    from sgplan.scene.diff import SceneDiff
    from sgplan.scene.model import SceneGraph


@click.command(epilog=example("sgplan generate city --seed 1 -o a.json && sgplan generate city --seed 2 -o b.json",
                              "sgplan diff a.json b.json --move-threshold 0.2",
                              "sgplan solve problems/office.problem.json -o plan.json",
                              "sgplan diff problems/scenes/office.scene.json problems/office.problem.json "
                              "--plan plan.json --problem problems/office.problem.json --done 1 --json"))
@click.argument("old", type=PATH)
@click.argument("new", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print the sgplan-diff/1 document.")
@click.option("--move-threshold", type=FiniteFloat(0.0, 1e7), default=0.5, show_default=True,
              help="An object counts as moved when it moved farther than this (metres).")
@click.option("--plan", "plan_file", type=PATH, default=None, help="Also say whether this plan still verifies on NEW.")
@click.option("--problem", "problem_file", type=PATH, default=None, help="With --plan: the plan's problem (on OLD).")
@click.option("--done", type=click.IntRange(0, 1_000_000), default=0, show_default=True,
              help="With --plan: motion steps already executed (on OLD); the rest is checked on NEW.")
@paused_command
def command(old: str, new: str, as_json: bool, move_threshold: float, plan_file: str | None, problem_file: str | None,
            done: int) -> None:
    """Places, edges, objects and regions added, removed or changed from OLD to NEW (any scene
    format sgplan reads; a problem file stands for its scene). Exit 0 whether or not anything
    changed."""
    from sgplan.load import load_any
    from sgplan.scene.diff import diff_scenes

    if (plan_file is None) != (problem_file is None):
        raise InputError("--plan and --problem go together")
    if done and plan_file is None:
        raise InputError("--done needs --plan and --problem")
    old_scene, new_scene = load_any(old)[0], load_any(new)[0]
    d = diff_scenes(old_scene, new_scene, move_threshold)
    affects = None if plan_file is None else _affects(plan_file, problem_file, new_scene, done)  # type: ignore[arg-type]
    if as_json:
        out: dict[str, Any] = d.to_json()
        if affects is not None:
            out["affects"] = affects.to_json()
        click.echo(json.dumps(out))
        return
    _print(d, f"{old} -> {new}", affects)


def _affects(plan_file: str, problem_file: str, new_scene: SceneGraph, done: int) -> Affects:
    from sgplan.affects import remaining_affects
    from sgplan.plan import load_plan
    from sgplan.problem import load_problem

    return remaining_affects(load_plan(plan_file), load_problem(problem_file), done, new_scene)


def rows(d: SceneDiff) -> list[list[str]]:
    """One row per change: layer, change, id, detail."""
    out: list[list[str]] = []
    for layer, ld in (("place", d.places), ("object", d.objects), ("region", d.regions)):
        out += [[layer, "added", i, ""] for i in ld.added]
        out += [[layer, "removed", i, ""] for i in ld.removed]
        out += [[layer, "changed", c.id, ", ".join(c.what)] for c in ld.changed]
    out += [["object", "moved", m.id, f"{m.distance:.2f} m to {m.to_xy[0]:.2f}, {m.to_xy[1]:.2f}"] for m in d.moved]
    out += [["edge", "added", f"{a} - {b}", ""] for a, b in d.edges_added]
    out += [["edge", "removed", f"{a} - {b}", ""] for a, b in d.edges_removed]
    return out


def _print(d: SceneDiff, title: str, affects: Affects | None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if d.empty:
        console.print(f"{title}: no changes (objects moved {d.move_threshold:g} m or less are not counted)", highlight=False)
    else:
        t = Table(title=title, min_width=len(title) + 4)
        for c in ("layer", "change", "id", "detail"):
            t.add_column(c)
        for r in rows(d):
            t.add_row(*r)
        console.print(t)
    if affects is not None:
        verdict = "still valid" if affects.valid else f"broken at step {affects.first_broken}" if affects.first_broken is not None else "broken"
        console.print(f"plan: {verdict}: {affects.reason}", highlight=False, markup=False)
