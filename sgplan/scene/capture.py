"""Keep what C++ libraries print with std::cout off stdout, where sgplan may be writing JSON or
PDDL; what landed there is logged at INFO (``-v`` shows it)."""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import sys
import tempfile
from collections.abc import Iterator

_log = logging.getLogger(__name__)


@contextlib.contextmanager
def capture_stdout(source: str) -> Iterator[None]:
    """Point fd 1 at a temporary file for the duration and log what landed there: spark_dsg
    writes its warnings with std::cout, which bypasses sys.stdout, and a command printing JSON
    or PDDL on stdout must stay parseable (`-v` shows the messages)."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all: nothing to protect
        yield
        return
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 1)
            yield
        finally:
            _flush_c_stdio()  # C stdio buffers what C++ wrote; flush it while fd 1 is the sink
            os.dup2(saved, 1)
            os.close(saved)
            sink.seek(0)
            for line in sink.read().decode("utf-8", "replace").splitlines():
                if line.strip():
                    _log.info("%s: %s", source, line.strip())


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
