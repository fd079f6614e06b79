"""The ``fusebench`` command: run suites, list plugins, fuse and score image files.

Every error a user can cause (a :class:`~fusebench.FuseBenchError`) ends the command with one line
``fusebench: error: <message>`` on stderr and exit code 2; usage errors exit with 2 as well.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import fusebench

from .api import fuse, score
from .errors import FuseBenchError, InputError, ParameterError, SuiteError
from .images import check_sources, output_image, read_image, write_image
from .registry import ALGORITHMS, DATASETS, DEFAULT_VARIANT, METRICS, Plugin, Registry

DEFAULT_SUITE = Path("suites") / "quickstart.toml"
REGISTRIES = {"algorithms": ALGORITHMS, "metrics": METRICS, "datasets": DATASETS}
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help (0) and on usage errors (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USER_ERROR
    try:
        return args.command(args)
    except FuseBenchError as exc:
        message = " ".join(str(exc).split())  # exactly one line, whatever the message holds
        print(f"fusebench: error: {message}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("fusebench: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``fusebench`` command and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="fusebench",
        description="Benchmark harness for pixel-level image fusion: fusion algorithms, objective "
                    "metrics with and without a reference, generated datasets and reports.",
        epilog="Run 'fusebench COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"fusebench {fusebench.__version__}")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)

    run = _add_command(
        commands, "run", run_command,
        "run a benchmark suite and print its tables",
        "Fuse every sample of the suite's datasets with every algorithm configuration, score every "
        "applicable metric, write results.csv and the fused images to the run directory, and print "
        "per dataset a table (rows metrics, columns algorithms, best per row marked) and the mean "
        "ranks.",
        "examples:\n  fusebench run                      # suites/quickstart.toml, generated data\n"
        "  fusebench run my-suite.toml --output runs/today",
    )
    run.add_argument("suite", nargs="?", type=Path, metavar="SUITE",
                     help=f"suite file (TOML); default: {DEFAULT_SUITE} in the current directory, "
                          "else the one of the fusebench source checkout")
    run.add_argument("--output", "-o", type=Path, metavar="DIR",
                     help="run directory, instead of the suite's [suite] output (default runs/<name>)")
    run.add_argument("--quiet", "-q", action="store_true", help="no progress bar")

    listing = _add_command(
        commands, "list", list_command,
        "list algorithms, metrics and datasets",
        "List the registered plugins (built-in and third-party) with their variants, parameters "
        "and defaults; metrics with direction (which is better), kind (reference or blind) and "
        "range. A plugin is addressed as NAME or NAME:VARIANT.",
    )
    listing.add_argument("kind", nargs="?", choices=sorted(REGISTRIES), metavar="KIND",
                         help="algorithms, metrics or datasets (default: all three)")

    fuse_parser = _add_command(
        commands, "fuse", fuse_command,
        "fuse image files",
        "Fuse two or more co-registered source images (PNG, BMP, JPEG, TIFF; one size and bit depth) "
        "and write the result, clipped and rounded to the sources' bit depth.",
        "example:\n  fusebench fuse visible.png infrared.png -a laplacian --param levels=4 -o fused.png",
    )
    fuse_parser.add_argument("sources", nargs="+", type=Path, metavar="SOURCE",
                             help="source images (at least two)")
    fuse_parser.add_argument("-a", "--algorithm", required=True, metavar="NAME[:VARIANT]",
                             help="fusion algorithm (see 'fusebench list algorithms')")
    _add_param_option(fuse_parser, "algorithm")
    fuse_parser.add_argument("-o", "--output", required=True, type=Path, metavar="OUT",
                             help="output image; the suffix selects the format (.png is lossless)")

    score_parser = _add_command(
        commands, "score", score_command,
        "score a fused image with a metric",
        "Print the value of a metric for a fused image file: reference metrics need --reference, "
        "blind metrics need --sources. All images must share one size and bit depth.",
        "examples:\n  fusebench score ssim --fused fused.png --reference truth.png\n"
        "  fusebench score qabf:liu2012 --fused fused.png --sources a.png b.png",
    )
    score_parser.add_argument("metric", metavar="METRIC[:VARIANT]",
                              help="metric (see 'fusebench list metrics')")
    score_parser.add_argument("--fused", required=True, type=Path, metavar="F", help="fused image")
    score_parser.add_argument("--sources", nargs="+", type=Path, metavar="S",
                              help="source images (blind metrics)")
    score_parser.add_argument("--reference", type=Path, metavar="R",
                              help="ground-truth image (reference metrics)")
    _add_param_option(score_parser, "metric")
    return parser


def _add_command(commands, name: str, handler, summary: str, description: str, epilog: str = ""):
    # the raw formatter keeps the examples' lines; the description is wrapped here instead
    command = commands.add_parser(name, help=summary, description=textwrap.fill(description, 78),
                                  epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    command.set_defaults(command=handler)
    return command


def _add_param_option(parser: argparse.ArgumentParser, kind: str) -> None:
    parser.add_argument("-p", "--param", action="append", default=[], type=_key_value,
                        metavar="KEY=VALUE",
                        help=f"{kind} parameter, repeatable (values are converted to the type of "
                             f"the default; see 'fusebench list')")


def _key_value(text: str) -> tuple[str, str]:
    key, separator, value = text.partition("=")
    if not separator or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), value


def _params(pairs: list[tuple[str, str]]) -> dict[str, str]:
    params: dict[str, str] = {}
    for key, value in pairs:
        if key in params:
            raise ParameterError(f"--param {key} given more than once")
        params[key] = value
    return params


# --- run -----------------------------------------------------------------------------------------

def run_command(args: argparse.Namespace) -> int:
    """``fusebench run``: run a suite, print the tables and where the results are."""
    # pandas and tqdm load only for this command, keeping fuse/score/list quick to start
    from .bench import load_suite, run_suite
    from .reports import build_tables, render_text

    suite = load_suite(args.suite or find_default_suite(), output=args.output)
    results = run_suite(suite, progress=not args.quiet)
    for table in build_tables(results):
        print(render_text(table), end="\n\n")
    scored = set(results["dataset"])
    for dataset in suite.datasets:
        if dataset.label not in scored:
            print(f"{dataset.label}: nothing scored (no metric of the suite applies: reference metrics "
                  f"need a ground truth, blind metrics the sources)", end="\n\n")
    print(f"results: {suite.output / 'results.csv'}")
    print(f"fused images: {suite.output / 'fused'}")
    return 0


def find_default_suite(cwd: Path | None = None) -> Path:
    """``suites/quickstart.toml`` of the current directory, else of the fusebench source checkout."""
    candidates = [(cwd or Path.cwd()) / DEFAULT_SUITE,
                  Path(fusebench.__file__).resolve().parents[1] / DEFAULT_SUITE]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise SuiteError(f"no SUITE given and no {DEFAULT_SUITE} found (looked in "
                     f"{' and '.join(str(c.parent) for c in candidates)}); pass a suite file")


# --- list ----------------------------------------------------------------------------------------

def list_command(args: argparse.Namespace) -> int:
    """``fusebench list``: registered plugins with variants, parameters and metadata."""
    kinds = [args.kind] if args.kind else list(REGISTRIES)
    print("\n\n".join(_listing(kind, REGISTRIES[kind]) for kind in kinds))
    return 0


def _listing(kind: str, registry: Registry) -> str:
    plugins = list(registry)
    names = [_display_name(plugin, registry) for plugin in plugins]
    width = max(map(len, names), default=0) + 2
    lines = [f"{kind} ({len(registry.names())})"]
    for plugin, name in zip(plugins, names):
        lines.append(f"  {name.ljust(width)}{plugin.description}")
        lines.extend(f"  {'':{width}}{detail}" for detail in _details(plugin))
    return "\n".join(lines)


def _display_name(plugin: Plugin, registry: Registry) -> str:
    variants = [p.variant for p in registry if p.name == plugin.name]
    if variants == [DEFAULT_VARIANT]:
        return plugin.name
    is_default = plugin.variant == registry.default_variant(plugin.name)
    return plugin.key + (" (default)" if is_default else "")


def _details(plugin: Plugin) -> list[str]:
    """Lines under a plugin's name: metric or dataset facts, then the parameters."""
    meta = plugin.meta
    details = []
    if plugin.kind == "metric":
        low, high = meta["range"]
        details.append(f"{meta['direction']} is better; {meta['kind']}; range [{low:g}, {high:g}]"
                       + (f"; needs {', '.join(meta['needs'])}" if meta["needs"] else ""))
    if plugin.kind == "dataset":
        details.append("with reference" if meta["has_reference"] else "no reference")
    params = [f"{name}={_cli_value(default)}"
              + (f" {{{'|'.join(map(_cli_value, plugin.choices[name]))}}}" if name in plugin.choices else "")
              for name, default in plugin.params.items()]
    if params:
        details.append("params: " + ", ".join(params))
    return details


