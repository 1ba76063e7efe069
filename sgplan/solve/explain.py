"""Finding the reasons a solve ends without a plan (the reason types are the plan format's,
`sgplan.explanation`; they are re-exported here for the solver's stages)."""

from __future__ import annotations

from sgplan.explanation import Blocked, Covered, Cut, NoPose, Reason, Timeout, UnsolvableTask

__all__ = ["Blocked", "Covered", "Cut", "NoPose", "Reason", "Timeout", "UnsolvableTask"]
