"""`sgplan solve`: plan for a problem file, or for a scene with --start/--goal given in the shell.

The solver, the scene model and rich are imported inside the command, after the planner worker
has been started, so that the worker's start-up overlaps them and `sgplan solve --help` stays
fast."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import click

from sgplan.commands import batch
from sgplan.choices import OBJECT_MODES, SPECS, SolveOptions
from sgplan.commands._options import PATH, FiniteFloat, example, solve_option
from sgplan.commands.inputs import SceneInputs, build_problem
from sgplan.errors import InputError, Infeasible, PlannerTimeout
from sgplan.goals import VISITED_PLACE

if TYPE_CHECKING:
    from rich.console import Console

    from sgplan.problem import Problem
    from sgplan.solve import SolveResult



@click.command(epilog=example("sgplan solve problems/alley.problem.json -o plan.json --png plan.png",
                              f"sgplan solve problems/scenes/alley.scene.json --start 1,1.5 --goal '({VISITED_PLACE} P6)' -o -",
                              "sgplan solve problems/alley.problem.json --goals problems/alley.goals.jsonl -o plans.jsonl"))
@click.argument("file", type=PATH)
@click.option("-o", "--output", default=None, help="Plan JSON to write; '-' for stdout (nothing else goes there).")
@click.option("--png", default=None, type=PATH, help="Also draw the plan on the scene: .png, .svg, .pdf or .html by extension.")
@solve_option("encoding", help="auto: direct or relaxed, chosen from the goal and the scene before planning.")
@solve_option("objects", help="incremental | all | goal | O1,O2,...")
@solve_option("time_limit", help=f"Overall limit in seconds, {SPECS['time_limit'].bounds()}.")
@solve_option("seed", help="Random seed, 0 to 2^32-1.")
@solve_option("search",
              help="cost: shortest drive (optimal A* on relaxed tasks, capped, then weighted A*); fast: lama-first, "
                   "ignores costs; or a Fast Downward alias or --search string.")
@solve_option("max_skeletons", help=f"Skeletons per task before new facts are required, {SPECS['max_skeletons'].span()}.")
@solve_option("samples", help=f"Samples per optimistic pose, {SPECS['samples'].span()}.")
@solve_option("state_space", help="OMPL state space for repairs.")
@click.option("--planner", "driver", default=None, type=PATH, help="Fast Downward driver (fast-downward.py); default: the one up-fast-downward installs.")
@click.option("--start", default=None, help="Robot start X,Y, or a place or object id (a clear point in the place, or beside the object); for a problem file, in place of its start.")
@click.option("--goal", default=None, help="Goal formula in PDDL syntax over scene ids and labels; for a problem file, in place of its goal.")
@click.option("--suspicious", default=None, help="Comma-separated suspicious object ids ('' for none); for a problem file, in place of its own.")
@click.option("--movable", default=None,
              help="Comma-separated ids of objects the robot may pick and put down (the retrieval domain); for a problem file, in place of its own.")
@click.option("--hazard-radius", type=FiniteFloat(0.0, 1000.0), default=1.0, show_default=True,
              help="Scene input: hazard radius of suspicious objects, 0-1000 m (below --inspect-range).")
@click.option("--radius", type=FiniteFloat(0.0, 100.0), default=0.3, show_default=True, help="Scene input: robot footprint radius, 0-100 m.")
@click.option("--inspect-range", type=FiniteFloat(0.0, 1000.0), default=3.0, show_default=True, help="Scene input: inspection range, 0-1000 m.")
@click.option("--goals", default=None, type=PATH,
              help="Batch: a JSON-lines file of goals ('-': standard input), one plan line each to -o; the options above are their defaults.")
@click.option("--workers", type=click.IntRange(1, 64), default=1, show_default=True, help="Batch: processes solving the lines, 1-64.")
def command(file: str, output: str | None, png: str | None, encoding: str, objects: str, time_limit: float, seed: int, search: str,
            max_skeletons: int, samples: int, state_space: str, driver: str | None, start: str | None, goal: str | None, suspicious: str | None,
            movable: str | None, hazard_radius: float, radius: float, inspect_range: float, goals: str | None, workers: int) -> None:
    """Solve FILE (a problem, or a scene with --start and --goal), print the plan on stderr and,
    with -o, write it (with --png, its picture too).

    Exit 0 when solved, 5 when infeasible, 4 on time-out; -o's plan JSON is written in every
    one of these cases (its status says which). Without -o nothing is written.
    With --goals, one plan line per goal line to -o; the exit code is the worst the lines met.
    """
    def options() -> SolveOptions:
        return _solve_options(encoding, objects, time_limit, seed, search, max_skeletons, samples, state_space, driver)

    from sgplan.task.searchcheck import check_search

    check_search(search, Path(driver) if driver is not None else None)  # before any planning, batch or not
    scene_inputs = SceneInputs(start, suspicious, hazard_radius, radius, inspect_range, movable)
    if goals is not None or workers != 1:
        _batch(file, goals, output, png, goal, workers, options, scene_inputs)
        return
    from sgplan.task.runner import TaskPlanner

    # Closed when the command ends, however it ends. Its worker imports Fast Downward's translator
    # on the other core while this process imports the solver and loads the problem.
    task_planner = click.get_current_context().with_resource(TaskPlanner())
    task_planner.prestart()

    from rich.console import Console

    from sgplan.collector import kept_build, long_lived
    from sgplan.io import check_outputs
    from sgplan.solve import solve

    if png:
        from sgplan.render.formats import picture_format

        picture_format(png, "--png")  # .png, .svg, .pdf or .html, known before the work
    check_outputs((output, png), inputs=(file,))  # a bad name is reported before the work, not after
    problem = click.get_current_context().with_resource(long_lived(lambda: build_problem(file, goal, scene_inputs)))
    opts = options()
    if isinstance(opts.objects, tuple):
        missing = [o for o in opts.objects if o not in problem.suspicious]
        if missing:
            from sgplan.suggest import hint

            near = hint(missing[0], list(problem.suspicious), "suspicious objects") or f"; its suspicious objects: {', '.join(problem.suspicious) or 'none'}"
            raise InputError(f"--objects: {missing[0]!r} is not a suspicious object of {file}{near}")
    from sgplan.motion.context import SceneContext

    context = SceneContext(problem.scene, problem.robot, around=kept_build)
    console = Console(stderr=True)
    with _status(console) as progress:
        result = solve(problem, opts, progress=progress, task_planner=task_planner, context=context)
    plan = result.plan
    _write(output, png, problem, result)
    _summary(console, plan, _written(output, png))
    if plan.status == "timeout":
        raise PlannerTimeout(plan.message, details=_reasons(plan))
    if plan.status == "infeasible":
        raise Infeasible(plan.message, details=_reasons(plan))


def _reasons(plan) -> tuple[str, ...]:  # type: ignore[no-untyped-def]
    """The explanation's lines the CLI prints under the plan's one-line message; a reason that
    only repeats that message is left out (it is printed once)."""
    from sgplan.explanation import summary_line

    said = {plan.message, plan.message.removeprefix("no plan: ")}
    return tuple(dict.fromkeys(summary_line(r) for r in plan.explanation if r.message not in said))


def _write(output: str | None, png: str | None, problem: Problem, result: SolveResult) -> None:
    """The plan (`-` is stdout) and its picture, written as one set: both or neither."""
    from sgplan.io import write_outputs
    from sgplan.plan import plan_bytes

    outputs = {output: plan_bytes(result.plan)} if output is not None else {}
    if png:
        from sgplan.render import picture_format, render_bytes

        outputs[png], _drawn = render_bytes(problem.scene, picture_format(png), problem=problem, plan=result.plan,
                                          highlight_places=result.task.places if result.task else (), place_path=result.place_path,
                                          title=f"{problem.name}: {result.plan.status}, {result.plan.stats.get('path_length', 0.0):.1f} m driven")
    write_outputs(outputs)


def _solve_options(encoding: str, objects: str, time_limit: float, seed: int, search: str, max_skeletons: int,
                   samples: int, state_space: str, driver: str | None) -> SolveOptions:
    obj_sel: str | tuple[str, ...] = objects if objects in OBJECT_MODES else tuple(o.strip() for o in objects.split(",") if o.strip())
    return SolveOptions(encoding=encoding, objects=obj_sel, time_limit=time_limit, seed=seed, search=search,
                        max_skeletons=max_skeletons, samples=samples, state_space=state_space,
                        driver=Path(driver) if driver is not None else None)


def _batch(file: str, goals: str | None, output: str | None, png: str | None, goal: str | None, workers: int,
           options: Callable[[], SolveOptions], scene_inputs: SceneInputs) -> None:
    """`--goals`: the options that make no sense there are bad input, the rest are the lines' defaults."""
    if goals is None:
        raise InputError("--workers applies to a batch: give --goals FILE")
    for given, name in ((png, "--png"), (goal, "--goal")):
        if given is not None:
            raise InputError(f"{name} is for one goal; with --goals each line gives its own")
    batch.run_batch(file, goals, output, workers, scene_inputs, options)


