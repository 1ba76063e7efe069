"""Test-wide settings.

Hypothesis: no per-example deadline (2 shared cores make timings noisy; speed lives in the
benchmarks), and under CI a fixed example sequence so a run is reproducible.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_from_dict

settings.register_profile("sgplan", deadline=None)
settings.register_profile("sgplan-ci", deadline=None, derandomize=True, database=None)
settings.load_profile("sgplan-ci" if os.environ.get("CI") else "sgplan")


@pytest.fixture(scope="module")
def scene(request: pytest.FixtureRequest) -> SceneGraph:
    """The scene of the requesting test module's `SCENE` dict (a native-format scene), built once."""
    return scene_from_dict(request.module.SCENE)
