"""First paint of the interactive view in headless chromium (Debian's `chromium` and
`chromium-driver`, driven by selenium as tests/browser.py does, the network off).

    python scripts/bench_view.py [--kitti 100,160] [--runs 3] [--shots DIR]

Writes the city's view and kitti views of the given sizes (`sgplan generate kitti --size N`),
times `sgplan show -o view.html` for each, opens each view `--runs` times and prints per view the
file size, the median first paint (navigation start to the second frame after Bokeh built its
views) and the renderer's CPU time (DevTools Performance.getMetrics ProcessTime, which the
machine's load does not inflate as it does the wall time), with the load average. `--shots DIR`
also saves a screenshot of each view.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import browser  # noqa: E402  (the tests' browser helpers)


def _sgplan(*args: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sgplan.cli", *args], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t


def _paint(view: Path, shot: Path | None) -> tuple[float, float]:
    with browser.chromium(1300, 1000) as d:
        d.execute_cdp_cmd("Performance.enable", {})
        painted = browser.open_view(d, view)
        metrics = {m["name"]: m["value"] for m in d.execute_cdp_cmd("Performance.getMetrics", {})["metrics"]}
        if shot is not None:
            time.sleep(0.5)
            d.save_screenshot(str(shot))
    return painted, metrics["ProcessTime"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kitti", default="100,160")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--shots", type=Path)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sources = {"city": ROOT / "problems" / "city.problem.json"}
        for n in filter(None, args.kitti.split(",")):
            sources[f"kitti{n}"] = Path(tmp) / f"kitti{n}.json"
            _sgplan("generate", "kitti", "--size", n, "-o", str(sources[f"kitti{n}"]))
        for name, src in sources.items():
            view = Path(tmp) / f"{name}.html"
            write = _sgplan("show", str(src), "-o", str(view))
            runs = [_paint(view, args.shots / f"{name}.png" if args.shots and i == 0 else None) for i in range(args.runs)]
            print(f"{name}: {view.stat().st_size / 1e6:.1f} MB written in {write:.1f} s; first paint median "
                  f"{statistics.median(r[0] for r in runs):.2f} s (runs {', '.join(f'{r[0]:.2f}' for r in runs)}), "
                  f"renderer CPU median {statistics.median(r[1] for r in runs):.2f} s; load {os.getloadavg()[0]:.1f}",
                  flush=True)


if __name__ == "__main__":
    main()
