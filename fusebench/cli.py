"""The ``fusebench`` command: run suites, list plugins, fuse and score image files.

Every error a user can cause (a :class:`~fusebench.FuseBenchError`) ends the command with one line
``fusebench: error: <message>`` on stderr and exit code 2; usage errors exit with 2 as well.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import textwrap
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import fusebench

from .api import fuse, score
from .color import COLOUR_MODES
from .errors import FuseBenchError, ImageReadError, InputError, ParameterError, SuiteError
from .images import (SUPPORTED_SUFFIXES, check_sources, output_image, read_image, write_bytes,
                     write_image)
from .registry import ALGORITHMS, DATASETS, DEFAULT_VARIANT, DIRECTION_PHRASES, METRICS, Plugin, Registry

DEFAULT_SUITE = Path("suites") / "quickstart.toml"
REGISTRIES = {"algorithms": ALGORITHMS, "metrics": METRICS, "datasets": DATASETS}
EXIT_TASKS_FAILED = 1
EXIT_USER_ERROR = 2
FAILURES_SHOWN = 10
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
        "run a benchmark suite (resumable) and print its tables",
        "Fuse every sample of the suite's datasets with every algorithm configuration, score every "
        "applicable metric and print per dataset a table (rows metrics, columns algorithms, best "
        "per row marked) and the mean ranks. Results go to an SQLite store in the run directory "
        "as they arrive; running the same suite into the same directory again computes only what "
        "is missing (after a crash or kill, or for a changed parameter, metric, input file or "
        "fusebench version). A task that fails or runs past the timeout is recorded as failed "
        "and the run goes on. Exit code: 0 all scored, 1 some task failed, 2 bad usage or "
        "input, 130 interrupted.",
        "examples:\n  fusebench run                      # suites/quickstart.toml, generated data\n"
        "  fusebench run my-suite.toml --run-dir runs/today --workers 2\n"
        "  fusebench run suites/thesis-night-vision.toml --root ~/data/TNO\n"
        "  fusebench run my-suite.toml --scheduler dask --address tcp://10.0.0.5:8786",
    )
    run.add_argument("suite", nargs="?", type=Path, metavar="SUITE",
                     help=f"suite file (TOML); default: {DEFAULT_SUITE} in the current directory, "
                          "else the one of the fusebench source checkout")
    run.add_argument("--run-dir", "-o", type=Path, metavar="DIR",
                     help="run directory, instead of the suite's run_dir (default runs/<name>)")
    run.add_argument("--workers", "-j", type=_positive_int, metavar="N",
                     help="worker processes (default: the number of CPUs)")
    # the values are checked where they are defined (bench.schedulers, bench.export), which
    # imports pandas: not worth it for 'fusebench fuse'
    run.add_argument("--scheduler", default="local", metavar="local|dask-local|dask",
                     help="local process pool (default), a new dask LocalCluster (dask-local), or "
                          "a running dask cluster (dask, with --address)")
    run.add_argument("--address", metavar="ADDR",
                     help="dask scheduler address, e.g. tcp://HOST:8786")
    run.add_argument("--root", type=Path, metavar="PATH",
                     help="data folder for every dataset of the suite that reads one (its root)")
    run.add_argument("--timeout", type=_positive_float, metavar="SECONDS",
                     help="seconds one task (one sample, one algorithm, its scores) may take; "
                          "default: the suite's timeout (900)")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="no progress output (for CI logs); the tables are still printed")

    validate = _add_command(
        commands, "validate", validate_command,
        "check a suite file without running it",
        "Read a suite and report every problem at once (unknown names, bad parameters, missing "
        "data folders), each with the line it comes from. Exit code 0 when the suite is valid, "
        "2 otherwise.",
    )
    validate.add_argument("suite", type=Path, metavar="SUITE", help="suite file (TOML)")
    validate.add_argument("--root", type=Path, metavar="PATH",
                          help="data folder, as for 'fusebench run --root'")

    evaluate = _add_command(
        commands, "evaluate", evaluate_command,
        "score ready-made fused images (published results, your network's outputs) without a suite",
        "Score result images that fusebench did not make against a dataset's samples: each "
        "--results pattern names a file per sample ({id}: the sample id; {method}: the column "
        "label, or LABEL=PATTERN for one method; {root}: the dataset's root; extensions may be "
        "globs). Files are read where they are and their scores kept in a run directory keyed by "
        "the files' content, so running the command again computes only new or re-saved files. "
        "Prints the tables and writes a report with -o. Missing, stray and ambiguous files are "
        "listed; a file that does not decode or has another size fails its scores and the rest "
        "goes on. Exit codes as for 'fusebench run'.",
        "examples:\n  fusebench evaluate vifb --root VIFB \\\n"
        "      --results '{root}/output/fused_images/{id}_{method}.jpg' \\\n"
        "      -m qabf:hong2007 mi_qu --colour per-channel -f html -o vifb.html\n"
        "  fusebench evaluate folder -p 'sources=ir/*.png,vis/*.png' --root pairs \\\n"
        "      --results MyNet='out/{id}.png' -m qabf piella_q",
    )
    evaluate.add_argument("dataset", metavar="DATASET[:VARIANT]",
                          help="dataset whose samples the results belong to (see 'fusebench list "
                               "datasets')")
    evaluate.add_argument("--root", type=Path, metavar="PATH",
                          help="the dataset's folder (its root parameter)")
    _add_param_option(evaluate, "dataset")
    evaluate.add_argument("--results", "-r", action="append", required=True, type=_results_option,
                          metavar="[LABEL=]PATTERN",
                          help="result files, repeatable: a pattern with {id} and {method}, or "
                               "LABEL=PATTERN for one method's files")
    evaluate.add_argument("--metrics", "-m", nargs="+", required=True, metavar="METRIC",
                          help="metrics, NAME[:VARIANT] (see 'fusebench list metrics')")
    evaluate.add_argument("--colour", default="luminance", metavar="luminance|per-channel",
                          help="score colour images on their luminance (default) or per RGB "
                               "channel, averaged (VIFB's and MEFB's MATLAB code)")
    evaluate.add_argument("--run-dir", type=Path, metavar="DIR",
                          help="run directory (default runs/evaluate-<dataset>)")
    evaluate.add_argument("--format", "-f", default=None, metavar="md|latex|csv|json|html",
                          help="also write a report in this format (default md with -o)")
    evaluate.add_argument("--output", "-o", type=Path, metavar="FILE",
                          help="report file (see 'fusebench report')")
    evaluate.add_argument("--workers", "-j", type=_positive_int, metavar="N",
                          help="worker processes (default: the number of CPUs)")
    evaluate.add_argument("--quiet", "-q", action="store_true", help="no progress output")

    export = _add_command(
        commands, "export", export_command,
        "export a run's results as CSV, JSON or Parquet",
        "Write the latest run's results in a run directory: one row per score with dataset, "
        "sample, algorithm, params, metric, variant, value, status (ok, failed, pending), error "
        "and seconds.",
        "example:\n  fusebench export runs/quickstart --format parquet -o quickstart.parquet",
    )
    export.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")
    export.add_argument("--format", "-f", default="csv", metavar="csv|json|parquet",
                        help="file format (default csv; parquet needs pyarrow)")
    export.add_argument("--output", "-o", type=Path, metavar="FILE", required=True,
                        help="file to write")

    report = _add_command(
        commands, "report", report_command,
        "write a report of a run: tables, rankings, significance, figures",
        "Report the latest run of a run directory (finished or partial): per dataset and per "
        "sample the thesis' table (rows metrics, columns algorithms, best per row in bold by the "
        "metric's direction), mean ± std, ranks and win counts, the Friedman test with the Nemenyi "
        "critical difference, each metric's spread across algorithms and the agreement between "
        "metrics (Kendall's tau); with figures (bar charts, critical-difference diagram, agreement "
        "heat map, fused-image grids) in Markdown files and HTML. Failed or missing scores show "
        "as such, never as 0.",
        "examples:\n  fusebench report runs/quickstart                      # Markdown on stdout\n"
        "  fusebench report runs/quickstart -o report.md        # + report_figures/ (PNG, PDF)\n"
        "  fusebench report runs/quickstart --format html -o report.html   # one self-contained file\n"
        "  fusebench report runs/quickstart --format latex -o tables.tex   # booktabs tables",
    )
    report.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")
    report.add_argument("--format", "-f", default="md", metavar="md|latex|csv|json|html",
                        help="md (default), latex (booktabs), csv (summary rows), json (everything, "
                             "full precision) or html (self-contained; needs -o)")
    report.add_argument("--output", "-o", type=Path, metavar="PATH",
                        help="file to write (default: standard output, except for html)")
    report.add_argument("--digits", default="4", metavar="N|full",
                        help="significant digits in md, latex and html tables (default 4), or "
                             "'full' for every digit")
    report.add_argument("--no-figures", action="store_true",
                        help="Markdown: do not write figures next to the output file")
    report.add_argument("--surfaces", action="store_true",
                        help="add 3-D surface views of the images of toy samples (at most 64 pixels "
                             "a side), as the thesis' fig. 3.3")

    subjective = _add_command(
        commands, "subjective", subjective_command,
        "validate metrics against subjective scores (table B.1, fitted curves, scatter plots)",
        "Score every image of a dataset with subjective scores (live, subjective_csv, or the "
        "synthetic graded_distortions) with reference metrics, fit each metric to the scores with "
        "the 5-parameter logistic (falling back to 4-parameter, then linear) and report the "
        "thesis' table B.1: CORR (PLCC after fitting), SROCC, KROCC, RMSE and the outlier ratio "
        "per metric, with bootstrap 95 % intervals, the fitted curves and scatter plots. The "
        "metric values go to a run directory (default runs/subjective-DATASET), so a second "
        "validation computes only what is missing. Exit code: 0 all scored, 1 some score failed "
        "(its image is left out, noted), 2 bad usage or input, 130 interrupted.",
        "examples:\n  fusebench subjective graded_distortions --metrics rmse ssim pref fssim\n"
        "  fusebench subjective live --root ~/data/databaserelease2 --param subset=gblur \\\n"
        "      --metrics ssim pref fssim -o table-b1.md        # + table-b1_figures/\n"
        "  fusebench subjective subjective_csv --root ~/data/mine --metrics ssim --format html "
        "-o mine.html",
    )
    subjective.add_argument("dataset", metavar="DATASET",
                            help="dataset with subjective scores (meta['score']), NAME[:VARIANT]")
    subjective.add_argument("--metrics", "-m", nargs="+", required=True, metavar="METRIC",
                            help="reference metrics NAME[:VARIANT] (see 'fusebench list metrics')")
    subjective.add_argument("--root", type=Path, metavar="PATH",
                            help="data folder of the dataset (its root parameter)")
    _add_param_option(subjective, "dataset")
    subjective.add_argument("--run-dir", type=Path, metavar="DIR",
                            help="run directory (default runs/subjective-DATASET)")
    subjective.add_argument("--workers", "-j", type=_positive_int, metavar="N",
                            help="worker processes (default: the number of CPUs)")
    subjective.add_argument("--format", "-f", default="md", metavar="md|latex|csv|json|html",
                            help="md (default), latex (booktabs), csv (one row per metric and "
                                 "criterion), json (everything, with the paired data) or html "
                                 "(self-contained; needs -o)")
    subjective.add_argument("--output", "-o", type=Path, metavar="PATH",
                            help="file to write (default: standard output, except for html); "
                                 "Markdown writes its scatter plots to <stem>_figures/")
    subjective.add_argument("--seed", type=_non_negative_int, default=0, metavar="N",
                            help="seed of the bootstrap (default 0)")
    subjective.add_argument("--bootstrap", type=_non_negative_int, default=1000, metavar="N",
                            help="bootstrap resamples per metric (default 1000; 0: no intervals)")
    subjective.add_argument("--quiet", "-q", action="store_true", help="no progress output")

    register_parser = _add_command(
        commands, "register", register_command,
        "register visible (EO) frames to infrared (IR) frames",
        "Register a sequence of EO frames to a synchronised sequence of IR frames of a moving "
        "person (thesis ch. 2): the head-tops found in the frame differences give a least-squares "
        "estimate of the EO -> IR transform x_IR = scale*x_EO + dx, y_IR = scale*y_EO + dy, which "
        "is refined by maximising the mutual information. Frames are paired by position: by "
        "default every supported image file (PNG, BMP, JPEG, TIFF) of each folder, sorted by "
        "name; both folders must hold equally many, of one bit depth (colour frames are "
        "registered in grey, the mean of the channels). Prints the transform, the least-squares "
        "estimate before refinement, the MI and the spread (median, IQR) of the per-frame-pair "
        "estimates. With -o, writes OUT_DIR/warped/ (the EO frames warped into the IR geometry, "
        "same names as PNG; pixels outside the EO view are 0), OUT_DIR/transform.json and "
        "OUT_DIR/registration.png/.pdf (per-frame estimates and head-top trajectories).",
        "examples:\n  fusebench register frames/ir frames/eo -o registered\n"
        "  fusebench register seq --pattern-ir 'ir_*.png' --pattern-eo 'vis_*.png'\n"
        "  fusebench register ir eo --initial 1.1,4,-3 --rotation   # scene without a person",
    )
    register_parser.add_argument("ir_dir", type=Path, metavar="IR_DIR", help="folder of IR frames")
    register_parser.add_argument("eo_dir", type=Path, metavar="EO_DIR",
                                 help="folder of visible (EO) frames")
    register_parser.add_argument("--pattern-ir", metavar="GLOB",
                                 help="IR frame files, a glob within IR_DIR (default: every "
                                      "supported image file)")
    register_parser.add_argument("--pattern-eo", metavar="GLOB",
                                 help="EO frame files, a glob within EO_DIR (default: every "
                                      "supported image file)")
    register_parser.add_argument("--initial", type=_transform_triple, metavar="K,DX,DY",
                                 help="start the refinement from this transform instead of the "
                                      "head-top least squares (MI over whole frames)")
    register_parser.add_argument("--no-refine", action="store_true",
                                 help="keep the least-squares (or --initial) estimate")
    register_parser.add_argument("--rotation", action="store_true",
                                 help="also estimate a rotation in the refinement")
    register_parser.add_argument("--truth", type=_transform_triple, metavar="K,DX,DY",
                                 help="the known transform (generated or deliberately "
                                      "misregistered frames): print and record the errors of "
                                      "the estimate and of the least squares")
    register_parser.add_argument("--output", "-o", type=Path, metavar="OUT_DIR",
                                 help="write warped/, transform.json and registration.png/.pdf here")

    robustness = _add_command(
        commands, "robustness", robustness_command,
        "how each metric degrades as the sources are misregistered (metric vs misregistration)",
        "Misregister the second source of every sample of a dataset by known amounts: a shift of "
        "t px in x and in y (each of --shifts) combined with a magnification by 1 + s about the "
        "image centre (each of --scales, in percent); bilinear, borders filled with the nearest "
        "pixel. The misregistered sources are fused with each algorithm and the fused image is "
        "scored against what is known to be right: blind metrics against the registered "
        "sources, reference metrics against the sample's reference. A margin of the largest "
        "displacement plus one pixel is cropped from every side of the fused image, the sources "
        "and the reference before scoring, so filled borders do not count. Conventions: the "
        "docstring of fusebench.studies.robustness. The study runs through the bench runner into "
        "OUT_DIR/run (or --run-dir): run again, it computes only what is missing, and -j sets the "
        "workers. Writes OUT_DIR/robustness.csv (every value, "
        "full precision: dataset, sample, shift, scale as a fraction, algorithm, metric, value); "
        "the mean over samples, per metric rows misregistration and columns algorithms, with "
        "the relative drop from registered ((value at the largest shift or scale change - value "
        "registered) / |value registered|) as OUT_DIR/robustness.md (-f latex: .tex, json: "
        ".json, csv: robustness_summary.csv); and OUT_DIR/robustness.png/.pdf, metric against "
        "misregistration (mean over samples).",
        "examples:\n  fusebench robustness multifocus -p size=128 -a average laplacian "
        "-m ssim qabf -o robustness\n"
        "  fusebench robustness bars --shifts 0 0.5 1 2 --scales 0 -a average dwt -m ssim -o bars\n"
        "  fusebench robustness vifb --root ~/data/VIFB/input -a laplacian dwt -m qabf mi_qu \\\n"
        "      -f latex -o vifb-robustness",
    )
    robustness.add_argument("dataset", metavar="DATASET",
                            help="dataset of registered pairs, NAME[:VARIANT] (see 'fusebench list "
                                 "datasets')")
    robustness.add_argument("--root", type=Path, metavar="PATH",
                            help="data folder of the dataset (its root parameter)")
    _add_param_option(robustness, "dataset")
    robustness.add_argument("--samples", nargs="+", metavar="ID",
                            help="sample ids to study (default: every sample; see 'fusebench "
                                 "datasets info')")
    robustness.add_argument("--algorithms", "-a", nargs="+", required=True, metavar="ALGORITHM",
                            help="fusion algorithms NAME[:VARIANT], default parameters")
    robustness.add_argument("--metrics", "-m", nargs="+", required=True, metavar="METRIC",
                            help="metrics NAME[:VARIANT]; reference metrics need a dataset with "
                                 "a reference")
    robustness.add_argument("--shifts", nargs="+", type=_non_negative_float,
                            default=[0.0, 1.0, 2.0, 3.0, 4.0], metavar="PX",
                            help="shifts in pixels, in x and in y alike (default 0 1 2 3 4)")
    robustness.add_argument("--scales", nargs="+", type=_non_negative_float,
                            default=[0.0, 1.0, 2.0, 3.0], metavar="PERCENT",
                            help="scale changes in percent (default 0 1 2 3)")
    robustness.add_argument("--output", "-o", type=Path, required=True, metavar="OUT_DIR",
                            help="folder for robustness.csv, the tables and the figure")
    robustness.add_argument("--format", "-f", default="md", metavar="md|csv|json|latex",
                            help="format of the tables of means and drops (default md)")
    robustness.add_argument("--run-dir", type=Path, metavar="DIR",
                            help="run directory of the study's scores (default OUT_DIR/run)")
    robustness.add_argument("--workers", "-j", type=_positive_int, metavar="N",
                            help="worker processes (default: the CPUs available)")
    robustness.add_argument("--quiet", "-q", action="store_true", help="no progress output")

    datasets = commands.add_parser(
        "datasets", help="inspect datasets on disk",
        description="Inspect a dataset before running a suite on it.")
    datasets_commands = datasets.add_subparsers(title="commands", metavar="COMMAND", required=True)
    datasets_info = _add_command(
        datasets_commands, "info", datasets_info_command,
        "counts, sizes, modalities and problems of a dataset",
        "Load a dataset (generated, or read from its root folder) and print its number of samples, "
        "source roles, colour and grey counts, image sizes, data ranges and references, or every "
        "problem the loader found (missing partners, unreadable files, size mismatches).",
        "examples:\n  fusebench datasets info tno --root ~/data/TNO\n"
        "  fusebench datasets info folder --root data -p sources=ir/*.png,vi/*.png",
    )
    datasets_info.add_argument("name", metavar="NAME", help="dataset (see 'fusebench list datasets')")
    datasets_info.add_argument("--root", type=Path, metavar="PATH",
                               help="data folder, for datasets that read one")
    _add_param_option(datasets_info, "dataset")

    info = _add_command(
        commands, "info", info_command,
        "show how a run directory's runs were made",
        "Print each run's times, status, suite hash, fusebench and dependency versions, platform, "
        "scheduler, task counts and timings, and the failed scores of the latest run.",
    )
    info.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")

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
    score_parser.add_argument(
        "--colour", choices=COLOUR_MODES, default="luminance",
        help="how colour images are scored: 'luminance' (default) scores their BT.601 luminance; "
             "'per-channel' does as the VIFB/MEFB MATLAB code: a colour fused image is scored per "
             "channel and the three scores averaged, colour sources of a grey one are reduced with "
             "MATLAB's rgb2gray, and files are read with all their channels")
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
    """``fusebench run``: run a suite, print the tables, the failures and where the results are."""
    # pandas and tqdm load only for these commands, keeping fuse/score/list quick to start
    from .bench import load_suite, run_suite

    suite = load_suite(args.suite or find_default_suite(), run_dir=args.run_dir, root=args.root)
    summary = run_suite(suite, workers=args.workers, scheduler=args.scheduler,
                        address=args.address, timeout=args.timeout, progress=not args.quiet)
    return _print_run(suite, summary)


def _print_run(suite, summary) -> int:
    """The tables, the result-file problems and failures of a finished run; the exit code."""
    from .reports import build_tables, render_text

    scored = summary.results[summary.results["status"] == "ok"]
    for table in build_tables(scored, summary.colour_notes):
        print(render_text(table), end="\n\n")
    for dataset in suite.datasets:
        if dataset.label not in set(summary.results["dataset"]):
            print(f"{dataset.label}: nothing scored (no metric of the suite applies: reference metrics "
                  f"need a ground truth, blind metrics the sources)", end="\n\n")
    reused = summary.tasks_total - summary.tasks_computed
    print(f"{summary.tasks_computed} task(s) computed, {reused} already in the run directory, "
          f"{summary.seconds:.1f} s")
    print(f"results: {summary.run_dir / 'results.csv'} (store: {summary.run_dir / 'results.sqlite'})")
    if summary.problems:
        print(f"\n{len(summary.problems)} problem(s) with result files:", file=sys.stderr)
        for problem in summary.problems:
            print(f"  {problem}", file=sys.stderr)
    failures = summary.failures
    if failures.empty:
        return 0
    print(f"\n{len(failures)} score(s) failed:", file=sys.stderr)
    for row in failures.head(FAILURES_SHOWN).itertuples():
        print(f"  {row.dataset} {row.sample} {row.algorithm} {row.metric}:{row.variant}: {row.error}",
              file=sys.stderr)
    if len(failures) > FAILURES_SHOWN:
        print(f"  … and {len(failures) - FAILURES_SHOWN} more ('fusebench info {summary.run_dir}')",
              file=sys.stderr)
    return EXIT_TASKS_FAILED


def validate_command(args: argparse.Namespace) -> int:
    """``fusebench validate``: every problem of a suite, one per line."""
    from .bench.suite import SuiteValidationError, load_suite

    try:
        suite = load_suite(args.suite, root=args.root)
        problems = []
    except SuiteValidationError as exc:
        suite, problems = None, exc.problems
    for problem in problems:
        where = f"{args.suite}:{problem.line}" if problem.line else str(args.suite)
        print(f"{where}: {problem.message}", file=sys.stderr)
    if problems:
        print(f"{args.suite}: {len(problems)} problem(s)", file=sys.stderr)
        return EXIT_USER_ERROR
    print(f"{args.suite}: valid")
    if suite.results:
        _print_results_found(suite)
    return 0


def _print_results_found(suite) -> None:
    """What each ``[[results]]`` pattern finds: methods, their coverage, and the problems."""
    from .bench.plan import build_plan

    plan = build_plan(suite)
    for found in plan.results:
        print(f"{found['where']} → {found['path']} (datasets {', '.join(found['datasets'])}):")
        coverage = found["coverage"]
        for label, (count, total) in coverage.items():
            print(f"  {label}: {count} of {total} samples")
        if not coverage:
            print("  no result file found")
    for problem in plan.problems:
        print(f"  problem: {problem}")


def export_command(args: argparse.Namespace) -> int:
    """``fusebench export``: the latest run's results to a file."""
    from .bench import export_results

    print(f"wrote {export_results(args.run_dir, args.format, args.output)}")
    return 0


