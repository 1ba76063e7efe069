"""The `sgplan` command line. Subcommands live in `sgplan/commands/` and are imported on use,
so `sgplan --help` stays fast; this is the only place where errors become exit codes."""

from __future__ import annotations

import importlib
import logging
import sys

import click

from sgplan.errors import EXIT_CODES, SgplanError

# name -> module under sgplan.commands exporting `command`
COMMANDS = {
    "info": "info",
    "convert": "convert",
    "show": "show",
    "generate": "generate",
    "goal": "goal",
    "compile": "compile_cmd",
    "solve": "solve",
    "validate": "validate",
    "bench": "bench",
}


class LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return [n for n, mod in COMMANDS.items() if importlib.util.find_spec(f"sgplan.commands.{mod}") is not None]

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        mod = COMMANDS.get(name)
        if mod is None or importlib.util.find_spec(f"sgplan.commands.{mod}") is None:
            return None
        return importlib.import_module(f"sgplan.commands.{mod}").command

    def invoke(self, ctx: click.Context):  # type: ignore[no-untyped-def]
        try:
            return super().invoke(ctx)
        except SgplanError as e:
            click.echo(f"sgplan: error: {e}", err=True)
            ctx.exit(e.exit_code)
        except KeyboardInterrupt:
            click.echo("sgplan: interrupted", err=True)
            ctx.exit(130)


_EPILOG = "Exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items())


@click.group(cls=LazyGroup, epilog=_EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="-v logs planner command lines, -vv debug output.")
@click.version_option(package_name="sgplan")
def cli(verbose: int) -> None:
    """Task and motion planning in hierarchical 3D scene graphs."""
    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")


def main() -> None:
    cli(prog_name="sgplan")


if __name__ == "__main__":
    main()
