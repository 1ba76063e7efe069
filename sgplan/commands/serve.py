"""`sgplan serve [FILE]`: a warm session over standard input and output, one JSON request per
line in, one JSON answer per line out, in order, each flushed as it is written."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from typing import IO, Any

import click

from sgplan.commands._options import PATH, example

MAX_LINE_BYTES = 16 << 20  # a request line longer than this is refused, read past in pieces of this size


@click.command(epilog=example(
    "printf '%s\\n' '{\"id\": 1, \"op\": \"solve\"}' '{\"id\": 2, \"op\": \"validate\", \"plan\": 1}' "
    "| sgplan serve problems/office.problem.json"))
@click.argument("file", type=PATH, required=False)
@click.option("--max-plans", type=click.IntRange(1, 100_000), default=64, show_default=True,
              help="Plans kept for later repair, validate and update answers (the least recently used go first).")
@click.option("--max-line-bytes", type=click.IntRange(1024, 1 << 30), default=MAX_LINE_BYTES, show_default=True,
              help="A longer request line is answered with an error (and read past without being held whole).")
def command(file: str | None, max_plans: int, max_line_bytes: int) -> None:
    """Answer requests (ops load, update, solve, repair, validate, diff, info, shutdown), one JSON
    object per line such as {"id": 1, "op": "solve"}, until `shutdown`, the end of the input, or
    SIGTERM. FILE (a problem or scene) is loaded first; a
    bad request gets an error answer and the session goes on. Requests and answers:
    docs/changing-world.md."""
    from sgplan.collector import paused
    from sgplan.session import Session

    with Session(max_plans=max_plans) as session:
        if file is not None:
            with paused():
                _load_first(session, file)
        for line in _lines(sys.stdin.buffer, max_line_bytes):
            with paused():  # each request's scenes built without collections; its garbage collected after
                answer = session.handle(line) if isinstance(line, dict) else line.answer
            _write(answer)
            if session.closed:
                return


class _Refused:
    """A line answered without reaching the session: unreadable, or too long."""

    def __init__(self, answer: dict[str, Any]) -> None:
        self.answer = answer


def _load_first(session: Any, file: str) -> None:
    """FILE loaded as a `load` request would load it; a bad one is the command's error (exit 2)."""
    from sgplan.load import load_any

    _scene, problem = load_any(file)
    if problem is not None:
        session.load_problem(file)
    else:
        session.load_scene(file)


PIECE_BYTES = 1 << 16  # lines are read in pieces of this size: a refused line's memory is small blocks, returned


def _lines(stream: IO[bytes], limit: int) -> Iterator[dict[str, Any] | _Refused]:
    """Each non-blank line parsed, or refused with its answer; a line past `limit` bytes is
    read past piece by piece, never held whole."""
    from sgplan.session import error_answer

    number = 0
    while True:
        raw = _line(stream, limit)
        if raw is None:
            return
        number += 1
        if raw is _TOO_LONG:
            yield _Refused(error_answer(None, 2, f"line {number}: longer than {limit} bytes: refused"))
        elif raw.strip():
            yield _parse(raw, number)


_TOO_LONG = b"\0too long"  # a marker: no line read can be this object


def _line(stream: IO[bytes], limit: int) -> bytes | None:
    """The next line (None at the end of the input), or `_TOO_LONG` once a line longer than
    `limit` has been read past."""
    pieces, size = [], 0
    while True:
        piece = stream.readline(PIECE_BYTES)
        if not piece:
            return b"".join(pieces) if pieces else None
        size += len(piece)
        if size > limit:
            del pieces[:]
            while not piece.endswith(b"\n") and (piece := stream.readline(PIECE_BYTES)):
                pass
            return _TOO_LONG
        pieces.append(piece)
        if piece.endswith(b"\n"):
            return b"".join(pieces)


def _parse(raw: bytes, number: int) -> dict[str, Any] | _Refused:
    from sgplan.errors import InputError
    from sgplan.io import parse_json
    from sgplan.session import error_answer

    try:
        data = parse_json(raw.decode("utf-8"), f"line {number}")
    except UnicodeDecodeError as e:
        return _Refused(error_answer(None, 2, f"line {number}: not UTF-8 text (byte {e.start})"))
    except InputError as e:
        return _Refused(error_answer(None, 2, str(e).replace(" at line 1 column ", " at column ")))
    if not isinstance(data, dict):
        return _Refused(error_answer(None, 2, f"line {number}: a request must be a JSON object, got {str(data)[:40]}"))
    return data


def _write(answer: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(answer, separators=(",", ":")) + "\n")
    sys.stdout.flush()