REPORT_FORMATS = ("md", "latex", "csv", "json", "html")


def report_command(args: argparse.Namespace) -> int:
    """``fusebench report``: a run's report in one format."""
    _check_report_format(args.format, args.output)
    digits = None if args.digits == "full" else _positive_int_option("--digits", args.digits)
    _write_report(args.run_dir, args.format, args.output, digits, figures=not args.no_figures,
                  surfaces=args.surfaces)
    return 0


def _check_report_format(format: str, output: Path | None) -> None:
    if format not in REPORT_FORMATS:
        raise ParameterError(f"unknown report format {format!r}; valid: {', '.join(REPORT_FORMATS)}")
    if format == "html" and output is None:
        raise ParameterError("--format html needs -o FILE (it writes one file with its images)")


def _write_report(run_dir: Path, format: str, output: Path | None, digits: int | None,
                  figures: bool = True, surfaces: bool = False) -> None:
    """A run's report in one format, to ``output`` or standard output (not html)."""
    from .reports import build_report, render_csv, render_html, render_json, render_latex, render_markdown

    report = build_report(run_dir, surfaces=surfaces)
    if format == "html":
        print(f"wrote {render_html(report, output, digits=digits)}")
        return
    if format == "md":
        folder = output.with_name(output.stem + "_figures") if output is not None and figures else None
        text = render_markdown(report, digits, figures_dir=folder,
                               link_base=output.parent if output else None)
    else:
        text = {"latex": lambda: render_latex(report, digits), "csv": lambda: render_csv(report),
                "json": lambda: render_json(report)}[format]()
    if output is None:
        sys.stdout.write(text)
    else:
        print(f"wrote {write_bytes(output, text.encode())}")


