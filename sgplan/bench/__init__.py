"""The paper's evaluation: suites of trials, a fresh-process runner, a SQLite results database,
the report and its figures. The component scripts that time a fresh process (bench_mesh,
bench_scene) use `run_fresh` (one fresh-process time and peak-memory measurement) and
`record_component` (rows of suite `components` in the same database); the others time
in-process stages or start `sgplan` themselves."""

from sgplan.bench.db import ResultsDB, record_component, trial_key
from sgplan.bench.fresh import Limits, Measured, run_fresh

__all__ = ["Limits", "Measured", "ResultsDB", "record_component", "run_fresh", "trial_key"]
