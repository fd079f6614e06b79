"""``fusebench register``: register visible (EO) frames to infrared (IR) frames (thesis ch. 2)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .common import add_command, write_output

FIGURE_STEM = "registration"


def add_parser(commands) -> None:
    """Add the ``register`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "register",
        run,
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
    parser.add_argument("ir_dir", type=Path, metavar="IR_DIR", help="folder of IR frames")
    parser.add_argument("eo_dir", type=Path, metavar="EO_DIR", help="folder of visible (EO) frames")
    parser.add_argument(
        "--pattern-ir",
        metavar="GLOB",
        help="IR frame files, a glob within IR_DIR (default: every supported image file)",
    )
    parser.add_argument(
        "--pattern-eo",
        metavar="GLOB",
        help="EO frame files, a glob within EO_DIR (default: every supported image file)",
    )
    parser.add_argument(
        "--initial",
        type=_transform_triple,
        metavar="K,DX,DY",
        help="start the refinement from this transform instead of the "
        "head-top least squares (MI over whole frames)",
    )
    parser.add_argument(
        "--no-refine", action="store_true", help="keep the least-squares (or --initial) estimate"
    )
    parser.add_argument(
        "--rotation", action="store_true", help="also estimate a rotation in the refinement"
    )
    parser.add_argument(
        "--truth",
        type=_transform_triple,
        metavar="K,DX,DY",
        help="the known transform (generated or deliberately "
        "misregistered frames): print and record the errors of "
        "the estimate and of the least squares",
    )
    parser.add_argument(
        "--output",
        "-o",
        type=Path,
        metavar="OUT_DIR",
        help="write warped/, transform.json and registration.png/.pdf here",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench register``: register EO frames to IR frames, print and write the result."""
    from ..applications.frames import read_frame_pairs, warped_names, write_warped_frames
    from ..applications.registration import register, registration_record

    pairs = read_frame_pairs(
        args.ir_dir, args.eo_dir, pattern_ir=args.pattern_ir, pattern_eo=args.pattern_eo
    )
    names = [] if args.output is None else warped_names(pairs.eo_paths)
    result = register(
        pairs.ir,
        pairs.eo,
        refine=not args.no_refine,
        rotation=args.rotation,
        data_range=pairs.data_range,
        initial=args.initial,
    )
    warped_dir = None if args.output is None else args.output / "warped"
    frames = (
        []
        if warped_dir is None
        else [
            (ir, eo, warped_dir / name)
            for ir, eo, name in zip(pairs.ir_paths, pairs.eo_paths, names)
        ]
    )
    record = registration_record(
        result,
        frames,
        data_range=pairs.data_range,
        initial=args.initial,
        truth=args.truth,
        refined=not args.no_refine,
    )
    _print_registration(record, args, len(pairs.ir_paths))
    if warped_dir is None:
        return 0

    from ..reports.registration import registration_figure

    write_warped_frames(warped_dir, names, result.warped, pairs.data_range)
    json_path = write_output(json.dumps(record, indent=2) + "\n", args.output / "transform.json")
    figures = registration_figure(
        result,
        args.output / FIGURE_STEM,
        title=f"EO -> IR registration ({len(pairs.ir_paths)} frames)",
    )
    print(f"wrote {warped_dir} ({len(names)} frames), {json_path}, " + ", ".join(map(str, figures)))
    return 0


def _print_registration(record: dict, args: argparse.Namespace, pairs: int) -> None:
    """The transform, its start, the MI, the errors against --truth and the per-frame spread."""
    print(f"registered {pairs} frame pairs (IR {args.ir_dir}, EO {args.eo_dir})")
    print(
        f"transform (EO -> IR): scale={record['scale']:.5f} dx={record['dx']:.3f} "
        f"dy={record['dy']:.3f}"
        + (f" rotation={math.degrees(record['rotation']):.3f}deg" if args.rotation else "")
    )
    if args.rotation:
        print(
            "  x_IR = scale*(cos r*x_EO - sin r*y_EO) + dx, y_IR = scale*(sin r*x_EO + "
            "cos r*y_EO) + dy"
        )
    else:
        print("  x_IR = scale*x_EO + dx, y_IR = scale*y_EO + dy")
    start = "start (--initial)" if args.initial is not None else "least squares (head-tops)"
    least = record["least_squares"]
    print(
        f"{start}, before refinement: scale={least['scale']:.5f} dx={least['dx']:.3f} "
        f"dy={least['dy']:.3f}" + ("" if record["refined"] else " (not refined: --no-refine)")
    )
    print(f"mutual information: {record['mutual_information']:.4f} bits")
    for name, error in (record["errors"] or {}).items():
        print(
            f"error of the {name.replace('_', ' ')} against --truth: scale "
            f"{error['scale_percent']:+.3f} %, dx {error['dx']:+.3f} px, "
            f"dy {error['dy']:+.3f} px"
        )
    spread = record["per_frame_spread"]
    if spread is None:
        print("per-frame estimates: none (no two consecutive frame pairs with head-tops)")
    else:
        print(
            f"per-frame estimates ({spread['count']} of {len(record['per_frame'])} frame pairs): "
            + ", ".join(
                f"{name} median {values['median']:.4g} IQR {values['iqr']:.4g}"
                for name, values in spread.items()
                if name != "count"
            )
        )


def _transform_triple(text: str) -> tuple[float, float, float]:
    """``K,DX,DY``: three finite numbers, K > 0."""
    parts = text.split(",")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values) or not values[0] > 0:
        raise argparse.ArgumentTypeError(f"expected K,DX,DY (three numbers, K > 0), got {text!r}")
    return values