# --- evaluate ------------------------------------------------------------------------------------

def evaluate_command(args: argparse.Namespace) -> int:
    """``fusebench evaluate``: a one-dataset suite of result patterns, run, printed, reported."""
    from .bench import parse_suite, run_suite

    format = args.format or ("md" if args.output is not None else None)
    if format is not None:
        _check_report_format(format, args.output)
    name = "evaluate-" + _plain_name(args.dataset)
    dataset = {"name": args.dataset, **_params(args.param)}
    results = [{"pattern": pattern} if label is None else {"label": label, "pattern": pattern}
               for label, pattern in args.results]
    document = {"suite": {"name": name, "colour": args.colour, "metrics": args.metrics},
                "datasets": [dataset], "results": results}
    suite = parse_suite(document, source="fusebench evaluate", default_name=name,
                        run_dir=args.run_dir or Path("runs", name), root=args.root)
    summary = run_suite(suite, workers=args.workers, progress=not args.quiet)
    code = _print_run(suite, summary)
    if format is not None:
        _write_report(summary.run_dir, format, args.output, digits=4)
    return code


def _results_option(text: str) -> tuple[str | None, str]:
    """``LABEL=PATTERN`` or ``PATTERN``: a label is a plain name before the first '='."""
    label, separator, pattern = text.partition("=")
    if separator and label and not any(char in label for char in "/{}*?[\\"):
        return label, pattern
    return None, text


