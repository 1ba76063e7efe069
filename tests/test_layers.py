"""The package's imports keep the shape docs/architecture.md gives them: no import cycle among
sgplan's modules, every import pointing down the layer order the page states, and the verifier
apart from the motion planner it judges.

Every import statement counts, at the top of a module or inside a function; for the layers and
the verifier also those under `TYPE_CHECKING` (a dependency a reader has to follow), for the
cycles not (a type named for the reader, never imported when sgplan runs)."""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sgplan"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _targets(node: ast.AST) -> list[str]:
    """The sgplan modules an import statement names: `from a import b` is module a.b where
    that is a module, else a (a package's own names)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name in MODULES]
    if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in MODULES:
        subs = [f"{node.module}.{a.name}" for a in node.names]
        return sorted({s if s in MODULES else node.module for s in subs})
    return []


def _type_only(tree: ast.AST) -> set[int]:
    """The ids of the nodes under an `if TYPE_CHECKING:`."""
    blocks = [n for n in ast.walk(tree) if isinstance(n, ast.If) and ast.unparse(n.test).endswith("TYPE_CHECKING")]
    return {id(m) for b in blocks for n in b.body for m in ast.walk(n)}


def _imports(module: str, types: bool) -> list[str]:
    tree = ast.parse(MODULES[module].read_text())
    skip = set() if types else _type_only(tree)
    return sorted({t for node in ast.walk(tree) if id(node) not in skip for t in _targets(node) if t != module})


@cache
def _graph(types: bool = True) -> nx.DiGraph:
    g = nx.DiGraph()
    g.add_nodes_from(MODULES)
    g.add_edges_from((m, t) for m in MODULES for t in _imports(m, types))
    return nx.freeze(g)


def _cycles(g: nx.DiGraph) -> list[list[str]]:
    """The groups of modules that import each other, round a cycle."""
    return sorted(sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1)


def _unit(module: str) -> str:
    """The part of the package a module belongs to: `sgplan.motion.low` -> `motion`."""
    return module.split(".")[1] if "." in module else module


def _layer_order() -> list[str]:
    """The order the architecture page states: `a` → `b` → ..., lowest first."""
    text = ARCHITECTURE.read_text()
    m = re.search(r"Dependencies point one way[^:]*:(.*?)\.\s", text, flags=re.S)
    assert m, f"{ARCHITECTURE.name} must state the layer order ('Dependencies point one way ...: `a` → `b` ...')"
    return re.findall(r"`(\w+)`", m.group(1))


def test_no_import_cycle_inside_the_package() -> None:
    assert _cycles(_graph(types=False)) == []


def test_the_stated_layer_order_names_every_part_of_the_package_once() -> None:
    order = _layer_order()
    parts = {_unit(m) for m in MODULES if m != "sgplan"}
    assert len(order) == len(set(order)) and set(order) == parts, (sorted(parts - set(order)), sorted(set(order) - parts))


def test_every_import_points_down_the_stated_layer_order() -> None:
    rank = {u: k for k, u in enumerate(_layer_order())}
    upward = [f"{m} imports {t}" for m, t in _graph().edges
              if t != "sgplan" and _unit(m) != _unit(t) and rank[_unit(t)] > rank[_unit(m)]]
    assert upward == []


def test_the_verifier_imports_nothing_of_the_motion_planner() -> None:
    verifier = [m for m in MODULES if _unit(m) in ("verify", "clip", "space")]
    g = _graph()
    below = set().union(*(nx.descendants(g, m) for m in verifier))
    assert sorted(t for t in below if _unit(t) == "motion") == []


def test_the_graph_is_the_real_one_and_a_cycle_in_it_is_seen() -> None:
    g = nx.DiGraph(_graph(types=False))
    assert g.has_edge("sgplan.solve.solver", "sgplan.verify") and g.has_edge("sgplan.verify.check", "sgplan.verify.replay")
    assert g.has_edge("sgplan.problem", "sgplan.space") and not g.has_edge("sgplan.scene.graph", "sgplan.scene.model")
    g.add_edge("sgplan.space", "sgplan.motion.planner")  # what `Robot` in the planner's module was
    assert any({"sgplan.space", "sgplan.motion.planner"} <= set(c) for c in _cycles(g))
