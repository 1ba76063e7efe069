"""Open a file the user names on the command line: a scene or a problem, told apart by content."""

from __future__ import annotations

from pathlib import Path

from sgplan.errors import InputError
from sgplan.io import read_json
from sgplan.problem import Problem, is_problem_document, load_problem
from sgplan.scene.load import load_scene
from sgplan.scene.model import SceneGraph


def load_any(path: str | Path) -> tuple[SceneGraph, Problem | None]:
    """Return the scene and, if the file is a problem, the problem."""
    path = Path(path)
    if path.suffix == ".sparkdsg":
        return load_scene(path), None
    data = read_json(path, InputError)  # read once: `-` (standard input) cannot be read twice
    if is_problem_document(data):
        prob = load_problem(path, data=data)
        return prob.scene, prob
    return load_scene(path, data=data), None