def _plain_name(text: str) -> str:
    """``text`` with every character outside letters, digits, '.', '_' and '-' made '-'."""
    return re.sub(r"[^A-Za-z0-9._-]", "-", text)


def subjective_command(args: argparse.Namespace) -> int:
    """``fusebench subjective``: metrics against a dataset's subjective scores, in one format."""
    from .reports.validation import (validation_csv, validation_html, validation_json,
                                     validation_latex, validation_markdown)
    from .studies.subjective import subjective_study

    if args.format not in REPORT_FORMATS:
        raise ParameterError(f"unknown report format {args.format!r}; valid: {', '.join(REPORT_FORMATS)}")
    if args.format == "html" and args.output is None:
        raise ParameterError("--format html needs -o FILE (it writes one file with its images)")
    validation = subjective_study(args.dataset, args.metrics, params=_params(args.param),
                                  root=args.root, run_dir=args.run_dir, workers=args.workers,
                                  seed=args.seed, n_bootstrap=args.bootstrap,
                                  progress=not args.quiet)
    if args.format == "html":
        print(f"wrote {validation_html(validation, args.output)}")
    else:
        if args.format == "md":
            figures = None if args.output is None else args.output.with_name(args.output.stem + "_figures")
            text = validation_markdown(validation, figures_dir=figures,
                                       link_base=args.output.parent if args.output else None)
        else:
            text = {"latex": validation_latex, "csv": validation_csv,
                    "json": validation_json}[args.format](validation)
        if args.output is None:
            sys.stdout.write(text)
        else:
            print(f"wrote {write_bytes(args.output, text.encode())}")
    failures = validation.summary.failures
    if failures.empty:
        return 0
    print(f"{len(failures)} score(s) failed and are left out of the evaluation "
          f"('fusebench info {validation.run_dir}')", file=sys.stderr)
    return EXIT_TASKS_FAILED


