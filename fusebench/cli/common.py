"""What several commands share: exit codes, option types, ``--param``, output and image reading."""

from __future__ import annotations

import argparse
import math
import sys
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import fusebench

from ..errors import InputError, ParameterError, SuiteError
from ..images import read_image, write_bytes
from ..ranges import Range

EXIT_TASKS_FAILED = 1
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a tool whose reader left
FAILURES_SHOWN = 10
DEFAULT_SUITE = Path("suites") / "quickstart.toml"
REPORT_FORMATS = ("md", "latex", "csv", "json", "html")


def add_command(
    commands,
    name: str,
    handler: Callable[[argparse.Namespace], int],
    summary: str,
    description: str,
    epilog: str = "",
) -> argparse.ArgumentParser:
    """Add the sub-parser of command ``name``, which runs ``handler(args)``.

    Parameters
    ----------
    commands
        The ``add_subparsers()`` object of the parent parser.
    name : str
        The command's name.
    handler : callable
        The command's ``run(args) -> int``.
    summary : str
        One line for the parent's list of commands.
    description : str
        The paragraph of ``fusebench NAME --help``, wrapped to 78 columns.
    epilog : str
        Examples, kept line by line.

    Returns
    -------
    argparse.ArgumentParser
        The command's parser, to add its options to.
    """
    # the raw formatter keeps the examples' lines; the description is wrapped here instead
    command = commands.add_parser(
        name,
        help=summary,
        description=textwrap.fill(description, 78),
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    command.set_defaults(command=handler)
    return command


def number(
    kind: type = int,
    *,
    allow_zero: bool = False,
    within: Range | None = None,
    noun: str | None = None,
):
    """A converter of option values to finite positive (or non-negative) numbers, or a range.

    Parameters
    ----------
    kind : {int, float}
        The type of the value: ``"1.5"`` is no integer.
    allow_zero : bool
        Accept 0 as well.
    within : Range, optional
        The values allowed instead of the positive ones, described with ``noun`` in the
        message (:data:`fusebench.ranges.TIMEOUT` for ``--timeout``).

    Returns
    -------
    callable
        ``convert(text, option=None)``, for argparse's ``type=``: the number ``text`` stands
        for. A bad value raises :class:`argparse.ArgumentTypeError` (argparse reports it with the
        usage), or, when ``option`` is given, :class:`ParameterError` naming it (for a value a
        command converts itself).
    """
    integer = kind is int
    if within is None:
        within = Range(0, math.inf, open_low=not allow_zero)
        sign = "non-negative" if allow_zero else "positive"
        expected = f"expected a {sign} {'integer' if integer else 'number'}"
    else:
        expected = f"expected {within.describe(integer=integer, noun=noun)}"

    def convert(text: str, option: str | None = None):
        value = within.parse(text, integer=integer)
        if value is None:
            if option is None:
                raise argparse.ArgumentTypeError(f"{expected}, got {text!r}")
            raise ParameterError(f"{option}: {expected}, got {text!r}")
        return float(value) if kind is float else value

    return convert


def add_param_option(parser: argparse.ArgumentParser, kind: str) -> None:
    """The repeatable ``-p/--param KEY=VALUE`` option, for parameters of a ``kind`` plugin."""
    parser.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        type=key_value,
        metavar="KEY=VALUE",
        help=f"{kind} parameter, repeatable (values are converted to the type of "
        f"the default; see 'fusebench list')",
    )


def key_value(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` as ``(key, value)``; the value may be empty or hold '='."""
    key, separator, value = text.partition("=")
    if not separator or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), value


def params(pairs: list[tuple[str, str]]) -> dict[str, str]:
    """The ``--param`` pairs as a dict; a key given twice is an error."""
    given: dict[str, str] = {}
    for key, value in pairs:
        if key in given:
            raise ParameterError(f"--param {key} given more than once")
        given[key] = value
    return given


def dataset_params(args: argparse.Namespace) -> dict[str, str]:
    """The dataset parameters of ``-p`` with ``--root`` added as the root parameter."""
    given = params(args.param)
    if args.root is not None:
        if "root" in given:
            raise ParameterError("give the root once: --root or --param root=...")
        given["root"] = str(args.root)
    return given


def check_report_format(format: str, output: Path | None) -> None:
    """Reject an unknown report format, and html without a file to write."""
    if format not in REPORT_FORMATS:
        raise ParameterError(
            f"unknown report format {format!r}; valid: {', '.join(REPORT_FORMATS)}"
        )
    if format == "html" and output is None:
        raise ParameterError("--format html needs -o FILE (it writes one file with its images)")


def write_output(text: str, path: Path | None) -> Path | None:
    """Write ``text`` to ``path``, or to standard output when there is no path.

    Parameters
    ----------
    text : str
        What to write (UTF-8 in a file).
    path : Path, optional
        The file, written through a temporary file beside it so that a reader never sees half
        of it; its folder is made.

    Returns
    -------
    Path or None
        The file written; None for standard output.
    """
    if path is None:
        sys.stdout.write(text)
        return None
    return write_bytes(path, text.encode())


def read_images(
    paths: Sequence[Path], keep_channels: bool = False
) -> tuple[list[np.ndarray], float]:
    """Read image files that must share one data range (bit depth); see :func:`read_image`."""
    images, ranges = zip(*(read_image(path, keep_channels=keep_channels) for path in paths))
    if len(set(ranges)) > 1:
        listing = ", ".join(f"{path}: {value:g}" for path, value in zip(paths, ranges))
        raise InputError(f"images differ in data range ({listing}); convert them to one bit depth")
    return list(images), ranges[0]


def find_default_suite(cwd: Path | None = None) -> Path:
    """``suites/quickstart.toml`` of the current directory, else of the source checkout's."""
    candidates = [
        (cwd or Path.cwd()) / DEFAULT_SUITE,
        Path(fusebench.__file__).resolve().parents[1] / DEFAULT_SUITE,
    ]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise SuiteError(
        f"no SUITE given and no {DEFAULT_SUITE} found (looked in "
        f"{' and '.join(str(c.parent) for c in candidates)}); pass a suite file"
    )
