"""sgplan: task and motion planning in hierarchical 3D scene graphs."""

__version__ = "0.1.0"