def _positive_int_option(option: str, text: str) -> int:
    try:
        return _positive_int(text)
    except argparse.ArgumentTypeError as exc:
        raise ParameterError(f"{option}: {exc}") from None


def datasets_info_command(args: argparse.Namespace) -> int:
    """``fusebench datasets info``: what a dataset holds, or what is wrong with it."""
    from .datasets.info import dataset_info

    print(dataset_info(args.name, **_dataset_params(args)))
    return 0


REGISTER_FIGURE = "registration"


def register_command(args: argparse.Namespace) -> int:
    """``fusebench register``: register EO frames to IR frames, print and write the result."""
    from .applications.registration import register

    ir_paths = _frame_files(args.ir_dir, args.pattern_ir, "IR")
    eo_paths = _frame_files(args.eo_dir, args.pattern_eo, "EO")
    if len(ir_paths) != len(eo_paths):
        raise InputError(f"{len(ir_paths)} IR frame(s) in {args.ir_dir} but {len(eo_paths)} EO "
                         f"frame(s) in {args.eo_dir}; the frames are paired by sorted name, so "
                         f"the counts must match")
    if len(ir_paths) < 2:
        raise InputError(f"registration needs at least 2 frame pairs, found {len(ir_paths)}")
    ir_frames, eo_frames, data_range = _read_frames(ir_paths, eo_paths)
    warped_names = [path.stem + ".png" for path in eo_paths]
    if args.output is not None and len(set(warped_names)) < len(warped_names):
        raise InputError(f"EO frames in {args.eo_dir} share a file name stem; their warped PNGs "
                         f"would overwrite each other")
    result = register(ir_frames, eo_frames, refine=not args.no_refine, rotation=args.rotation,
                      data_range=data_range, initial=args.initial)

    print(f"registered {len(ir_paths)} frame pairs (IR {args.ir_dir}, EO {args.eo_dir})")
    print(f"transform (EO -> IR): scale={result.scale:.5f} dx={result.dx:.3f} dy={result.dy:.3f}"
          + (f" rotation={math.degrees(result.rotation):.3f}deg" if args.rotation else ""))
    if args.rotation:
        print("  x_IR = scale*(cos r*x_EO - sin r*y_EO) + dx, y_IR = scale*(sin r*x_EO + "
              "cos r*y_EO) + dy")
    else:
        print("  x_IR = scale*x_EO + dx, y_IR = scale*y_EO + dy")
    start = "start (--initial)" if args.initial is not None else "least squares (head-tops)"
    least = result.least_squares
    print(f"{start}, before refinement: scale={least[0]:.5f} dx={least[1]:.3f} dy={least[2]:.3f}"
          + ("" if not args.no_refine else " (not refined: --no-refine)"))
    print(f"mutual information: {result.mutual_information:.4f} bits")
    errors = None
    if args.truth is not None:
        errors = {name: _transform_errors(transform, args.truth)
                  for name, transform in (("estimate", (result.scale, result.dx, result.dy)),
                                          ("least_squares", least))}
        for name, error in errors.items():
            print(f"error of the {name.replace('_', ' ')} against --truth: scale "
                  f"{error['scale_percent']:+.3f} %, dx {error['dx']:+.3f} px, "
                  f"dy {error['dy']:+.3f} px")
    spread = _estimate_spread(result.per_frame)
    if spread is None:
        print("per-frame estimates: none (no two consecutive frame pairs with head-tops)")
    else:
        print(f"per-frame estimates ({spread['count']} of {len(result.per_frame)} frame pairs): "
              + ", ".join(f"{name} median {values['median']:.4g} IQR {values['iqr']:.4g}"
                          for name, values in spread.items() if name != "count"))
    if args.output is None:
        return 0

    from .reports.figures import registration_figure

    warped_dir = args.output / "warped"
    # warped pixels outside the EO field of view (NaN) are written as 0; float [0, 1] frames are
    # written as 16-bit PNG (values × 65535)
    out_range = 65535.0 if data_range == 1.0 else data_range
    for name, frame in zip(warped_names, result.warped):
        image = np.nan_to_num(frame, nan=0.0) * (out_range / data_range)
        write_image(warped_dir / name, image, out_range)
    record = {
        "transform": "x_IR = scale*(cos(rotation)*x_EO - sin(rotation)*y_EO) + dx, "
                     "y_IR = scale*(sin(rotation)*x_EO + cos(rotation)*y_EO) + dy "
                     "(pixels, x = column, y = row, rotation in radians)",
        "scale": result.scale, "dx": result.dx, "dy": result.dy, "rotation": result.rotation,
        "least_squares": dict(zip(("scale", "dx", "dy"), least)),
        "initial": None if args.initial is None else dict(zip(("scale", "dx", "dy"), args.initial)),
        "refined": not args.no_refine,
        "truth": None if args.truth is None else dict(zip(("scale", "dx", "dy"), args.truth)),
        "errors": errors,
        "mutual_information": result.mutual_information,
        "data_range": data_range,
        "per_frame_spread": spread,
        "frames": [{"ir": str(ir), "eo": str(eo), "warped": str(warped_dir / name)}
                   for ir, eo, name in zip(ir_paths, eo_paths, warped_names)],
        "per_frame": [{"frame": entry["frame"], "ir_head": entry["ir_head"],
                       "eo_head": entry["eo_head"], "residual": entry["residual"],
                       "estimate": entry["estimate"]} for entry in result.per_frame],
    }
    json_path = write_bytes(args.output / "transform.json",
                            (json.dumps(record, indent=2) + "\n").encode())
    figures = registration_figure(result, args.output / REGISTER_FIGURE,
                                  title=f"EO -> IR registration ({len(ir_paths)} frames)")
    print(f"wrote {warped_dir} ({len(warped_names)} frames), {json_path}, "
          + ", ".join(map(str, figures)))
    return 0


