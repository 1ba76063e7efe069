"""The values each solve option accepts, once: `sgplan solve`'s click options, a batch line's
and a session request's checks (`sgplan.solve.batch.line_options`) and the motion level's state
spaces are all made from these tables. Plain data, so `sgplan solve --help` imports nothing for
them."""

from __future__ import annotations

MAX_TIME = 86_400.0  # seconds: one day
SEED_RANGE = (0, 2**32 - 1)  # what every random generator sgplan uses accepts

#: Numeric options: [low, high], the time limit (low, high].
RANGES: dict[str, tuple[float, float]] = {
    "time_limit": (0.0, MAX_TIME), "seed": SEED_RANGE, "max_skeletons": (1, 1000), "samples": (1, 100)}
#: Options with a fixed set of values, the default first.
CHOICES: dict[str, tuple[str, ...]] = {
    "encoding": ("relaxed", "direct", "auto"), "state_space": ("rv2", "dubins", "reedsshepp")}
#: `objects`: one of these modes, or a list of suspicious object ids.
OBJECT_MODES = ("incremental", "all", "goal")
