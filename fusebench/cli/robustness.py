"""``fusebench robustness``: how each metric degrades as the sources are misregistered."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError, ParameterError
from .common import add_command, add_param_option, dataset_params, number, write_output

FIGURE_STEM = "robustness"
TABLE_FILES = {
    "md": "robustness.md",
    "csv": "robustness_summary.csv",
    "json": "robustness.json",
    "latex": "robustness.tex",
}


def add_parser(commands) -> None:
    """Add the ``robustness`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "robustness",
        run,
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
    parser.add_argument(
        "dataset",
        metavar="DATASET",
        help="dataset of registered pairs, NAME[:VARIANT] (see 'fusebench list datasets')",
    )
    parser.add_argument(
        "--root", type=Path, metavar="PATH", help="data folder of the dataset (its root parameter)"
    )
    add_param_option(parser, "dataset")
    parser.add_argument(
        "--samples",
        nargs="+",
        metavar="ID",
        help="sample ids to study (default: every sample; see 'fusebench datasets info')",
    )
    parser.add_argument(
        "--algorithms",
        "-a",
        nargs="+",
        required=True,
        metavar="ALGORITHM",
        help="fusion algorithms NAME[:VARIANT], default parameters",
    )
    parser.add_argument(
        "--metrics",
        "-m",
        nargs="+",
        required=True,
        metavar="METRIC",
        help="metrics NAME[:VARIANT]; reference metrics need a dataset with a reference",
    )
    # an infinite shift or scale change means nothing
    amount = number(float, allow_zero=True)
    parser.add_argument(
        "--shifts",
        nargs="+",
        type=amount,
        default=[0.0, 1.0, 2.0, 3.0, 4.0],
        metavar="PX",
        help="shifts in pixels, in x and in y alike (default 0 1 2 3 4)",
    )
    parser.add_argument(
        "--scales",
        nargs="+",
        type=amount,
        default=[0.0, 1.0, 2.0, 3.0],
        metavar="PERCENT",
        help="scale changes in percent (default 0 1 2 3)",
    )
    parser.add_argument(
        "--output",
        "-o",
        type=Path,
        required=True,
        metavar="OUT_DIR",
        help="folder for robustness.csv, the tables and the figure",
    )
    parser.add_argument(
        "--format",
        "-f",
        default="md",
        metavar="md|csv|json|latex",
        help="format of the tables of means and drops (default md)",
    )
    parser.add_argument(
        "--run-dir",
        type=Path,
        metavar="DIR",
        help="run directory of the study's scores (default OUT_DIR/run)",
    )
    parser.add_argument(
        "--workers",
        "-j",
        type=number(int),
        metavar="N",
        help="worker processes (default: the CPUs available)",
    )
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """``fusebench robustness``: scores as the second source is misregistered, and their mean."""
    from ..bench.suite_config import config_label
    from ..reports.robustness import (
        mean_study,
        misregistration_figure,
        robustness_json,
        robustness_latex,
        robustness_markdown,
    )
    from ..studies.robustness import misregistration_study

    if args.format not in TABLE_FILES:
        raise ParameterError(f"unknown format {args.format!r}; valid: {', '.join(TABLE_FILES)}")
    if args.output.exists() and not args.output.is_dir():
        raise InputError(f"-o {args.output}: exists and is not a directory")
    for option, values in (
        ("--algorithms", args.algorithms),
        ("--metrics", args.metrics),
        ("--shifts", args.shifts),
        ("--scales", args.scales),
        ("--samples", args.samples or []),
    ):
        repeated = [value for index, value in enumerate(values) if value in values[:index]]
        if repeated:  # a repeated level or name would count twice in the means
            raise ParameterError(f"{option}: {repeated[0]} given more than once")
    params = dataset_params(args)
    values = misregistration_study(
        args.dataset,
        args.algorithms,
        args.metrics,
        params=params,
        samples=args.samples or (),
        shifts=args.shifts,
        scales=[scale / 100 for scale in args.scales],
        run_dir=args.run_dir or args.output / "run",
        workers=args.workers,
        progress=not args.quiet,
    )
    mean = mean_study(values)

    label = config_label(args.dataset, params)
    margins = values.attrs["margins"]
    plural = "" if len(margins) == 1 else "s"
    values_path = write_output(
        values.to_csv(index=False, na_rep="nan"), args.output / "robustness.csv"
    )
    figures = misregistration_figure(
        mean, args.output / FIGURE_STEM, title=f"{label}: mean over {len(margins)} sample{plural}"
    )
    described = {
        "dataset": label,
        "samples": list(margins),
        "margins": list(margins.values()),
        "directions": values.attrs["directions"],
    }
    if args.format == "md":
        text = robustness_markdown(mean, **described, figure=figures[0].name)
    elif args.format == "csv":
        text = mean.to_csv(index=False, na_rep="nan")
    else:
        text = {"json": robustness_json, "latex": robustness_latex}[args.format](mean, **described)
    tables_path = write_output(text, args.output / TABLE_FILES[args.format])
    print(
        f"wrote {values_path}, {tables_path}, {', '.join(map(str, figures))} "
        f"({values.attrs['tasks_computed']} task(s) computed into {values.attrs['run_dir']})"
    )
    return 0
