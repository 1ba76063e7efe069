"""The garbage-collector policy of a command: the cyclic collector paused while a scene is built
(`collector_paused`) and what a command holds frozen while it runs (`long_lived`)."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Callable, Iterator
from typing import TypeVar

T = TypeVar("T")


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off meanwhile (restored after). Parsing a scene and building
    its model make millions of objects and no reference cycles, yet every collection that their
    allocation set off walked all of them: 7 of the 20 s of a cold kitti 160x160 solve."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was and gc.get_freeze_count():
            # Inside a command's `long_lived` block what was built here (a scene's context)
            # lives as long: frozen too, or the next collections would walk it. Objects made
            # here hold no cycles, so those freed meanwhile are still freed by reference counts.
            gc.freeze()
        if was:
            gc.enable()


@contextlib.contextmanager
def long_lived(load: Callable[[], T]) -> Iterator[T]:
    """What `load()` returns (a command's scene), loaded with the collector paused and then,
    with all else that exists, frozen (`gc.freeze`) until the block ends: later full collections
    no longer walk it (they cost a cold kitti 160x160 solve 2 to 3 s more). Frozen before the
    collector is back, or its first collection would walk all that was loaded; unfrozen after,
    so that what a command leaves behind (OMPL's objects above all, see `sgplan.cli.main`) is
    still collected, also in a process that runs many commands."""
    with collector_paused():
        value = load()
        gc.freeze()
    try:
        yield value
    finally:
        gc.unfreeze()
