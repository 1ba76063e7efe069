"""`sgplan bench`: reproduce the paper's encoding comparison and record the results."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from sgplan.commands._options import SEED, FiniteFloat, example
from sgplan.errors import InputError

ENCODINGS = ("relaxed", "direct")

PRESETS = {
    # name: (problem file, encodings, number of goals)
    "office": ("problems/office.problem.json", ("relaxed", "direct"), 10),
    "city": ("problems/city.problem.json", ("relaxed",), 10),
}


@click.command(epilog=example("sgplan bench office --goals 2"))
@click.argument("experiment", type=click.Choice(sorted(PRESETS)))
@click.option("--problem", default=None, type=click.Path(dir_okay=False), help="Problem file to use instead of the preset's.")
@click.option("--goals", type=click.IntRange(1, 10_000), default=None, help="Number of sampled goals, 1-10000.")
@click.option("--clauses", type=click.IntRange(1, 1000), default=3, show_default=True)
@click.option("--literals", type=click.IntRange(1, 100), default=3, show_default=True)
@click.option("--encodings", default=None, help="Comma-separated encodings: relaxed, direct (default per preset).")
@click.option("--time-limit", type=FiniteFloat(0.0, 86_400.0, low_open=True), default=120.0, show_default=True,
              help="Seconds per solve, (0, 86400].")
@click.option("--seed", type=SEED, default=0, show_default=True)
@click.option("--results", default="bench-results", show_default=True, type=click.Path(file_okay=False),
              help="Directory for results; each run gets a new timestamped file, nothing is overwritten.")
@click.option("--plot", default=None, type=click.Path(dir_okay=False), help="Also draw solve times per encoding (PNG).")
def command(experiment: str, problem: str | None, goals: int | None, clauses: int, literals: int, encodings: str | None,
            time_limit: float, seed: int, results: str, plot: str | None) -> None:
    """Run EXPERIMENT (sampled visit/avoid goals), print medians, save every run as JSON lines."""
    from rich.console import Console
    from rich.table import Table

    from sgplan.bench.experiments import Experiment, record_dict, run_experiment, summarize

    prob, encs, n = PRESETS[experiment]
    if encodings is not None:
        encs = tuple(e.strip() for e in encodings.split(",") if e.strip())
        bad = [e for e in encs if e not in ENCODINGS] or ([] if encs else ["(none)"])
        if bad:
            raise InputError(f"--encodings: unknown encoding {bad[0]!r} (known: {', '.join(ENCODINGS)})")
    prob = problem or prob
    if not Path(prob).is_file():
        raise InputError(f"{prob}: no such problem file (run from the repository root or pass --problem)")
    exp = Experiment(
        name=experiment, problem=prob, clauses=clauses, literals=literals, goals=goals or n,
        encodings=encs, time_limit=time_limit, seed=seed,
    )
    out_dir = Path(results)
    out_dir.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out_file = out_dir / f"{experiment}-{stamp}.jsonl"
    n_same = 1
    while out_file.exists():  # two runs in one second must not share a file
        out_file = out_dir / f"{experiment}-{stamp}-{n_same}.jsonl"
        n_same += 1
    console = Console(stderr=True)

    def on_record(rec) -> None:  # type: ignore[no-untyped-def]
        # Appended as each run ends: an interrupted benchmark keeps what it measured.
        with out_file.open("a") as f:
            f.write(json.dumps(record_dict(rec)) + "\n")
        console.print(f"goal {rec.goal_index} {rec.encoding}: {rec.status} {rec.time:.3f} s, peak {rec.peak_rss_mb:.0f} MB")

    records = run_experiment(exp, on_record)
    summary = summarize(records)
    with out_file.open("a") as f:
        f.write(json.dumps({"summary": summary, "experiment": experiment, "problem": prob}) + "\n")
    t = Table(title=f"{experiment}: ({clauses},{literals}) goals, {exp.goals} samples")
    for col in ("encoding", "solved", "median s", "peak MB", "kept places"):
        t.add_column(col, justify="right")
    for enc, s in summary.items():
        if isinstance(s, dict):
            med = "-" if s["median_time"] is None else f"{s['median_time']:.3f}"
            peak = "-" if s["max_peak_rss_mb"] is None else f"{s['max_peak_rss_mb']:.0f}"
            t.add_row(enc, f"{s['solved']}/{s['runs']}", med, peak, str(s["median_kept_places"]))
    console.print(t)
    if summary.get("direct_over_relaxed"):
        console.print(f"direct / relaxed median time: {summary['direct_over_relaxed']:.1f}x")
    if plot:
        from sgplan.bench.plots import plot_times

        plot_times(records, plot, f"{experiment}: ({clauses},{literals}) goals")
        console.print(f"plot: {plot}")
    console.print(f"results: {out_file}")
