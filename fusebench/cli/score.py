"""``fusebench score``: print a metric's value for a fused image file."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..api import score
from ..color import COLOUR_MODES
from ..images import check_sources
from .common import add_command, add_param_option, params, read_images


def add_parser(commands) -> None:
    """Add the ``score`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "score",
        run,
        "score a fused image with a metric",
        "Print the value of a metric for a fused image file: reference metrics need --reference, "
        "blind metrics need --sources. All images must share one size and bit depth.",
        "examples:\n  fusebench score ssim --fused fused.png --reference truth.png\n"
        "  fusebench score qabf:liu2012 --fused fused.png --sources a.png b.png",
    )
    parser.add_argument(
        "metric", metavar="METRIC[:VARIANT]", help="metric (see 'fusebench list metrics')"
    )
    parser.add_argument("--fused", required=True, type=Path, metavar="F", help="fused image")
    parser.add_argument(
        "--sources", nargs="+", type=Path, metavar="S", help="source images (blind metrics)"
    )
    parser.add_argument(
        "--reference", type=Path, metavar="R", help="ground-truth image (reference metrics)"
    )
    parser.add_argument(
        "--colour",
        choices=COLOUR_MODES,
        default="luminance",
        help="how colour images are scored: 'luminance' (default) scores their BT.601 luminance; "
        "'per-channel' does as the VIFB/MEFB MATLAB code: a colour fused image is scored per "
        "channel and the three scores averaged, colour sources of a grey one are reduced with "
        "MATLAB's rgb2gray, and files are read with all their channels",
    )
    add_param_option(parser, "metric")


def run(args: argparse.Namespace) -> int:
    """``fusebench score``: print a metric's value for a fused image file."""
    source_paths = args.sources or []
    # per-channel follows MATLAB, whose imread keeps an RGB file's three channels even when equal
    images, data_range = read_images(
        [args.fused, *source_paths, *filter(None, [args.reference])],
        keep_channels=args.colour == "per-channel",
    )
    fused = images[0]
    sources = images[1 : 1 + len(source_paths)] or None
    if sources is not None:
        check_sources(sources, names=[str(path) for path in source_paths])
    reference = images[-1] if args.reference else None
    print(
        score(
            args.metric,
            fused,
            sources=sources,
            reference=reference,
            data_range=data_range,
            colour=args.colour,
            **params(args.param),
        )
    )
    return 0