@contextlib.contextmanager
def _status(console: Console) -> Iterator[Callable[[str], None]]:
    """A spinner with the solver's progress on a terminal; elsewhere rich would draw nothing
    (the status is transient), so no live display, and no thread refreshing it, is started."""
    if not console.is_interactive:
        yield lambda _msg: None
        return
    with console.status("solving", spinner="dots") as status:
        yield status.update


def _written(output: str | None, png: str | None) -> str:
    """The summary's last words: every file written, or that nothing was (a newcomer's plan is
    not lost without a word)."""
    files = [p for p in (output, png) if p is not None and p != "-"]
    if files:
        return f"; wrote {' and '.join(files)}"
    return "; nothing written (-o FILE saves the plan)" if output is None and png is None else ""


def _summary(console, plan, written: str) -> None:  # type: ignore[no-untyped-def]
    from rich.markup import escape
    from rich.table import Table

    st = plan.stats
    drive = f", {st['path_length']:.1f} m driven" if plan.status == "solved" and "path_length" in st else ""
    t = Table(title=f"plan: {plan.status}{drive}", show_header=True)
    t.add_column("#", justify="right")
    t.add_column("action")
    for i, a in enumerate(plan.actions, 1):
        t.add_row(str(i), f"{a.name} {' '.join(a.args)}")
    if plan.actions:
        console.print(t)
    console.print(
        f"[bold]{plan.status}[/bold] in {st.get('time_total', 0):.2f} s "
        f"(task {st.get('time_task', 0):.2f} s, mid {st.get('time_mid', 0):.3f} s, low {st.get('time_low', 0):.3f} s); "
        f"{st.get('planner_calls', 0)} planner calls, {st.get('skeletons_tried', 0)} skeletons, "
        f"objects added: {', '.join(st.get('objects_added', [])) or 'none'}"
        + escape(written),  # a "[...]" in a file name is no markup
        soft_wrap=True,  # one line, however narrow the terminal: the file names stay whole
    )


