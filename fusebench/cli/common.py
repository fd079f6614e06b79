"""What several commands share: exit codes, option types, ``--param``, output and image reading."""

from __future__ import annotations

import argparse
import errno
import math
import os
import shutil
import sys
import tempfile
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import fusebench

from ..errors import InputError, ParameterError, SuiteError, writing
from ..images import is_stream, read_image, write_bytes
from ..ranges import Range

EXIT_TASKS_FAILED = 1
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a tool whose reader left
FAILURES_SHOWN = 10
DEFAULT_SUITE = Path("suites") / "quickstart.toml"
REPORT_FORMATS = ("md", "latex", "csv", "json", "html")
STDOUT = "-"  # -o -: standard output
WORK_PREFIX = ".tmp-"  # the hidden folders reports with figures are drawn in (write_markdown)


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
        raise ParameterError(
            "--format html needs -o FILE, or -o - for standard output (it is one file with its "
            "images)"
        )


def to_stdout(path: Path | None) -> bool:
    """Whether output named ``path`` goes to standard output: no path, or ``-``."""
    return path is None or str(path) == STDOUT


def write_output(content: str | bytes, path: Path | None) -> Path | None:
    """Write ``content`` to ``path``, or to standard output for no path or ``-``.

    Parameters
    ----------
    content : str or bytes
        What to write (text as UTF-8).
    path : Path, optional
        The file, written whole or not at all (:func:`~fusebench.images.write_bytes`); its
        folder is made.

    Returns
    -------
    Path or None
        The file written; None for standard output.
    """
    if not to_stdout(path):
        assert path is not None
        return write_bytes(path, content.encode() if isinstance(content, str) else content)
    if isinstance(content, str):
        sys.stdout.write(content)
    else:
        sys.stdout.flush()  # the text written before goes first
        sys.stdout.buffer.write(content)
    return None


def write_markdown(
    render: Callable[[Path | None, Path | None], str], path: Path | None, figures: bool = True
) -> Path | None:
    """Write the Markdown ``render(figures_dir, link_base)`` with its figures beside it.

    The figures go to ``<stem>_figures/`` next to the file, and are drawn in a hidden folder
    beside it first (``.tmp-<name>-<pid>-…``); the report is written, then the figure folder
    takes the place of the old one. So a killed process leaves no figure folder without its
    report: at most the hidden folder, which the next report to ``path`` removes.

    Parameters
    ----------
    render : callable
        ``render(figures_dir, link_base)``: the Markdown, drawing its figures into
        ``figures_dir`` and linking them relative to ``link_base`` (both None: no figures).
    path : Path, optional
        The file; standard output for None or ``-``.
    figures : bool
        Draw the figures (never on standard output or a device).

    Returns
    -------
    Path or None
        The file written; None for standard output.
    """
    if not figures or to_stdout(path) or is_stream(path):
        return write_output(render(None, None), path)
    assert path is not None
    folder = path.with_name(path.stem + "_figures")
    prefix = f"{WORK_PREFIX}{path.name}-"
    with writing(path):
        if path.is_dir():  # said before the figures are drawn in vain
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_abandoned(path.parent, prefix)
        work = Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=path.parent))
    try:
        # drawn as <work>/<stem>_figures, linked relative to <work>: the links of the final place
        text = render(work / folder.name, work)
        write_bytes(path, text.encode())
        with writing(folder):
            if folder.is_dir() and not folder.is_symlink():
                os.replace(folder, work / "previous")
            if (work / folder.name).is_dir():
                os.replace(work / folder.name, folder)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return path


def _remove_abandoned(folder: Path, prefix: str) -> None:
    """Remove the hidden folders of :func:`write_markdown` in ``folder`` whose process is gone."""
    for found in folder.iterdir():
        pid = found.name[len(prefix) :].partition("-")[0]
        if found.name.startswith(prefix) and pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(found, ignore_errors=True)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (where that cannot be told: True)."""
    if os.name != "posix":
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process
        return True
    return True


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
