"""File helpers shared by every reader and writer.

Inputs: `-` is standard input; any other path must name a regular file (a FIFO, a device or a
directory is bad input, never a hang); JSON is parsed with bounded nesting and finite numbers.
Outputs: `-` is standard output; a symlink is written through to its target; a character device
or a FIFO (`/dev/null`, `/dev/stdout`) is written straight through; a regular file is replaced
atomically (temporary file beside it, then rename), so readers never see a partial file.
The outputs of one command are one set (`write_outputs`): every file is written in full to its
temporary beside the target and every stream written before any file is renamed, so a failed
command leaves all its files as they were, never some new beside some old.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

from sgplan.errors import InputError

T = TypeVar("T")
STDIO = "-"  # the path that means standard input or standard output
MAX_INT_DIGITS = 30  # an id or count with more digits is not a number sgplan can use


def is_stdio(path: str | Path) -> bool:
    return str(path) == STDIO


# --- inputs ------------------------------------------------------------------------------
def _check_name(path: str | Path, error: type[InputError]) -> str:
    name = str(path)
    if not name:
        raise error("empty path")
    if "\0" in name:
        raise error(f"{name!r}: a path cannot contain a NUL byte")
    return name


def _stat(name: str, error: type[InputError]) -> os.stat_result:
    try:
        return os.stat(name)
    except FileNotFoundError:
        raise error(f"{name}: no such file") from None
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise error(f"{name}: symbolic link loop") from None
        raise error(f"{name}: cannot read ({e.strerror or e})") from None
    except ValueError as e:  # a path too long for the OS, for instance
        raise error(f"{name}: invalid path ({e})") from None


def check_input_file(path: str | Path, error: type[InputError] = InputError) -> None:
    """InputError unless `path` names an existing regular file (or is `-`)."""
    name = _check_name(path, error)
    if name == STDIO:
        return
    mode = _stat(name, error).st_mode
    if stat.S_ISDIR(mode):
        raise error(f"{name}: is a directory, not a file")
    if not stat.S_ISREG(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
        raise error(f"{name}: is {kind}, not a regular file")


def read_bytes(path: str | Path, error: type[InputError] = InputError) -> bytes:
    """The contents of a regular file, or of standard input for `-`."""
    check_input_file(path, error)
    name = str(path)
    try:
        if name == STDIO:
            return sys.stdin.buffer.read()
        with open(name, "rb") as f:
            return f.read()
    except OSError as e:
        raise error(f"{name}: cannot read ({e.strerror or e})") from None


def read_text(path: str | Path, error: type[InputError] = InputError) -> str:
    try:
        return read_bytes(path, error).decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{path}: not UTF-8 text (byte {e.start})") from None


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"number {text[:20]}{'...' if len(text) > 20 else ''} is out of range")
    return v


def _short_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"integer of {len(text)} digits is out of range")
    return int(text)


# Only a number with more than MAX_INT_DIGITS digits in a row or a positive exponent of three
# digits can be out of range. A text without one is parsed without the Python hooks above
# (a large scene file calls them for every number); the scan maps every digit to 0
# and E to e, then looks for those shapes (a string that merely looks so takes the slow path).
_SHAPES = bytes.maketrans(b"123456789E", b"000000000e")
_RISKY = (b"0" * (MAX_INT_DIGITS + 1), b"e000", b"e+000")


def _risky_numbers(text: str) -> bool:
    shapes = text.encode("utf-8", "surrogatepass").translate(_SHAPES)
    return any(r in shapes for r in _RISKY)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: str, name: str, error: type[InputError] = InputError) -> Any:
    """Parse JSON text; nesting past Python's recursion limit, non-finite or overlong numbers
    and NaN/Infinity are bad input (`error`) with a one-line message naming `name`."""
    return _parse_json(text, name, error)


def _parse_json(text: str, name: str, error: type[InputError]) -> Any:
    try:
        if not _risky_numbers(text):  # no number in it can be out of range: C speed
            return json.loads(text, parse_constant=_no_constant)
        return json.loads(text, parse_float=_finite_float, parse_int=_short_int, parse_constant=_no_constant)
    except json.JSONDecodeError as e:
        raise error(f"{name}: malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except ValueError as e:
        raise error(f"{name}: malformed JSON: {e}") from None
    except RecursionError:
        raise error(f"{name}: JSON nested too deeply") from None


def read_json(path: str | Path, error: type[InputError] = InputError) -> Any:
    """Parse a JSON file (or standard input for `-`); every failure is `error`, one line."""
    return parse_json(read_text(path, error), str(path), error)


# --- outputs -----------------------------------------------------------------------------
def output_target(path: str | Path, made: Iterable[Path] = ()) -> Path | None:
    """Where writing `path` must go: None for standard output, else the symlink-resolved path.
    InputError for an empty path, a NUL byte, a symlink loop, a directory or a missing parent
    directory (unless it is one of `made`, see `check_output_parent`)."""
    name = _check_name(path, InputError)
    if name == STDIO:
        return None
    check_output_parent(name, made)
    real = Path(os.path.realpath(name))
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        return real
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise InputError(f"{name}: symbolic link loop") from None
        raise
    if stat.S_ISDIR(mode):
        raise InputError(f"{name}: is a directory, not a file")
    return real


def check_output_parent(name: str, made: Iterable[Path] = ()) -> None:
    """InputError unless the directory output `name` goes in exists, or is one of `made` (the
    resolved directories the command makes itself, as `compile -o DIR`): a typo in a directory
    name must not quietly become a new tree, as shells and most tools refuse it too."""
    parent = Path(os.path.realpath(name)).parent
    if parent.is_dir() or parent in set(made):
        return
    shown = os.path.dirname(name.rstrip("/")) or "."
    if parent.exists():
        raise InputError(f"{name}: {shown} is not a directory")
    raise InputError(f"{name}: directory {shown} does not exist")


def output_directory(name: str | Path) -> Path:
    """The resolved directory `name` of a file set the command may make itself (its own parent
    must exist); InputError when it is empty, has a missing parent or is not a directory."""
    text = _check_name(name, InputError)
    check_output_parent(text)
    d = Path(os.path.realpath(text))
    if d.exists() and not d.is_dir():
        raise InputError(f"{text}: exists and is not a directory")
    return d


def _is_stream(path: Path) -> bool:
    """An existing character device, FIFO or socket: written straight through, never replaced."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return False
    return not stat.S_ISREG(mode)


