"""`sgplan solve FILE --goals GOALS -o OUT.jsonl`: one JSON line per goal in, one plan line out.

The lines are solved by this process (`solve_many`), or by `--workers N` forked processes
(`sgplan.solve.workers`); either keeps the scene, its context and a planner worker across the
lines. Each output line is written whole, by one write with the stopping signals held back, as
soon as it and the lines before it are done, so a stopped batch leaves only complete lines.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sgplan.collector import kept_build, long_lived
from sgplan.commands.inputs import SceneInputs, hazards, movable_fields, override, start_xyz
from sgplan.errors import BatchUnsolved, InputError
from sgplan.io import STDIO, check_input_file, check_outputs, output_target

if TYPE_CHECKING:
    from rich.console import Console

    from sgplan.solve import SolveOptions
    from sgplan.solve.batch import BatchDefaults, Outcome
    from sgplan.task.runner import TaskPlanner

#: Signals held back while a line is written (their handlers end sgplan), so no line is cut.
_HELD = {signal.SIGTERM, signal.SIGHUP, signal.SIGINT}


class FdLines:
    """The lines of a file descriptor as they arrive (a pipe gives them as they are written)."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.eof = False
        self._buf = b""

    def fileno(self) -> int:
        return self.fd

    def take(self) -> list[bytes]:
        """The complete lines one read brings (blocking until there is one or more, or EOF);
        at EOF, the last line even without its newline."""
        chunk = os.read(self.fd, 1 << 16)
        if not chunk:
            self.eof = True
            rest, self._buf = self._buf, b""
            return [rest] if rest else []
        *lines, self._buf = (self._buf + chunk).split(b"\n")
        return lines

    def __iter__(self) -> Iterator[bytes]:
        while not self.eof:
            yield from self.take()


class LineWriter:
    """Writes whole lines to a file (truncated when opened) or to standard output."""

    def __init__(self, path: str) -> None:
        target = output_target(path)
        self.path = path
        self.fd = 1 if target is None else os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self.owned = target is not None

    def write(self, line: str) -> None:
        data = memoryview(line.encode("utf-8"))
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
        try:
            while data:
                data = data[os.write(self.fd, data):]
        except OSError as e:  # /dev/full, a full disk: the error names the output
            raise OSError(e.errno, e.strerror, self.path) from None
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a held signal ends sgplan here

    def close(self) -> None:
        if self.owned:
            os.close(self.fd)


def open_goals(goals: str) -> tuple[FdLines, int | None]:
    """The goal lines to read and how many there are (None for standard input: not known)."""
    check_input_file(goals)
    if goals == STDIO:
        return FdLines(sys.stdin.fileno()), None
    try:
        fd = os.open(goals, os.O_RDONLY)
        with open(goals, "rb") as f:
            total = sum(1 for raw in f if raw.strip())
    except OSError as e:
        raise InputError(f"{goals}: cannot read ({e.strerror or e})") from None
    return FdLines(fd), total


def scene_defaults(file: str, scene_inputs: SceneInputs, options: SolveOptions) -> BatchDefaults:
    """What lines leave out: the problem file's fields, or the command line's for a bare scene."""
    from sgplan.load import load_any
    from sgplan.solve.batch import BatchDefaults

    scene, problem = load_any(file)
    if problem is not None:
        problem = override(problem, file, scene_inputs.start, None, scene_inputs.suspicious, scene_inputs.hazard_radius,
                           scene_inputs.movable)
        return BatchDefaults.of_problem(problem, options)
    suspicious = hazards(scene_inputs.suspicious, scene_inputs.hazard_radius)
    robot: dict[str, Any] = {"radius": scene_inputs.radius, "inspect_range": scene_inputs.inspect_range}
    if scene_inputs.start is not None:
        from sgplan.problem import Robot

        robot["start"] = start_xyz(scene_inputs.start.strip(), scene, Robot(start=(0.0, 0.0, 0.0), **robot), suspicious)
    fields = {"scene": scene, "suspicious": suspicious, "scene_path": Path(file).resolve(), "name": Path(file).stem,
              **movable_fields(scene_inputs.movable)}
    return BatchDefaults(fields, robot, options, hazard_radius=scene_inputs.hazard_radius)


