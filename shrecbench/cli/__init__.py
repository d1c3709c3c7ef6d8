"""The ``shrecbench`` command line: thin click commands that parse, call the Python API, print.

Every :class:`~shrecbench.core.errors.ShrecbenchError` (an input error) and every ``OSError`` (an
unreadable or unwritable path, a full disk) becomes a one-line message on stderr and exit code 2;
no traceback unless ``--debug`` is given.
"""

from __future__ import annotations

import logging
import sys

import click

from shrecbench import __version__
from shrecbench.core.errors import ShrecbenchError


class _FriendlyGroup(click.Group):
    def invoke(self, ctx: click.Context):  # type: ignore[no-untyped-def]
        try:
            return super().invoke(ctx)
        except ShrecbenchError as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"Error: {exc}", err=True)
            sys.exit(2)
        except OSError as exc:  # unwritable or missing paths, a full disk: an input/output error
            if ctx.obj and ctx.obj.get("debug"):
                raise
            where = exc.filename if exc.filename is not None else ""
            reason = exc.strerror or str(exc)
            click.echo(f"Error: {where}: {reason}" if where else f"Error: {reason}", err=True)
            sys.exit(2)


@click.group(cls=_FriendlyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="shrecbench")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.option("-v", "--verbose", count=True, help="Log more (-v info, -vv debug).")
@click.pass_context
def main(ctx: click.Context, debug: bool, verbose: int) -> None:
    """shrecbench: the SHREC'10 feature detection and description benchmark."""
    ctx.obj = {"debug": debug}
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s: %(message)s")


def _add_subcommands() -> None:
    from . import compare, dataset, evaluate, meshes, plugins, reproduce

    for module in (plugins, meshes, dataset, evaluate, compare, reproduce):
        for command in module.COMMANDS:
            main.add_command(command)


_add_subcommands()
