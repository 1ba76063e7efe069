"""Option types shared by the subcommands: numbers with a documented, enforced range."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import click

from sgplan.choices import DEFAULTS, SEED_RANGE, SPECS

F = TypeVar("F", bound=Callable[..., Any])


class FiniteFloat(click.ParamType):
    """A finite float in [low, high] (or (low, high] with `low_open`); NaN and inf are rejected,
    which click.FloatRange lets through (every comparison with NaN is false)."""

    name = "float"

    def __init__(self, low: float, high: float, *, low_open: bool = False) -> None:
        self.low, self.high, self.low_open = low, high, low_open

    def _range(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return f"FLOAT{self._range()}"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        if isinstance(value, float):
            v = value
        else:
            try:
                v = float(str(value))
            except ValueError:
                self.fail(f"{value!r} is not a number", param, ctx)
        above = v > self.low if self.low_open else v >= self.low
        if not (math.isfinite(v) and above and v <= self.high):
            self.fail(f"{value!r} is not a finite number in {self._range()}", param, ctx)
        return v


class FilePath(click.ParamType):
    """A path kept as the string the user typed; sgplan.io checks it when it is read or written
    (click.Path stats it first, which raises on a NUL byte)."""

    name = "path"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        text = str(value)
        if "\0" in text:
            self.fail("a path cannot contain a NUL byte", param, ctx)
        return text


class Point2(click.ParamType):
    """`X,Y`: two finite numbers within the scene coordinate bound."""

    name = "X,Y"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> tuple[float, float]:
        if isinstance(value, tuple):
            return value
        xy = parse_xy(str(value))
        if xy is None:
            from sgplan.scene.native import MAX_COORD

            self.fail(f"expected X,Y (two numbers, each within ±{MAX_COORD:,.0f} m), got {value!r}", param, ctx)
        return xy


def parse_xy(text: str) -> tuple[float, float] | None:
    """`X,Y` as two finite floats within the scene coordinate bound; None if the text is not that."""
    from sgplan.scene.native import MAX_COORD

    parts = text.split(",")
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        return None
    if len(vals) != 2 or not all(abs(v) <= MAX_COORD for v in vals):  # NaN fails this too
        return None
    return (vals[0], vals[1])


PATH = FilePath()
POINT = Point2()
SEED = click.IntRange(*SEED_RANGE)  # what every random generator sgplan uses accepts


def solve_option(name: str, help: str) -> Callable[[F], F]:
    """`--NAME` for the solve option NAME (a `SolveOptions` field): its default and the values
    it accepts come from `sgplan.choices`, as a batch line's and a session's checks do."""
    return click.option(f"--{name.replace('_', '-')}", type=spec_type(name), default=DEFAULTS[name],
                        show_default=True, help=help)


def spec_type(name: str) -> click.ParamType | None:
    """The click type of the values the solve option NAME accepts (None: a plain string)."""
    spec = SPECS.get(name)
    if spec is None:
        return None  # a string, checked where it is used (--objects, --search)
    if spec.choices:
        return click.Choice(list(spec.choices))
    if spec.integer:
        return click.IntRange(int(spec.low), int(spec.high))
    return FiniteFloat(spec.low, spec.high, low_open=spec.low_open)


def plan_done(at_help: str) -> Callable[[F], F]:
    """PLAN, PROBLEM, --done K and --at X,Y: the arguments of the commands that start from a plan
    part way through its execution (`progress`, `repair`)."""
    def apply(f: F) -> F:
        f = click.option("--at", "at", type=POINT, default=None, metavar="X,Y", help=at_help)(f)
        f = click.option("--done", "done", type=int, required=True, help="Whole motion steps of PLAN done, 0 to all.")(f)
        f = click.argument("problem_file", metavar="PROBLEM", type=PATH)(f)
        return click.argument("plan_file", metavar="PLAN", type=PATH)(f)
    return apply


def example(*lines: str) -> str:
    """An epilog with commands a user can paste from the repository root (shipped files)."""
    return "\b\nExample:\n" + "\n".join(f"  {line}" for line in lines)
