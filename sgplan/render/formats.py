"""Picture formats, chosen by the output's extension as matplotlib does: PNG, SVG and PDF (vector,
fonts embedded), and HTML (the interactive view). Any other extension is bad input, found
before anything is drawn."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from sgplan.errors import InputError

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf", ".html": "html"}
# Set per figure while it is saved (rc_context), never process-wide: SVG glyphs as paths, so the
# file shows the same text without the font; PDF fonts embedded as TrueType (Type 42), not Type 3.
VECTOR_RC = {"svg.fonttype": "path", "pdf.fonttype": 42}
# No creation date: the same picture writes the same bytes.
_METADATA: dict[str, dict[str, Any]] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}, "png": {}}


def picture_format(path: str | Path, option: str = "-o") -> str:
    """The format of a picture file by its extension ('-', stdout: PNG); InputError for others."""
    if str(path) == "-":
        return "png"
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise InputError(f"{option} {path}: unknown picture format {Path(path).suffix or '(no extension)'!r}; "
                         f"use {', '.join(FORMATS)}")
    return fmt


def figure_bytes(fig: Any, fmt: str, dpi: int) -> bytes:
    """The figure saved as `fmt` (png, svg or pdf)."""
    from matplotlib import rc_context

    buf = io.BytesIO()
    with rc_context(VECTOR_RC):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=_METADATA[fmt])
    return buf.getvalue()
