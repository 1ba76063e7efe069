"""Regenerate the shipped scenes (problems/scenes/) and problems (problems/*.problem.json).

    python scripts/make_problems.py [--only KIND ...]

Scenes come from `sgplan.scene.generators` with fixed seeds; problems from
`sgplan.bench.maps.problem_dict` (the same builders the benchmark suites use), which chooses
goals from the generated scene (ids, metadata) so they always name places and objects that exist.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sgplan.bench.maps import problem_dict
from sgplan.io import atomic_write_text
from sgplan.scene.generators import generate
from sgplan.scene.native import write_scene

ROOT = Path(__file__).resolve().parent.parent / "problems"
SHIPPED = {"city": (0, None, "city"), "alley": (0, None, "alley"), "grid": (0, 10, "grid10"), "office": (0, None, "office")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(SHIPPED))
    args = ap.parse_args()
    for kind in args.only or SHIPPED:
        seed, size, name = SHIPPED[kind]
        scene = generate(kind, seed=seed, size=size)
        write_scene(scene, ROOT / "scenes" / f"{name}.scene.json")
        problem = problem_dict(kind, scene, f"scenes/{name}.scene.json")
        atomic_write_text(ROOT / f"{name}.problem.json", json.dumps(problem, indent=1) + "\n")
        print(f"{name}: {len(scene.places)} places, {len(scene.objects)} objects")


if __name__ == "__main__":
    main()
