"""`sgplan goal SCENE`: sample a seeded DNF goal formula for a scene or problem."""

from __future__ import annotations

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, SEED, example
from sgplan.errors import InputError
from sgplan.goals import SAFE, VISITED_PLACE


@click.command(epilog=example("sgplan goal problems/office.problem.json -n 3 -k 3 --seed 1"))
@click.argument("scene_file", metavar="SCENE", type=PATH)
@click.option("--clauses", "-n", type=click.IntRange(1, 1000), default=3, show_default=True, help="Clauses (Ands) in the DNF, 1-1000.")
@click.option("--literals", "-k", type=click.IntRange(1, 100), default=3, show_default=True, help="Distinct literals per clause, 1-100.")
@click.option("--seed", "-s", type=SEED, default=0, show_default=True, help="Random seed, 0 to 2^32-1 (same seed, same goal).")
@click.option("--visit-avoid-only", is_flag=True, help=f"Only {VISITED_PLACE} literals (no {SAFE}).")
@click.option("--problem", "problem_file", type=PATH, default=None,
              help="Take the start place and suspicious objects from this problem (default: SCENE if it is a problem).")
@click.option("--start", "start_place", default=None, help="Start place id when no problem is given (default: first traversable place).")
@paused_command
def command(scene_file: str, clauses: int, literals: int, seed: int, visit_avoid_only: bool,
            problem_file: str | None, start_place: str | None) -> None:
    """Print a goal: an Or of CLAUSES Ands of LITERALS visit/avoid/inspect literals each."""
    from sgplan.goals import format_goal
    from sgplan.bench.sampler import sample_goal
    from sgplan.load import load_any
    from sgplan.problem import load_problem
    from sgplan.scene.listing import id_hint

    scene, prob = load_any(scene_file)
    if problem_file is not None:
        prob = load_problem(problem_file, scene=scene)
    suspicious: list[str] = []
    if prob is not None:
        suspicious = list(prob.suspicious)
        start = start_place or prob.start_place.id
    else:
        start = start_place or next((p.id for p in scene.places if p.traversable), "")
        if not start:
            raise InputError(f"{scene_file}: no traversable place to start from")
    if start not in scene.place_index:
        raise InputError(f"unknown place id {start!r}{id_hint(scene, 'place', start)}")
    kinds = ("visit", "avoid") if visit_avoid_only else ("visit", "avoid", "inspect")
    click.echo(format_goal(sample_goal(scene, suspicious, start, clauses, literals, seed, kinds=kinds)))
