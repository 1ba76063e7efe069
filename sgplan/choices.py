"""`SolveOptions`, what a solve may be asked to do differently, with the values each option
accepts, once: every field that a user may set carries its `Spec` (range or choices), and
`sgplan solve`'s click options, a batch line's and a session request's checks
(`sgplan.solve.batch.line_options`) and the motion level's state spaces are all made from it.
Plain data, so `sgplan solve --help` imports nothing heavy for it."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from sgplan.errors import InputError

MAX_TIME = 86_400.0  # seconds: one day
SEED_RANGE = (0, 2**32 - 1)  # what every random generator sgplan uses accepts
#: `objects`: one of these modes, or a list of suspicious object ids.
OBJECT_MODES = ("incremental", "all", "goal")


@dataclass(frozen=True)
class Spec:
    """The values one option accepts: a number in [low, high] ((low, high] when `low_open`; an
    integer when `integer`), or one of `choices` (the default first)."""

    low: float = 0.0
    high: float = 0.0
    integer: bool = False
    low_open: bool = False
    choices: tuple[str, ...] = ()

    def bounds(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def span(self) -> str:
        return f"{self.low:g}-{self.high:g}"

    def check(self, name: str, v: Any) -> Any:
        """`v` if it is such a value (a JSON value: a bool is no number), else InputError."""
        if self.choices:
            if v not in self.choices:
                raise InputError(f"{name} must be one of {', '.join(self.choices)}, got {str(v)[:40]}")
            return str(v)
        ok = not isinstance(v, bool) and isinstance(v, int if self.integer else (int, float))
        if not ok or not (self.low < v <= self.high if self.low_open else self.low <= v <= self.high):
            raise InputError(f"{name} must be {'an integer' if self.integer else 'a number'} in {self.bounds()}, got {str(v)[:40]}")
        return v


def _option(default: Any, spec: Spec | None = None) -> Any:
    """A field a user may set (on the command line, a batch line, a session request); `spec`:
    the values it accepts, where they are a range or a set of choices."""
    return field(default=default, metadata={"user": True, "spec": spec})


@dataclass(frozen=True)
class SolveOptions:
    """What a solve may be asked to do differently, with the defaults `sgplan solve` shows."""

    encoding: str = _option("relaxed", Spec(choices=("relaxed", "direct", "auto")))  # sgplan.solve.auto chooses for auto
    objects: str | tuple[str, ...] = _option("incremental")  # a mode of OBJECT_MODES or an explicit id list
    time_limit: float = _option(60.0, Spec(0.0, MAX_TIME, low_open=True))
    seed: int = _option(0, Spec(*SEED_RANGE, integer=True))
    search: str = _option("cost")  # cost | fast | a Fast Downward alias or --search string (sgplan.task.search)
    planner_time_limit: float = 30.0  # per Fast Downward call, capped by what is left of time_limit
    max_skeletons: int = _option(5, Spec(1, 1000, integer=True))  # per compiled task, before giving up on it
    width: int = 32  # alternatives of the goal's `or`s (in all) the first task plans with, the nearest (sgplan.solve.narrow)
    distinct: str = "actions"  # how skeletons of one task differ (sgplan.task.DISTINCT)
    samples: int = _option(3, Spec(1, 100, integer=True))  # per optimistic pose, first try
    max_samples: int = 12  # adaptive: doubled up to this before a skeleton's motions are given up
    motion_budget: int = 60
    ompl_time: float = 1.0
    state_space: str = _option("rv2", Spec(choices=("rv2", "dubins", "reedsshepp")))
    driver: Path | None = None  # Fast Downward driver; None: the one from up-fast-downward


#: Each option's values, by field name, in field order.
SPECS: dict[str, Spec] = {f.name: f.metadata["spec"] for f in fields(SolveOptions) if f.metadata.get("spec") is not None}
#: Numeric options: [low, high], the time limit (low, high].
RANGES: dict[str, tuple[float, float]] = {k: (s.low, s.high) for k, s in SPECS.items() if not s.choices}
#: Options with a fixed set of values, the default first.
CHOICES: dict[str, tuple[str, ...]] = {k: s.choices for k, s in SPECS.items() if s.choices}
#: The options a user may set, the checked ones first (as a batch line's error lists them).
USER_FIELDS: tuple[str, ...] = (*RANGES, *CHOICES, *(f.name for f in fields(SolveOptions) if f.metadata.get("user") and f.name not in SPECS))
#: Each user option's default.
DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(SolveOptions) if f.metadata.get("user")}
