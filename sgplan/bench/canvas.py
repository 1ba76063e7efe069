"""The figures' canvas: a matplotlib figure on the Agg canvas (no display), its PNG bytes, and
plain tick labels on log axes; shared by the paper's figures and the replan figure."""

from __future__ import annotations

import io
from typing import Any


def figure(size: tuple[float, float]):  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def png(fig: Any) -> bytes:
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    return buf.getvalue()


def plain_log_ticks(*axes: Any) -> None:
    from matplotlib.ticker import LogFormatter, NullFormatter

    for a in axes:
        a.set_major_formatter(LogFormatter(labelOnlyBase=False))
        a.set_minor_formatter(NullFormatter())
