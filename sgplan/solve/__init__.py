"""The solver: refinement of task skeletons and the incremental object solver."""

from sgplan.solve.solver import OBJECT_MODES, SolveOptions, SolveResult, solve

__all__ = ["OBJECT_MODES", "SolveOptions", "SolveResult", "solve"]
