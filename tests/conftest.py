"""Test-wide settings.

Hypothesis: no per-example deadline (2 shared cores make timings noisy; speed lives in the
benchmarks), and under CI a fixed example sequence so a run is reproducible.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("sgplan", deadline=None)
settings.register_profile("sgplan-ci", deadline=None, derandomize=True, database=None)
settings.load_profile("sgplan-ci" if os.environ.get("CI") else "sgplan")
