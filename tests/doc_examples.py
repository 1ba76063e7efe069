"""The examples of README.md, docs/*.md and every command's --help, found and run on their own
(`tests/test_doc_examples.py`, `tests/test_help_examples.py`), so a page cannot drift from the code.

Each shell block (a fenced `sh`/`bash`/`shell` block, a `console` block's `$ ` lines, or a block
indented by four spaces) and each `python` block runs in a fresh temporary copy of the shipped
files (what git tracks, and new files it does not ignore), from the copy's root, with this
interpreter's `sgplan` and `python` first on PATH. It passes when it exits 0 (or with a code its
marker allows, then with a line on stderr saying why) and leaves every shipped file as it was.
New pages are picked up as they appear. A fenced block of anything else names its language
(`text`, `json`, `pddl`, ...), so no shell block can hide from this test untagged.

A block is marked by an HTML comment on the line above it:
`<!-- example: slow -->` (run under `-m slow` only), `<!-- example: exit 0,1 -->` (those exit
codes allowed), `<!-- example: overwrites docs/bench -->` (the page says the block rewrites
those shipped files), `<!-- example: not run (why) -->` only when it truly cannot run here (an
install that needs the network, the test run itself); `NOT_RUN_ALLOWED` below caps that list.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHELL = {"sh", "bash", "shell", "console"}
PYTHON = {"python", "py", "python3"}
MARKER = re.compile(r"^<!--\s*example:\s*(.*?)\s*-->$")
FENCE = re.compile(r"^```\s*([\w+-]*)")
NOT_RUN_ALLOWED = 3  # blocks that truly cannot run here: a reviewer sees this number grow
TIMEOUT_S, SLOW_TIMEOUT_S = 180, 3 * 3600


@dataclass(frozen=True)
class Example:
    page: str  # relative to the repository root
    line: int  # of the block's first code line, from 1
    lang: str  # "sh" or "python" (a console block becomes "sh" of its `$ ` lines)
    code: str
    marker: str = ""  # the text of its `<!-- example: ... -->` comment

    @property
    def slow(self) -> bool:
        return "slow" in re.split(r"[;,\s]+", self.marker)

    @property
    def not_run(self) -> str | None:
        m = re.match(r"not run\s*\((.+)\)", self.marker)
        return m.group(1) if m else None

    @property
    def exits(self) -> tuple[int, ...]:
        m = re.search(r"exit ([\d,]+)", self.marker)
        return tuple(int(c) for c in m.group(1).split(",")) if m else (0,)

    @property
    def overwrites(self) -> tuple[str, ...]:
        m = re.search(r"overwrites ([^;]+)", self.marker)
        return tuple(m.group(1).split()) if m else ()

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def pages(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def examples_of(text: str, page: str) -> list[Example]:
    """The runnable blocks of one page, in order."""
    lines = text.splitlines()
    out: list[Example] = []
    i = 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if fence:
            end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), len(lines))
            _add(out, page, i, fence.group(1).lower(), lines[i + 1:end], lines)
            i = end + 1
        elif _indented_block_starts(lines, i):
            end = next((j for j in range(i, len(lines)) if lines[j].strip() and not lines[j].startswith("    ")), len(lines))
            _add(out, page, i - 1, "sh", [line[4:] for line in lines[i:end]], lines)
            i = end
        else:
            i += 1
    return out


def _indented_block_starts(lines: list[str], i: int) -> bool:
    """A code block of four-space indentation: after a blank line, not a list item's continuation."""
    if not lines[i].startswith("    ") or not lines[i].strip() or i == 0 or lines[i - 1].strip():
        return False
    before = next((line for line in reversed(lines[:i]) if line.strip()), "")
    return not re.match(r"\s*([-*+]|\d+\.)\s", before) and not before.startswith("    ")


def _add(out: list[Example], page: str, opening: int, lang: str, body: list[str], lines: list[str]) -> None:
    """`opening`: the index of the fence line (or of the blank line above an indented block)."""
    above = next((line.strip() for line in reversed(lines[:opening]) if line.strip()), "")
    marker = m.group(1) if (m := MARKER.match(above)) else ""
    if lang == "console":
        body = [line[2:] for line in body if line.startswith("$ ")]
    if lang in SHELL:
        out.append(Example(page, opening + 2, "sh", "\n".join(body) + "\n", marker))
    elif lang in PYTHON:
        out.append(Example(page, opening + 2, "python", "\n".join(body) + "\n", marker))


def all_examples(root: Path = ROOT) -> list[Example]:
    return [e for p in pages(root) for e in examples_of(p.read_text(), str(p.relative_to(root)))]


# --- running one ---------------------------------------------------------------------------------
def shipped_files(root: Path = ROOT) -> list[str]:
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
                            capture_output=True, check=True).stdout.decode().split("\0")
    return sorted(f for f in listed if f and (root / f).is_file())


def fresh_copy(dest: Path, root: Path = ROOT) -> dict[str, str]:
    """Copy the shipped files to `dest`; their digests, to tell afterwards what a block changed."""
    digests = {}
    for name in shipped_files(root):
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / name, dest / name)
        digests[name] = hashlib.sha256((root / name).read_bytes()).hexdigest()
    return digests


def run_example(example: Example, copy: Path, digests: dict[str, str], timeout: float = TIMEOUT_S) -> str | None:
    """None when the block ran as its page says; else what went wrong, for the failure message."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("PYTHONPATH", None)
    argv = ["bash", "-e", "-o", "pipefail", "-c", example.code] if example.lang == "sh" else [sys.executable, "-c", example.code]
    try:
        r = subprocess.run(argv, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"{example.id}: still running after {timeout:g} s (mark it `<!-- example: slow -->`?)"
    problems = []
    if r.returncode not in example.exits:
        problems.append(f"exit {r.returncode} (expected {', '.join(map(str, example.exits))})")
    elif r.returncode != 0 and not r.stderr.strip():
        problems.append(f"exit {r.returncode} without a line on stderr saying why")
    changed = [n for n, d in digests.items() if digest(copy / n) != d and not n.startswith(example.overwrites)]
    if changed:
        problems.append(f"changed shipped files {changed[:5]} (say so with `<!-- example: overwrites PATH -->`)")
    if not problems:
        return None
    tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
    return f"{example.id}: {'; '.join(problems)}\n--- the block:\n{example.code}--- its last output:\n{tail}"


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else "gone"
