"""The ``fusebench`` command: run suites, list plugins, fuse and score image files.

Every error a user can cause (a :class:`~fusebench.FuseBenchError`) ends the command with one line
``fusebench: error: <message>`` on stderr and exit code 2; usage errors exit with 2 as well, and
so does an operating-system error no writer named (standard output on a full disk).

One module per command, each with ``add_parser(commands)`` (its sub-parser) and ``run(args)``
(its handler, returning the exit code); :mod:`.common` holds what several of them share. A
command imports pandas and the like only in ``run``, so that building the parser stays quick.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import fusebench

from ..errors import FuseBenchError, OutputError, write_reason
from . import (
    datasets,
    evaluate,
    export,
    fuse,
    info,
    listing,
    register,
    report,
    robustness,
    run,
    score,
    subjective,
    validate,
)
from .common import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_USER_ERROR, find_default_suite

# in the order 'fusebench --help' lists them
COMMANDS = (
    run,
    validate,
    evaluate,
    export,
    report,
    subjective,
    register,
    robustness,
    datasets,
    info,
    listing,
    fuse,
    score,
)

__all__ = ["COMMANDS", "build_parser", "find_default_suite", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help (0) and on usage errors (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USER_ERROR
    try:
        code = args.command(args)
        _flush_stdout()
        return code
    except FuseBenchError as exc:
        message = " ".join(str(exc).split())  # exactly one line, whatever the message holds
        print(f"fusebench: error: {message}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("fusebench: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (`fusebench list | head`): stop quietly, as Unix tools do, and
        # keep Python from failing again when it flushes stdout at exit
        _discard_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # the writers name their files (errors.writing): not these
        print(f"fusebench: error: {_os_error(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR


def _flush_stdout() -> None:
    """Flush standard output while :func:`main` still handles errors (not at exit).

    A reader that left, or a full disk, then shows up as such, not as a traceback.
    """
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        _discard_stdout()  # what is left in the buffer would fail again at exit
        raise OutputError(f"cannot write standard output: {write_reason(Path(), exc)}") from None


def _discard_stdout() -> None:
    """Send what is left of standard output to the null device."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _os_error(exc: OSError) -> str:
    """The one line of an operating-system error that reached :func:`main`.

    A write to standard output that failed before the end (``fusebench list > /dev/full``)
    has no file name.
    """
    if exc.filename is None:
        return write_reason(Path(), exc)
    return f"{exc.filename}: {write_reason(Path(exc.filename), exc)}"


class OneLineErrorParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, pointing to ``--help``."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see 'PROG --help')`` and exit with status 2."""
        message = " ".join(message.split())
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``fusebench`` command and its subcommands."""
    parser = OneLineErrorParser(
        prog="fusebench",
        description="Benchmark harness for pixel-level image fusion: fusion algorithms, objective "
        "metrics with and without a reference, generated datasets and reports.",
        epilog="Run 'fusebench COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"fusebench {fusebench.__version__}")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(commands)
    return parser
