"""The command line's garbage-collector policy, and no one else's: library calls (`load_scene`,
`SceneContext`, a solve) leave the collector alone, so a program that imports sgplan keeps its
own settings. A command pauses the cyclic collector while it builds its inputs (`paused`) and
keeps what it built frozen while it runs (`long_lived`); both restore exactly the state they
found.

Why: parsing a scene and building its model and motion context make millions of objects and
no reference cycles, yet every collection that their allocation set off walked all of them
(figures in docs/performance.md)."""

from __future__ import annotations

import contextlib
import functools
import gc
from collections.abc import Callable, Iterator
from typing import ParamSpec, TypeVar

T = TypeVar("T")
P = ParamSpec("P")


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """The cyclic garbage collector off meanwhile, and after as it was."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def paused_command(command: Callable[P, T]) -> Callable[P, T]:
    """A command that loads its inputs and works on them briefly (info, convert, show, ...),
    run with the collector paused throughout."""

    @functools.wraps(command)
    def run(*args: P.args, **kwargs: P.kwargs) -> T:
        with paused():
            return command(*args, **kwargs)

    return run


@contextlib.contextmanager
def kept_build() -> Iterator[None]:
    """What a command builds to keep for its whole run (its scene's motion context, which
    builds its parts on first use: `SceneContext(..., around=kept_build)`): built with the
    collector paused and, inside `long_lived` (something frozen: in the command line's process
    that is the command's own), frozen with the rest of what it holds."""
    frozen = gc.get_freeze_count() > 0
    with paused():
        yield
        if frozen:
            gc.freeze()


@contextlib.contextmanager
def long_lived(load: Callable[[], T]) -> Iterator[T]:
    """What `load()` returns (a command's scene and its motion context), loaded with the
    collector paused and then, with all else that exists, frozen (`gc.freeze`) until the block
    ends: later full collections no longer walk it. Frozen before the collector is back, or its
    first collection would walk all that was loaded; unfrozen after, so that what the command
    leaves behind (OMPL's objects above all, see `sgplan.cli.main`) is still collected. Where
    something was frozen already (a host's own objects), nothing is frozen here: unfreezing
    would thaw the host's objects too."""
    ours = gc.get_freeze_count() == 0
    with paused():
        value = load()
        if ours:
            gc.freeze()
    try:
        yield value
    finally:
        if ours:
            gc.unfreeze()