def _transform_errors(estimate, truth) -> dict[str, float]:
    """Estimate − truth: the scale in percent of the true scale, the shifts in pixels."""
    return {"scale_percent": 100.0 * (estimate[0] / truth[0] - 1.0),
            "dx": estimate[1] - truth[1], "dy": estimate[2] - truth[2]}


def _transform_triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values) or not values[0] > 0:
        raise argparse.ArgumentTypeError(f"expected K,DX,DY (three numbers, K > 0), got {text!r}")
    return values


def _frame_files(folder: Path, pattern: str | None, modality: str) -> list[Path]:
    """The frame files of a folder, sorted by name: the glob's matches, or every image file."""
    if not folder.is_dir():
        raise InputError(f"{modality} folder {folder}: no such directory")
    if pattern is None:
        files = [path for path in folder.iterdir() if path.suffix.lower() in SUPPORTED_SUFFIXES]
    else:
        files = list(folder.glob(pattern))
    files = sorted((path for path in files if path.is_file()),
                   key=lambda path: path.relative_to(folder).as_posix())
    if not files:
        what = f"matching {pattern!r}" if pattern is not None else "with a supported image suffix"
        raise InputError(f"{modality} folder {folder}: no frame file {what}")
    return files


def _read_frames(ir_paths: Sequence[Path], eo_paths: Sequence[Path]
                 ) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Grey frames of both folders (colour: the channel mean) and their one data range."""
    frames, ranges, problems = [], [], []
    for path in [*ir_paths, *eo_paths]:
        try:
            image, data_range = read_image(path)
        except FuseBenchError as exc:
            problems.append(str(exc))
            continue
        frames.append(image.mean(axis=2) if image.ndim == 3 else image)
        ranges.append(data_range)
    if problems:
        shown = "; ".join(problems[:FAILURES_SHOWN])
        more = f"; … and {len(problems) - FAILURES_SHOWN} more" if len(problems) > FAILURES_SHOWN else ""
        raise ImageReadError(f"{len(problems)} unreadable frame file(s): {shown}{more}")
    if len(set(ranges)) > 1:
        depths = sorted({f"{value:g}" for value in ranges})
        raise InputError(f"frames differ in data range ({', '.join(depths)}); convert them to one "
                         f"bit depth")
    for paths, images in ((ir_paths, frames[:len(ir_paths)]), (eo_paths, frames[len(ir_paths):])):
        for path, image in zip(paths, images):
            if image.shape != images[0].shape:
                raise InputError(f"{path} is {image.shape[1]}x{image.shape[0]} but {paths[0]} is "
                                 f"{images[0].shape[1]}x{images[0].shape[0]}; the frames of one "
                                 f"folder must share a size")
    return frames[:len(ir_paths)], frames[len(ir_paths):], ranges[0]


def _estimate_spread(per_frame: Sequence[dict]) -> dict | None:
    """Median and IQR of the per-frame-pair (scale, dx, dy) estimates, None without any."""
    estimates = np.array([entry["estimate"] for entry in per_frame if entry["estimate"] is not None],
                         dtype=float).reshape(-1, 3)
    if not len(estimates):
        return None
    spread: dict = {"count": int(len(estimates))}
    for name, values in zip(("scale", "dx", "dy"), estimates.T):
        low, median, high = np.percentile(values, [25, 50, 75])
        spread[name] = {"median": float(median), "iqr": float(high - low)}
    return spread


ROBUSTNESS_STEM = "robustness"
ROBUSTNESS_TABLES = {"md": "robustness.md", "csv": "robustness_summary.csv",
                     "json": "robustness.json", "latex": "robustness.tex"}


def robustness_command(args: argparse.Namespace) -> int:
    """``fusebench robustness``: scores as the second source is misregistered, per sample and mean."""
    from .reports.robustness import (mean_study, misregistration_figure, robustness_json,
                                     robustness_latex, robustness_markdown)
    from .studies.robustness import misregistration_study

    if args.format not in ROBUSTNESS_TABLES:
        raise ParameterError(f"unknown format {args.format!r}; valid: {', '.join(ROBUSTNESS_TABLES)}")
    if args.output.exists() and not args.output.is_dir():
        raise InputError(f"-o {args.output}: exists and is not a directory")
    for option, values in (("--algorithms", args.algorithms), ("--metrics", args.metrics),
                           ("--shifts", args.shifts), ("--scales", args.scales),
                           ("--samples", args.samples or [])):
        repeated = [value for index, value in enumerate(values) if value in values[:index]]
        if repeated:  # a repeated level or name would count twice in the means
            raise ParameterError(f"{option}: {repeated[0]} given more than once")
    params = _dataset_params(args)
    values = misregistration_study(
        args.dataset, args.algorithms, args.metrics, params=params, samples=args.samples or (),
        shifts=args.shifts, scales=[scale / 100 for scale in args.scales],
        run_dir=args.run_dir or args.output / "run", workers=args.workers,
        progress=not args.quiet)
    mean = mean_study(values)

    label = args.dataset + (f" ({', '.join(f'{k}={v}' for k, v in params.items())})" if params else "")
    margins = values.attrs["margins"]
    plural = "" if len(margins) == 1 else "s"
    values_path = write_bytes(args.output / "robustness.csv",
                              values.to_csv(index=False, na_rep="nan").encode())
    figures = misregistration_figure(mean, args.output / ROBUSTNESS_STEM,
                                     title=f"{label}: mean over {len(margins)} sample{plural}")
    described = {"dataset": label, "samples": list(margins), "margins": list(margins.values()),
                 "directions": values.attrs["directions"]}
    if args.format == "md":
        text = robustness_markdown(mean, **described, figure=figures[0].name)
    elif args.format == "csv":
        text = mean.to_csv(index=False, na_rep="nan")
    else:
        text = {"json": robustness_json, "latex": robustness_latex}[args.format](mean, **described)
    tables_path = write_bytes(args.output / ROBUSTNESS_TABLES[args.format], text.encode())
    print(f"wrote {values_path}, {tables_path}, {', '.join(map(str, figures))} "
          f"({values.attrs['tasks_computed']} task(s) computed into {values.attrs['run_dir']})")
    return 0


def _dataset_params(args: argparse.Namespace) -> dict[str, str]:
    """The dataset parameters of ``-p`` with ``--root`` added as the root parameter."""
    params = _params(args.param)
    if args.root is not None:
        if "root" in params:
            raise ParameterError("give the root once: --root or --param root=...")
        params["root"] = str(args.root)
    return params


def info_command(args: argparse.Namespace) -> int:
    """``fusebench info``: provenance and outcome of a run directory's runs."""
    from .bench import run_info

    print(run_info(args.run_dir))
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}")
    return value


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
    if plugin.info is not None:
        info = plugin.info
        low, high = info.range
        details.append(f"{DIRECTION_PHRASES[info.direction]}; {info.kind}; range "
                       f"[{low:g}, {high:g}]" + ("; colour as is" if info.colour else ""))
        if info.citation:
            details.append(f"ref: {info.citation}")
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
    # per-channel follows MATLAB, whose imread keeps an RGB file's three channels even when equal
    images, data_range = _read_images([args.fused, *source_paths, *filter(None, [args.reference])],
                                      keep_channels=args.colour == "per-channel")
    fused = images[0]
    sources = images[1:1 + len(source_paths)] or None
    if sources is not None:
        check_sources(sources, names=[str(path) for path in source_paths])
    reference = images[-1] if args.reference else None
    print(score(args.metric, fused, sources=sources, reference=reference, data_range=data_range,
                colour=args.colour, **_params(args.param)))
    return 0


def _read_images(paths: Sequence[Path], keep_channels: bool = False
                 ) -> tuple[list[np.ndarray], float]:
    """Read image files that must share one data range (bit depth); see :func:`read_image`."""
    images, ranges = zip(*(read_image(path, keep_channels=keep_channels) for path in paths))
    if len(set(ranges)) > 1:
        listing = ", ".join(f"{path}: {value:g}" for path, value in zip(paths, ranges))
        raise InputError(f"images differ in data range ({listing}); convert them to one bit depth")
    return list(images), ranges[0]
