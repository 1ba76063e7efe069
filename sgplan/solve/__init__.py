"""The solver: refinement of task skeletons and the incremental object solver."""

from sgplan.choices import OBJECT_MODES, SolveOptions
from sgplan.solve.solver import SolveResult, solve

__all__ = ["OBJECT_MODES", "SolveOptions", "SolveResult", "solve"]
