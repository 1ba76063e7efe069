"""The `sgplan` command line. Subcommands live in `sgplan/commands/` and are imported on use,
so `sgplan --help` stays fast; this is the only place where errors become exit codes."""

from __future__ import annotations

import importlib
import signal
import sys
import warnings
from typing import Any, NoReturn

import click

from sgplan.errors import EXIT_CODES, EXIT_INTERNAL, SgplanError

EXIT_SIGINT = 128 + signal.SIGINT  # 130, as a shell reports a command Ctrl-C ended
INTERRUPTED = "interrupted by SIGINT (Ctrl-C)"

# name -> one-line help. The help lives here so that `sgplan --help` lists the commands without
# importing them; each is `command` in the sgplan.commands module of its name (or `_MODULES`').
COMMANDS = {
    "info": "Counts of a scene or problem file.",
    "convert": "Convert any readable scene to sgplan-scene/1.",
    "show": "Draw a scene, problem or plan: PNG, SVG, PDF or HTML.",
    "generate": "Generate a map: alley, grid, office, city, kitti.",
    "goal": "Sample a DNF goal of N clauses with K literals.",
    "compile": "Write domain.pddl, problem.pddl and symbols.json.",
    "solve": "Plan for a problem (or a scene with --start/--goal).",
    "validate": "Check a plan against the execution semantics.",
    "progress": "The problem after a plan's first K motion steps.",
    "repair": "Repair a plan part done for a changed scene.",
    "diff": "What changed between two scene graphs, by node id.",
    "serve": "A warm session: JSON requests on stdin, answers on stdout.",
    "bench": "Benchmark suites (run) and their report with figures (report).",
}
_MODULES = {"compile": "compile_cmd"}  # not `compile`, the builtin's name


class LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        return importlib.import_module(f"sgplan.commands.{_MODULES.get(name, name)}").command

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        with formatter.section("Commands"):
            formatter.write_dl(list(COMMANDS.items()))

    def main(self, args: Any = None, prog_name: str | None = None, **extra: Any) -> NoReturn:
        """Click's main, except that usage errors are one line in sgplan's form and library
        warnings (shapely's RuntimeWarnings on degenerate geometry) go to the log, not stderr."""
        extra.pop("standalone_mode", None)
        with warnings.catch_warnings():
            warnings.showwarning = _log_warning
            try:
                rv = super().main(args, prog_name, standalone_mode=False, **extra)
            except click.ClickException as e:  # usage errors: bad option, missing argument
                _error(e.format_message(), e.exit_code, e.ctx if isinstance(e, click.UsageError) else None)
            except click.exceptions.Abort:  # Ctrl-C while click itself reads input
                _error(INTERRUPTED, EXIT_SIGINT, None)
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx: click.Context):  # type: ignore[no-untyped-def]
        try:
            return super().invoke(ctx)
        except SgplanError as e:
            click.echo(f"sgplan: error: {_one_line(str(e))}", err=True)
            for line in e.details:  # the reasons under the one line, each once
                click.echo(f"  {_one_line(line)}", err=True)
            ctx.exit(e.exit_code)
        except KeyboardInterrupt:
            click.echo(f"sgplan: error: {INTERRUPTED}", err=True)
            ctx.exit(EXIT_SIGINT)
        except (click.exceptions.Exit, click.ClickException, click.exceptions.Abort):
            raise
        except BrokenPipeError:  # the reader stopped early (`| head`): what it read is what it wanted
            _silence_stdout()
            ctx.exit(0)
        except OSError as e:  # an output path that cannot be written, a full disk
            where = f"{e.filename}: " if e.filename else ""
            click.echo(f"sgplan: error: {where}{_one_line(e.strerror or str(e))}", err=True)
            ctx.exit(2)
        except Exception as e:  # a bug: one line for the user, the traceback at -vv
            import logging

            logging.getLogger("sgplan").debug("internal error", exc_info=True)
            msg = _one_line(f"{e.__class__.__name__}: {e}")
            click.echo(f"sgplan: error: internal error: {msg} (run with -vv for the traceback)", err=True)
            ctx.exit(EXIT_INTERNAL)


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's flush at exit does not fail again."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _one_line(text: str, limit: int = 500) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _error(message: str, code: int, ctx: click.Context | None) -> NoReturn:
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    click.echo(f"sgplan: error: {_one_line(message)}{hint}", err=True)
    sys.exit(code)


def _log_warning(message: Any, category: type[Warning], filename: str, lineno: int, *_: Any) -> None:
    import logging

    logging.getLogger("sgplan").info("%s: %s (%s:%d)", category.__name__, message, filename, lineno)


_EPILOG = "Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items())


@click.group(cls=LazyGroup, epilog=_EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="-v logs planner command lines, -vv debug output.")
@click.version_option(package_name="sgplan")
def cli(verbose: int) -> None:
    """Task and motion planning in hierarchical 3D scene graphs."""
    import logging  # here, not at the top: `sgplan --help` never logs

    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")


def _exit_on_signal(signum: int, _frame: object) -> None:
    """SIGTERM / SIGHUP end sgplan as an exception would: ``with`` blocks close the planner
    workers, which kill what they run and remove their directories, before the process exits."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)  # a second signal must not cut the clean-up short
    click.echo(f"sgplan: error: stopped by {signal.Signals(signum).name}", err=True)
    raise SystemExit(128 + signum)


def main() -> None:
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _exit_on_signal)
    # No gc.freeze() before exit here, although it would spare the final collections:
    # OMPL's objects must be collected, or nanobind prints a leak report on stderr at exit.
    cli(prog_name="sgplan")


if __name__ == "__main__":
    main()
