"""`sgplan bench run replan`: replanning episodes in batches, each batch in a fresh process,
their rows written as each batch ends (a re-run skips the episodes that have their row)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sgplan.errors import InputError

# per map: 240 in all (a few draw no start, goal or first plan); fewer on the two large maps,
# whose episodes take ten times as long
FULL_EPISODES = {"office": 64, "city": 30, "kitti100": 30, "b45": 64, "mp3d": 52}
QUICK_EPISODES = 2
QUICK_MAPS = ("office", "b45")
PER_BATCH = 4  # episodes per process: the map loads once, the planner worker stays warm


def _maps(names: str | None, quick: bool) -> tuple[str, ...]:
    from sgplan.bench.replan_run import MAPS

    if names is None:
        return QUICK_MAPS if quick else MAPS
    out = tuple(n.strip() for n in names.split(",") if n.strip())
    bad = [n for n in out if n not in MAPS]
    if bad or not out:
        raise InputError(f"--maps: unknown map {bad[0] if bad else '(none)'!r} for replan (known: {', '.join(MAPS)})")
    return out


def run_replan(console: Any, results: Any, maps_dir: Path, real_dir: Path, quick: bool, workers: int, time_limit: float,
               memory_mb: float, episodes: int | None, map_names: str | None) -> None:
    """Prepare the maps, run the batches that miss rows, print the replan tables."""
    from sgplan.bench.maps import prepare
    from sgplan.bench.replan_run import batches
    from sgplan.bench.report import print_summary

    names = _maps(map_names, quick)
    with console.status("replan: preparing maps"):
        problems = {m: str(prepare(m, maps_dir, real_dir)) for m in names}
    counts = {m: episodes or (QUICK_EPISODES if quick else FULL_EPISODES[m]) for m in names}
    todo_all = batches(problems, counts, PER_BATCH, time_limit, str(real_dir))
    done = results.finished_keys()
    todo = [b for b in todo_all if not set(b.episode_keys()) <= done]
    console.print(f"replan{' (quick)' if quick else ''}: {len(todo)} batches of up to {PER_BATCH} episodes to run, "
                  f"{len(todo_all) - len(todo)} already in {results.path}")
    written = 0
    for rows in _run(todo, workers, memory_mb):
        written += sum(results.insert(r) for r in rows)
        console.print(f"  {rows[-1]['map']}: {sum(r['setting'] == 'episode' for r in rows)} episodes, "
                      f"{sum(r['setting'] != 'episode' for r in rows)} events")
    print_summary(console, results.rows("replan"))


def _run(todo: list[Any], workers: int, memory_mb: float) -> Any:
    from sgplan.bench.replan_run import execute_batch
    from sgplan.bench.runner import in_threads

    return in_threads(execute_batch, todo, workers, memory_mb)
