"""No module in the package is over 450 lines and no class over 200 (the standard the project
holds itself to, beside tests/test_function_length.py's 60 lines a function): a longer one is
cut by concern into parts whose names say their job."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "sgplan"
MODULE_LIMIT = 450
CLASS_LIMIT = 200


def _too_long(path: Path, text: str) -> list[str]:
    """Where `text` (the file at `path`) breaks a limit: the module itself, or one of its classes."""
    name = path.relative_to(PACKAGE.parent) if path.is_relative_to(PACKAGE.parent) else path
    lines = len(text.splitlines())
    out = [f"{name}: {lines} lines"] if lines > MODULE_LIMIT else []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ClassDef):
            n = node.end_lineno - node.lineno + 1  # type: ignore[operator]
            if n > CLASS_LIMIT:
                out.append(f"{name}:{node.lineno} class {node.name}: {n} lines")
    return out


def test_no_module_in_sgplan_is_over_450_lines_and_no_class_over_200() -> None:
    long = [msg for path in sorted(PACKAGE.rglob("*.py")) for msg in _too_long(path, path.read_text())]
    assert long == []


def test_the_measure_sees_a_long_module_and_a_long_nested_class() -> None:
    body = "\n".join(f"    x{k} = {k}" for k in range(CLASS_LIMIT))
    nested = f"def f():\n    class Big:\n{body.replace('    ', '        ')}\n"
    padding = "\n" * (MODULE_LIMIT - nested.count("\n"))
    got = _too_long(Path("m.py"), nested + padding + "y = 1\n")
    assert got == [f"m.py: {MODULE_LIMIT + 1} lines", f"m.py:2 class Big: {CLASS_LIMIT + 1} lines"]
    assert _too_long(Path("m.py"), "class Small:\n    pass\n") == []