def check_outputs(paths: Iterable[str | Path | None], inputs: Iterable[str | Path | None] = (),
                  directories: Iterable[str | Path] = ()) -> None:
    """InputError unless every named output can be a target of one set (see `write_outputs`)
    and none is one of the command's `inputs`; commands call this before their work, so a bad
    name costs no planning. None is skipped."""
    ins = [i for i in inputs if i is not None and not is_stdio(i) and os.path.exists(i)]
    made = [output_directory(d) for d in directories]
    for name, target, _data in _resolve([(p, b"") for p in paths if p is not None], made):
        _not_an_input(name, target, ins)


def _not_an_input(name: str, target: Path | None, inputs: list[str | Path]) -> None:
    """InputError when output `name` is the same file as one of `inputs` (through links and
    symlinks): the output would destroy the input (a batch reading it would even see it empty)."""
    if target is None or not target.exists():
        return
    for i in inputs:
        if os.path.samefile(target, i):
            also = "" if str(i) == name else f" ({i})"
            raise InputError(f"{name}: is also an input{also}; write the output elsewhere")


def _resolve(outputs: Iterable[tuple[str | Path, bytes]], made: list[Path]) -> list[tuple[str, Path | None, bytes]]:
    """(name, target, data) per output: the target as `output_target`; two names for one
    target (or two `-`) are bad input: one of them would be lost."""
    seen: dict[Path | None, str] = {}
    out = []
    for path, data in outputs:
        target = output_target(path, made)
        if target in seen:
            raise InputError(f"{seen[target]!r} and {str(path)!r} name the same output")
        seen[target] = str(path)
        out.append((str(path), target, data))
    return out


def write_outputs(outputs: Mapping[str | Path, bytes], directories: Iterable[str | Path] = ()) -> None:
    """Write every output of one command as one set: all or none of the files are replaced.

    `directories` are the directories the set may make (`compile -o DIR`); every other output's
    directory must exist. First every name is resolved and every target checked (writable name,
    existing directory, replaceable file);
    then every regular file is written in full to a temporary file beside its target; then the
    streams (`-`, devices, FIFOs: they cannot be staged) are written; only when all of that
    succeeded are the temporary files renamed into place. A failure at any step removes the
    temporary files (and a directory made for them) and leaves every existing file as it was;
    a stream written before the failure stays written. The renames themselves are not undone if
    one fails: every target was checked first, so that takes a change made meanwhile by another
    process.
    """
    files: list[tuple[Path, bytes]] = []
    streams: list[tuple[str, Path | None, bytes]] = []
    made = [output_directory(d) for d in directories]
    for name, target, data in _resolve(outputs.items(), made):
        if target is None or _is_stream(target):
            streams.append((name, target, data))
        else:
            _check_replaceable(target)
            files.append((target, data))
    with contextlib.ExitStack() as stack:
        for d in made:
            stack.enter_context(_directory(d))
        staged = [(stack.enter_context(_temp_beside(t, d)), t) for t, d in files]
        for name, target, data in streams:
            _write_stream(name, target, data)
        for tmp, target in staged:
            os.replace(tmp, target)


def _write_stream(name: str, target: Path | None, data: bytes) -> None:
    if target is None:
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return
    try:
        with open(target, "wb") as f:  # /dev/full fails here with ENOSPC, as it should
            f.write(data)
    except OSError as e:
        raise OSError(e.errno, e.strerror, name) from None


def _check_replaceable(target: Path) -> None:
    """PermissionError for a file `os.replace` would refuse to replace: another user's file in
    a sticky directory such as /tmp (a directory is refused by `output_target`)."""
    try:
        st = os.lstat(target)
        parent = os.stat(target.parent)
    except FileNotFoundError:
        return
    if parent.st_mode & stat.S_ISVTX and os.geteuid() not in (0, st.st_uid, parent.st_uid):
        raise PermissionError(errno.EPERM, "cannot replace another user's file in a sticky directory", str(target))


@contextlib.contextmanager
def _directory(path: Path) -> Iterator[None]:
    """`path` (its parent exists), made if missing; on the way out, a directory made here is
    removed again if it is empty (the write failed: nothing was renamed into it)."""
    if path.is_dir():
        yield
        return
    path.mkdir()
    try:
        yield
    finally:
        with contextlib.suppress(OSError):  # not empty: it holds the new files
            path.rmdir()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` (see the module docstring for `-`, symlinks and devices)."""
    write_outputs({path: data})


@contextlib.contextmanager
def _temp_beside(target: Path, data: bytes) -> Iterator[str]:
    """A complete temporary copy of `data` in target's directory; removed unless renamed."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        # mkstemp creates 0600 files; give the result the mode a plain open() would.
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        yield tmp
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_file_set(directory: str | Path, files: Mapping[str, bytes]) -> None:
    """Replace the files of `directory` as one set (`write_outputs`): never a new file beside
    an old one of the same set."""
    name = _check_name(directory, InputError)
    write_outputs({Path(name) / fname: data for fname, data in files.items()}, directories=(name,))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))
