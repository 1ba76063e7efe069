"""The cold start: what a fresh `sgplan` process imports for help and for a solve.

Heavy libraries are imported only by the commands that need them, so `sgplan --help` stays
instant and `sgplan solve` pays for none of the graph, plotting, mesh or scene-graph libraries.
Each case runs the real command line in a fresh interpreter and reads its `sys.modules` at exit:
a module-level import that comes back fails here, on any machine, however fast it is.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sgplan.cli import COMMANDS

REPO = Path(__file__).resolve().parents[1]

# Run the CLI as the console script does, then record every module the process imported.
_PROBE = """
import json, sys
from sgplan.cli import main
out, sys.argv = sys.argv[1], ["sgplan", *sys.argv[2:]]
try:
    main()
except SystemExit as e:
    code = e.code
with open(out, "w") as f:
    json.dump({"code": code, "modules": sorted(sys.modules)}, f)
"""

# What a help text never needs: numerics, geometry, the solver, rich's renderer, the planners.
HELP_FREE = ("numpy", "shapely", "networkx", "scipy", "rich", "ompl", "matplotlib", "bokeh", "spark_dsg", "trimesh", "dask",
             "fast_downward", "importlib.metadata", "sgplan.scene.model", "sgplan.solve", "sgplan.verify")
# What solving the shipped problem never needs: graph algorithms, plots, meshes, Hydra scenes.
SOLVE_FREE = ("networkx", "scipy", "matplotlib", "bokeh", "trimesh", "spark_dsg", "dask", "importlib.metadata", "sgplan.scene.hydra")


def _imported(tmp_path: Path, *args: str) -> tuple[int, set[str]]:
    out = tmp_path / "modules.json"
    subprocess.run([sys.executable, "-c", _PROBE, str(out), *args], cwd=REPO, capture_output=True, timeout=120, check=False)
    data = json.loads(out.read_text())
    return data["code"], set(data["modules"])


def _heavy(modules: set[str], banned: tuple[str, ...]) -> list[str]:
    return sorted(m for m in modules if any(m == b or m.startswith(b + ".") for b in banned))


def test_top_level_help_imports_no_heavy_module(tmp_path: Path) -> None:
    code, modules = _imported(tmp_path, "--help")
    assert code == 0
    assert _heavy(modules, HELP_FREE) == []


@pytest.mark.parametrize("name", COMMANDS)
def test_command_help_imports_no_heavy_module(tmp_path: Path, name: str) -> None:
    code, modules = _imported(tmp_path, name, "--help")
    assert code == 0
    assert _heavy(modules, HELP_FREE) == []


def test_solve_imports_only_what_it_uses(tmp_path: Path) -> None:
    code, modules = _imported(tmp_path, "solve", "problems/alley.problem.json", "-o", str(tmp_path / "plan.json"))
    assert code == 0
    assert json.loads((tmp_path / "plan.json").read_text())["status"] == "solved"
    assert {"numpy", "shapely", "sgplan.solve", "sgplan.verify"} <= modules  # the solve did run
    assert _heavy(modules, SOLVE_FREE) == []


@pytest.mark.parametrize("name", ["alley", "b45-retrieval"])
def test_a_solve_leaves_stderr_to_sgplan(tmp_path: Path, name: str) -> None:
    # At exit the interpreter must still collect OMPL's objects: skipping that (gc.freeze, once
    # tried here to save 20-40 ms) makes nanobind print a leak report after every solve.
    run = subprocess.run([sys.executable, "-m", "sgplan.cli", "solve", f"problems/{name}.problem.json",
                          "-o", str(tmp_path / "plan.json")], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "solved in" in run.stderr
    assert not [line for line in run.stderr.splitlines() if "nanobind" in line or "leaked" in line]