def _cli_value(value: Any) -> str:
    """A value as it would be written after --param KEY= (``""`` for an empty one)."""
    if isinstance(value, (tuple, list)):
        return ",".join(map(_cli_value, value)) or '""'
    if isinstance(value, bool):
        return str(value).lower()
    return str(value) or '""'


# --- fuse and score ------------------------------------------------------------------------------

def fuse_command(args: argparse.Namespace) -> int:
    """``fusebench fuse``: fuse image files and write the fused image."""
    sources, data_range = _read_images(args.sources)
    check_sources(sources, names=[str(path) for path in args.sources])
    fused = fuse(sources, args.algorithm, **_params(args.param))
    written = write_image(args.output, output_image(fused, data_range), data_range)
    print(f"wrote {written}")
    return 0


def score_command(args: argparse.Namespace) -> int:
    """``fusebench score``: print a metric's value for a fused image file."""
    source_paths = args.sources or []
    images, data_range = _read_images([args.fused, *source_paths, *filter(None, [args.reference])])
    fused = images[0]
    sources = images[1:1 + len(source_paths)] or None
    if sources is not None:
        check_sources(sources, names=[str(path) for path in source_paths])
    reference = images[-1] if args.reference else None
    print(score(args.metric, fused, sources=sources, reference=reference, data_range=data_range,
                **_params(args.param)))
    return 0


def _read_images(paths: Sequence[Path]) -> tuple[list[np.ndarray], float]:
    """Read image files that must share one data range (bit depth)."""
    images, ranges = zip(*(read_image(path) for path in paths))
    if len(set(ranges)) > 1:
        listing = ", ".join(f"{path}: {value:g}" for path, value in zip(paths, ranges))
        raise InputError(f"images differ in data range ({listing}); convert them to one bit depth")
    return list(images), ranges[0]