class Tally:
    """What the batch has written so far: lines per status, and the worst exit code met."""

    STATUSES = ("solved", "infeasible", "timeout", "error")

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.worst = 0
        self.t0 = time.perf_counter()

    def add(self, outcome: Outcome) -> None:
        self.counts[outcome.status] += 1
        self.worst = max(self.worst, outcome.exit_code)

    def __str__(self) -> str:
        said = {"timeout": "timed out", "error": "errors" if self.counts["error"] != 1 else "error"}
        return ", ".join(f"{self.counts[s]} {said.get(s, s)}" for s in self.STATUSES if self.counts[s]) or "none"

    def summary(self, output: str) -> str:
        n, seconds = self.counts.total(), time.perf_counter() - self.t0
        where = f"; wrote {output}" if output != STDIO else ""
        if not n:
            return f"no goal lines: nothing solved in {seconds:.2f} s{where}"
        return f"{n} goals: {self} in {seconds:.2f} s ({seconds / n:.3f} s per goal, the loading included){where}"


def run_batch(file: str, goals: str, output: str | None, workers: int, scene_inputs: SceneInputs,
              options: Callable[[], SolveOptions]) -> None:
    """Solve every line of `goals`, write one line each to `output`; BatchUnsolved unless all solved."""
    from rich.console import Console

    if output is None:
        raise InputError("--goals needs -o OUT.jsonl (or -o - for standard output)")
    check_outputs((output,), inputs=(goals, file))  # before the work; truncating the goals would end the batch
    source, total = open_goals(goals)
    tally = Tally()
    console = Console(stderr=True)
    with contextlib.ExitStack() as stack:
        task_planner = None
        if workers == 1:
            from sgplan.task.runner import TaskPlanner

            # its start-up overlaps the loading of the scene, as in a single solve
            task_planner = stack.enter_context(TaskPlanner())
            task_planner.prestart()
        defaults = stack.enter_context(long_lived(lambda: scene_defaults(file, scene_inputs, options())))
        defaults = dataclasses.replace(defaults, around=kept_build)
        outcomes = _outcomes(stack, defaults, source, workers, task_planner)
        writer = LineWriter(output)
        stack.callback(writer.close)
        with _progress(console, total) as advance:
            for outcome in outcomes:
                writer.write(outcome.line)
                tally.add(outcome)
                if outcome.note:  # which line failed, and why, without opening the output
                    console.print(outcome.note, soft_wrap=True, highlight=False, markup=False)
                advance(str(tally))
    console.print(tally.summary(output), soft_wrap=True, highlight=False, markup=False)
    if tally.worst:
        n = tally.counts.total()
        raise BatchUnsolved(f"{n - tally.counts['solved']} of {n} goals not solved ({tally})", tally.worst)


def _outcomes(stack: contextlib.ExitStack, defaults: BatchDefaults, source: FdLines, workers: int,
              task_planner: TaskPlanner | None) -> Iterator[Outcome]:
    if workers == 1:
        from sgplan.solve.batch import solve_many

        return (item.outcome() for item in solve_many(defaults, source, task_planner=task_planner))
    from sgplan.solve.workers import WorkerPool

    return stack.enter_context(WorkerPool(defaults, workers)).run(source)


@contextlib.contextmanager
def _progress(console: Console, total: int | None) -> Iterator[Callable[[str], None]]:
    """A progress bar on a terminal; nothing (no live display, no thread) elsewhere."""
    if not console.is_interactive:
        yield lambda _tally: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console) as bar:
        task = bar.add_task("solving", total=total)
        yield lambda tally: bar.update(task, advance=1, description=tally)
