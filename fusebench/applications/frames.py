"""Frame sequences on disk for :func:`fusebench.applications.registration.register`.

Two folders, one per band, paired by position: the frames of each folder sorted by name (a glob
or, by default, every supported image file), read in grey (colour frames: the mean of the
channels), all of one bit depth and, within a folder, of one size.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FuseBenchError, ImageReadError, InputError, first_of
from ..images import SUPPORTED_SUFFIXES, read_image, write_image


@dataclass(frozen=True)
class FramePairs:
    """Synchronised IR and EO frames read from two folders, paired by position."""

    ir_paths: list[Path]
    eo_paths: list[Path]
    ir: list[np.ndarray]
    eo: list[np.ndarray]
    data_range: float


def read_frame_pairs(
    ir_dir: str | Path,
    eo_dir: str | Path,
    *,
    pattern_ir: str | None = None,
    pattern_eo: str | None = None,
) -> FramePairs:
    """Read the IR and EO frame sequences of two folders for registration.

    Parameters
    ----------
    ir_dir, eo_dir : str or Path
        The folders of infrared and visible (EO) frames.
    pattern_ir, pattern_eo : str, optional
        A glob within each folder; by default every file with a supported image suffix.

    Returns
    -------
    FramePairs
        Paths and grey frames of both folders, sorted by name, and their one data range.

    Raises
    ------
    InputError
        A missing folder, no frames, unequal counts, fewer than 2 pairs, frames of different bit
        depths or, within a folder, sizes.
    ImageReadError
        Unreadable frame files (all of them listed in one line).
    """
    ir_paths = _frame_files(Path(ir_dir), pattern_ir, "IR")
    eo_paths = _frame_files(Path(eo_dir), pattern_eo, "EO")
    if len(ir_paths) != len(eo_paths):
        raise InputError(
            f"{len(ir_paths)} IR frame(s) in {ir_dir} but {len(eo_paths)} EO frame(s) in "
            f"{eo_dir}; the frames are paired by sorted name, so the counts must match"
        )
    if len(ir_paths) < 2:
        raise InputError(f"registration needs at least 2 frame pairs, found {len(ir_paths)}")
    frames, data_range = _read_grey(ir_paths + eo_paths)
    ir, eo = frames[: len(ir_paths)], frames[len(ir_paths) :]
    for paths, images in ((ir_paths, ir), (eo_paths, eo)):
        for path, image in zip(paths, images):
            if image.shape != images[0].shape:
                raise InputError(
                    f"{path} is {image.shape[1]}x{image.shape[0]} but {paths[0]} is "
                    f"{images[0].shape[1]}x{images[0].shape[0]}; the frames of one folder "
                    f"must share a size"
                )
    return FramePairs(ir_paths, eo_paths, ir, eo, data_range)


def warped_names(eo_paths: Sequence[Path]) -> list[str]:
    """File names of the warped EO frames: each frame's stem as PNG, checked to be distinct."""
    names = [path.stem + ".png" for path in eo_paths]
    if len(set(names)) < len(names):
        raise InputError(
            f"EO frames in {eo_paths[0].parent} share a file name stem; their warped PNGs "
            "would overwrite each other"
        )
    return names


def write_warped_frames(
    folder: str | Path, names: Sequence[str], warped: Sequence[np.ndarray], data_range: float
) -> Path:
    """Write warped frames as PNGs in ``folder`` (created) and return it.

    Pixels outside the EO field of view (NaN) are written as 0; frames of data range 1 (float
    images) as 16-bit PNGs, values × 65535.
    """
    folder = Path(folder)
    out_range = 65535.0 if data_range == 1.0 else data_range
    for name, frame in zip(names, warped):
        write_image(
            folder / name, np.nan_to_num(frame, nan=0.0) * (out_range / data_range), out_range
        )
    return folder


def _frame_files(folder: Path, pattern: str | None, modality: str) -> list[Path]:
    """The frame files of a folder, sorted by name: the glob's matches, or every image file."""
    if not folder.is_dir():
        raise InputError(f"{modality} folder {folder}: no such directory")
    if pattern is None:
        files = [path for path in folder.iterdir() if path.suffix.lower() in SUPPORTED_SUFFIXES]
    else:
        files = list(folder.glob(pattern))
    files = sorted(
        (path for path in files if path.is_file()),
        key=lambda path: path.relative_to(folder).as_posix(),
    )
    if not files:
        what = f"matching {pattern!r}" if pattern is not None else "with a supported image suffix"
        raise InputError(f"{modality} folder {folder}: no frame file {what}")
    return files


def _read_grey(paths: Sequence[Path]) -> tuple[list[np.ndarray], float]:
    """Grey images of ``paths`` (colour: the channel mean) and their one data range."""
    frames, ranges, problems = [], [], []
    for path in paths:
        try:
            image, data_range = read_image(path)
        except FuseBenchError as exc:
            problems.append(str(exc))
            continue
        frames.append(image.mean(axis=2) if image.ndim == 3 else image)
        ranges.append(data_range)
    if problems:
        listed = first_of(problems, separator="; ")
        raise ImageReadError(f"{len(problems)} unreadable frame file(s): {listed}")
    if len(set(ranges)) > 1:
        depths = sorted({f"{value:g}" for value in ranges})
        raise InputError(
            f"frames differ in data range ({', '.join(depths)}); convert them to one bit depth"
        )
    return frames, ranges[0]
