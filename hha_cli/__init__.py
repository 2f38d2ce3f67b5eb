"""The ``hha`` command line: the top layer, importing every package below it.

Layers, lowest first: ``hha_plant`` < ``hha_ctrl`` < ``fmu`` < ``hha_experiments`` <
``dashboard`` < ``hha_cli`` (the import-linter contract in ``pyproject.toml``). Every
subcommand lives in a module of :mod:`hha_cli.commands` with ``register(subparsers)``,
its argument types in :mod:`hha_cli.args`; this module imports those modules explicitly
(no import by string) and adds their subcommands. The command modules import only the
standard library at import time and load the heavy modules in their handlers, so
``hha --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from hha_cli.commands import build, claims, dashboard, plant, simulate, sweep, tune

#: The command modules, in the order their subcommands appear in ``hha --help``.
COMMAND_MODULES = (plant, simulate, claims, build, sweep, tune, dashboard)


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (``PROG: error: ...``), status 2.

    Subcommand parsers are of the same class (``add_subparsers`` uses the parent's).
    Options are never abbreviated: ``--set`` must not quietly stand for ``--settings``.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` (one line; ``--help`` shows the usage) and exit 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(message: object) -> str:
    """``message`` as text on one line (line breaks become ``; ``)."""
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM (what systemd, docker and CI send) raises KeyboardInterrupt, as SIGINT does.

    Every command then stops through its ``finally`` blocks: the dashboard stops its
    threads, its analysis worker process and the server; a sweep closes its Dask cluster
    and keeps the finished rows. Without it, SIGTERM ends the interpreter at once and its
    child processes outlive it. The previous handler comes back afterwards (the command
    line may run inside another program, e.g. the tests). Main thread only.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _drop_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's final flush of the
    closed pipe raises nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout replaced (tests): nothing to do
        pass


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered subcommand."""
    parser = OneLineParser(
        prog="hha",
        description="Co-simulation of the 3-DOF serial-parallel hybrid humanoid arm (HHA).",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hha`` console script; returns the process exit code.

    Bad input never ends in a traceback: the parser refuses malformed values (status 2,
    one line); a ``ValueError`` (``ParameterError`` included) or ``OSError`` that a
    command raises for its input is printed as ``hha COMMAND: error: ...`` on one line,
    status 2.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        with terminate_as_interrupt():
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`hha sweep params | head`): stop quietly
        _drop_stdout()
        return 141  # 128 + SIGPIPE, as a command killed by the broken pipe
    except (ValueError, OSError) as exc:
        from hha_cli.messages import user_words

        print(f"hha {args.command}: error: {one_line(user_words(exc))}", file=sys.stderr)
        return 2
