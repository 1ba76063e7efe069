"""`--search` checked before any planning starts, so that a bad value is bad input (exit 2) and
not a planner failure (exit 3) after the first task has been compiled and translated.

`cost` and `fast` are sgplan's own (sgplan.task.search). Another value without "(" is an alias: it must be in the driver's own table (its `driver/aliases.py`:
the configurations and the portfolios). A value with "(" is a search string: Fast Downward's own
argument check runs on it, the `downward` binary given a task of one variable and one operator
(a few milliseconds), so whatever the binary accepts is accepted and its message is the error's.
When the planner itself is missing the check says nothing: the run reports that (exit 3).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from sgplan.errors import InputError, PlannerError
from sgplan.task.search import NAMED

CHECK_SECONDS = 10.0  # wall clock for the binary's check (it answers in milliseconds)
SEARCH_INPUT_ERROR = 33  # the binary's exit code for options it cannot parse (driver/returncodes.py)
# One variable, one operator that reaches the goal: any search configuration answers at once.
_TINY_TASK = """begin_version
3
end_version
begin_metric
0
end_metric
1
begin_variable
var0
-1
2
Atom a()
NegatedAtom a()
end_variable
0
begin_state
1
end_state
begin_goal
1
0 0
end_goal
1
begin_operator
reach-a
0
1
0 0 -1 0
1
end_operator
0
"""


def check_search(search: str, driver: Path | None = None) -> None:
    """InputError (one line naming --search) unless Fast Downward accepts `search`; `driver`:
    the `fast-downward.py` to ask (None: the installed one)."""
    if not search.strip():
        raise InputError("--search: empty; give cost, fast, a Fast Downward alias (lama-first) or a search string (astar(blind()))")
    if search in NAMED:  # sgplan's own (sgplan.task.search), not the driver's
        return
    home = _downward_dir(driver)
    if home is None:
        return
    if "(" not in search:
        names = _alias_names(home)
        if names is not None and search not in names:
            raise InputError(f"--search: unknown alias {search!r} (the driver's aliases: {', '.join(sorted(names))})")
        return
    why = _rejected(home / "builds" / "release" / "bin" / "downward", search)
    if why is not None:
        raise InputError(f"--search {search!r}: Fast Downward rejects it: {why}")


def _downward_dir(driver: Path | None) -> Path | None:
    from sgplan.task.fd import locate_driver

    try:
        path = Path(driver) if driver is not None else locate_driver()
    except PlannerError:
        return None
    return path.absolute().parent if path.is_file() else None


def _alias_names(home: Path) -> frozenset[str] | None:
    """The names `--alias` takes, from the driver's own table (None: no table to read there)."""
    if not (home / "driver" / "aliases.py").is_file():
        return None
    with _driver_package(home) as name:
        aliases = importlib.import_module(f"{name}.aliases")
        return frozenset(aliases.ALIASES) | frozenset(aliases.PORTFOLIOS)


@contextlib.contextmanager
def _driver_package(home: Path) -> Iterator[str]:
    """The driver's `driver` package imported under a private name (its modules import each
    other relatively), and removed from `sys.modules` again afterwards."""
    name = "_sgplan_fd_driver"
    spec = importlib.util.spec_from_file_location(name, home / "driver" / "__init__.py",
                                                  submodule_search_locations=[str(home / "driver")])
    assert spec is not None and spec.loader is not None
    sys.modules[name] = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(sys.modules[name])
        yield name
    finally:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            del sys.modules[key]


def _rejected(binary: Path, search: str) -> str | None:
    """Fast Downward's reason for refusing `search`, or None when it accepts it (or the binary
    is missing: the run will say so)."""
    if not binary.is_file():
        return None
    with tempfile.TemporaryDirectory(prefix="sgplan-search-") as work:
        try:
            done = subprocess.run([str(binary), "--search", search, "--internal-plan-file", str(Path(work) / "plan")],
                                  input=_TINY_TASK, capture_output=True, text=True, cwd=work, timeout=CHECK_SECONDS, check=False)
        except subprocess.TimeoutExpired:
            return None  # it parsed the options and is searching: accepted
    if done.returncode != SEARCH_INPUT_ERROR:
        return None
    return _reason(done.stderr, search)


def _reason(stderr: str, search: str) -> str:
    """The binary's own words: its lines after the traceback of parse steps, without the echo
    of the string and its caret ("Plugin 'foo' is not defined.", "Unknown keyword argument: x
    Valid keyword arguments are: ...")."""
    echo = search.replace(" ", "")
    words = [ln.strip() for ln in stderr.splitlines()
             if ln.strip() and not ln.startswith(" ") and ln.strip() not in ("Traceback:", "Usage error occurred.", echo)]
    return " ".join(words) or "a usage error"
