"""`sgplan bench run SUITE` and `sgplan bench report`: the paper's evaluation, in a results database."""

from __future__ import annotations

from pathlib import Path

import click

from sgplan.commands._options import PATH, FiniteFloat, example, spec_type
from sgplan.errors import InputError

SUITE_NAMES = ("scale", "complexity", "obstruction", "real", "scale-xl", "replan")
ALL = SUITE_NAMES[:-1]  # `all`: the paper's suites and scale-xl; replan (half an hour) runs on its own
# seconds per trial unless --time-limit says otherwise: the obstruction suite's `all` setting
# mostly times out (as in the paper), so its limit bounds the suite's length; replan: per solve
TIME_LIMITS = {"scale": 60.0, "complexity": 60.0, "obstruction": 30.0, "real": 60.0, "scale-xl": 120.0, "replan": 30.0}


@click.group(epilog=example("sgplan bench run scale --quick --db bench.sqlite", "sgplan bench report --db bench.sqlite"))
def command() -> None:
    """Benchmark suites (scale, complexity, obstruction, real, scale-xl, replan) and their report."""


@command.command("run", epilog=example("sgplan bench run scale --quick --db bench.sqlite --workers 2"))
@click.argument("suite", type=click.Choice((*SUITE_NAMES, "all")))
@click.option("--quick", is_flag=True, help="The small size (the test suite runs it).")
@click.option("--db", default="bench.sqlite", show_default=True, type=PATH, help="Results database (SQLite).")
@click.option("--workers", type=click.IntRange(1, 1024), default=1, show_default=True, help="Trials at once, each in its own process, 1-1024.")
@click.option("--scheduler", default=None, help="Dask scheduler address (tcp://HOST:PORT): run the trials on that cluster.")
@click.option("--time-limit", type=spec_type("time_limit"), default=None,
              help="Seconds per trial, (0, 86400]; default 60, obstruction 30, scale-xl 120; replan: per solve, 30.")
@click.option("--memory-limit", type=FiniteFloat(64.0, 2.0**20), default=4096.0, show_default=True,
              help="MiB of address space per trial, [64, 1048576].")
@click.option("--maps-dir", default=None, type=PATH, help="Where map files are written (default: beside the database).")
@click.option("--real-dir", default="tests/data/real", show_default=True, type=PATH, help="The real scene graphs.")
@click.option("--episodes", type=click.IntRange(1, 10_000), default=None,
              help="replan: episodes per map (default office and b45 64, mp3d 52, city and kitti100 30; --quick 2).")
@click.option("--maps", "map_names", default=None, help="replan: comma-separated maps (default office,city,kitti100,b45,mp3d; --quick office,b45).")
def run(suite: str, quick: bool, db: str, workers: int, scheduler: str | None, time_limit: float | None, memory_limit: float,
        maps_dir: str | None, real_dir: str, episodes: int | None, map_names: str | None) -> None:
    """Run SUITE's trials that have no row in the database yet (a re-run resumes); `all` runs
    every suite but replan in turn. `replan` runs episodes in a changing world (docs/changing-world.md)."""
    from rich.console import Console

    from sgplan.bench.db import ResultsDB
    from sgplan.bench.report import print_summary
    from sgplan.bench.runner import check_dask, plan_run, run_trials
    from sgplan.bench.suites import Context, trials_of
    from sgplan.io import check_output_parent, output_directory

    if scheduler is not None:
        check_dask()  # before any file is made
    check_output_parent(db)
    if maps_dir:
        output_directory(maps_dir)
    results = ResultsDB(db)
    maps = Path(maps_dir) if maps_dir else results.path.parent / f"{results.path.stem}-maps"
    console = Console(stderr=True)
    for name in ALL if suite == "all" else (suite,):
        if name == "replan":
            from sgplan.commands.bench_replan import run_replan

            if scheduler:
                raise InputError("--scheduler: the replan suite runs on this machine only (its episodes hold a warm session)")
            run_replan(console, results, maps, Path(real_dir), quick, workers, time_limit or TIME_LIMITS[name], memory_limit,
                       episodes, map_names)
            continue
        ctx = Context(maps, Path(real_dir), time_limit or TIME_LIMITS[name], quick)
        with console.status(f"{name}: preparing maps and goals"):
            plan = plan_run(trials_of(name, ctx), results)
        console.print(f"{name}{' (quick)' if quick else ''}: {len(plan.todo)} trials to run, {plan.skipped} already in {db}")
        with _progress(console, len(plan.todo)) as on_row:
            run_trials(plan.todo, results, workers=workers, scheduler=scheduler, memory_mb=memory_limit, on_row=on_row)
        print_summary(console, results.rows(name))


def _progress(console, total: int):  # type: ignore[no-untyped-def]
    """A rich progress bar (trials done, solved, failed, time left) and its per-row callback."""
    from contextlib import contextmanager

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    @contextmanager
    def bar():  # type: ignore[no-untyped-def]
        counts = {"solved": 0, "failed": 0}
        columns = (TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TextColumn("solved {task.fields[solved]} failed {task.fields[failed]}"),
                   TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
        with Progress(*columns, console=console) as progress:
            task = progress.add_task("trials", total=total, solved=0, failed=0)

            def on_row(row) -> None:  # type: ignore[no-untyped-def]
                counts["solved" if row["status"] == "solved" else "failed"] += 1
                progress.update(task, advance=1, **counts)

            yield on_row

    return bar()


@command.command("report", epilog=example("sgplan bench run scale --quick --db bench.sqlite",
                                          "sgplan bench report --db bench.sqlite --csv trials.csv --plots figures"))
@click.option("--db", default="bench.sqlite", show_default=True, type=PATH, help="Results database.")
@click.option("--csv", "csv_path", default=None, type=PATH, help="Write one row per trial as CSV.")
@click.option("--plots", default=None, type=PATH, help="Write the paper's figures (PNG) here.")
@click.option("--format", "fmt", type=click.Choice(["table", "markdown", "csv"]), default=None,
              help="How stdout shows the tables (default: table on a terminal, else markdown); no number is cut.")
def report(db: str, csv_path: str | None, plots: str | None, fmt: str | None) -> None:
    """Summary tables of every suite in the database; optionally the CSV and the figures."""
    import sys

    from rich.console import Console

    from sgplan.bench.db import ResultsDB
    from sgplan.bench.report import csv_bytes, print_summary, summary, to_csv, to_markdown
    from sgplan.io import check_outputs, write_outputs

    if not Path(db).is_file():
        raise InputError(f"{db}: no such results database")
    check_outputs((csv_path,), inputs=(db,), directories=(plots,) if plots else ())  # a CSV over the database would lose every result
    rows = ResultsDB(db).rows()
    outputs: dict[str | Path, bytes] = {csv_path: csv_bytes(rows)} if csv_path else {}
    if plots:
        from sgplan.bench.plots import figures

        outputs.update({Path(plots) / name: png for name, png in figures(rows).items()})
    write_outputs(outputs, directories=(plots,) if plots else ())  # the CSV and the figures: all or none
    fmt = fmt or ("table" if sys.stdout.isatty() else "markdown")
    if fmt == "table":
        print_summary(Console(), rows)  # the tables are the report: stdout
    else:
        click.echo((to_markdown if fmt == "markdown" else to_csv)(summary(rows)), nl=False)
    console = Console(stderr=True)
    for path in outputs:
        console.print(f"wrote {path}" + (f": {len(rows)} rows" if path == csv_path else ""))
