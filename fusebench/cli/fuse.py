"""``fusebench fuse``: fuse image files and write the fused image."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..api import fuse
from ..errors import ParameterError
from ..images import check_sources, encode_image, is_stream
from .common import add_command, add_param_option, params, read_images, to_stdout, write_output


def add_parser(commands) -> None:
    """Add the ``fuse`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "fuse",
        run,
        "fuse image files",
        "Fuse two or more co-registered source images (PNG, BMP, JPEG, TIFF; one size and bit "
        "depth) and write the result, clipped and rounded to the sources' bit depth: what "
        "fusebench.fuse(..., output='image') returns and a suite's metrics see (output = "
        '"image"), so scoring the file gives the suite\'s numbers. A file holds an image, so '
        "there is no raw output here.",
        "example:\n"
        "  fusebench fuse visible.png infrared.png -a laplacian --param levels=4 -o fused.png",
    )
    parser.add_argument(
        "sources", nargs="+", type=Path, metavar="SOURCE", help="source images (at least two)"
    )
    parser.add_argument(
        "-a",
        "--algorithm",
        required=True,
        metavar="NAME[:VARIANT]",
        help="fusion algorithm (see 'fusebench list algorithms')",
    )
    add_param_option(parser, "algorithm")
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        type=Path,
        metavar="OUT",
        help="output image; the suffix selects the format (.png is lossless); - for standard "
        "output (PNG, or TIFF for float sources)",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench fuse``: fuse image files and write the fused image."""
    sources, data_range = read_images(args.sources)
    check_sources(sources, names=[str(path) for path in args.sources])
    given = params(args.param)
    for key in ("output", "data_range"):  # fuse's own options, not the algorithm's
        if key in given:
            raise ParameterError(
                f"--param {key}: not an algorithm parameter; fusebench fuse writes the image "
                "clipped and rounded to the sources' bit depth"
            )
    fused = fuse(sources, args.algorithm, output="image", data_range=data_range, **given)
    # a stream has no suffix to say the format: PNG, or TIFF for float images
    stream = to_stdout(args.output) or is_stream(args.output)
    suffix = (".tif" if data_range == 1.0 else ".png") if stream else args.output.suffix
    content = encode_image(fused, data_range, suffix, str(args.output))
    written = write_output(content, args.output)
    if written is not None:
        print(f"wrote {written}")
    return 0
