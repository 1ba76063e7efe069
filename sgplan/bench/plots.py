"""Pictures of benchmark results: solve time per encoding, one dot per goal."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

from sgplan.bench.experiments import RunRecord
from sgplan.io import atomic_write_bytes


def plot_times(records: Sequence[RunRecord], out: str | Path, title: str) -> None:
    """Solve time per encoding on a log axis (solved runs only); written atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    encodings = sorted({r.encoding for r in records})
    fig = Figure(figsize=(5, 3.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for k, enc in enumerate(encodings):
        times = [r.time for r in records if r.encoding == enc and r.status == "solved"]
        if times:
            ax.boxplot([times], positions=[k], widths=0.5, showfliers=False)
            ax.scatter([k] * len(times), times, s=12, alpha=0.6)
    ax.set_xticks(range(len(encodings)), [f"{e}\n({sum(r.status == 'solved' for r in records if r.encoding == e)} solved)" for e in encodings])
    ax.set_yscale("log")
    ax.set_ylabel("solve time [s]")
    ax.set_title(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    atomic_write_bytes(out, buf.getvalue())
