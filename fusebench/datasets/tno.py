"""``tno``: the TNO Image Fusion Dataset (A. Toet, figshare, 2014), every camera system.

Registered night-time imagery in up to three bands — intensified **visual**, near-infrared
(**nir**) and long-wave infrared (**thermal**) — from five folders of the archive's
``TNO_Image_Fusion_Dataset/`` (the loader's ``root``):

``FEL_images``
    Frame sequences ``<Name>_sequence/visual/<n>v.bmp`` + ``thermal/<n>i.bmp`` (Duine, Nato_camp,
    Tree). Verified on a copy of the FEL folder (74 frames).
``DHV_images``
    Still scenes ``<scene>/VIS_*``, ``NIR_*``, ``IR_*`` and the sequences
    ``Fire_sequence/part_<k>/dhv/`` + ``thermal/`` (or ``rad/``), whose ``dhv`` frames are
    false-colour images (R, G, 0) = (visual, NIR, 0), as the system's README states: R becomes
    the visual band and G the NIR band.
``Athena_images``
    Still scenes ``<scene>/`` or ``<scene>/view_<k>/`` with a visual and a thermal image
    (``VIS_*_r`` / ``IR_*_g``, ``vis`` / ``ir``, ``1_*`` / ``2_*``, ``bunker_r``) beside TNO's
    own red–green colour fusion (``*_rg``, ``*-rg``), which is no source.
``Triclobs_images``
    Still scenes with visual, NIR and thermal images under many spellings (``VIS``, ``Vis01``,
    ``R_Vis``, ``a_VIS-…``; ``NIR``, ``*_II``, ``G_NIR``; ``LWIR``, ``*_IR``, ``B_LWIR``) beside
    daylight photographs and colour references (``photo``, ``daylight_image``, ``*_REF``,
    ``*_ref_with_man``, ``RGB``), which are no sources. Balls, House, Veluwe, Vlasakkers and
    pancake_house have no thermal image.
``tank``
    One scene: ``LWIR.tif`` + ``Vis.tif``.

The layouts of the four systems other than FEL were taken from a public copy of the whole archive
(GitHub ``shubhamsah0101/image-processing``, folder ``TNO_Image_Fusion_Dataset``, whose FEL part
is byte-identical to ours and whose README is TNO's), checked file by file with this loader, and
agree with the file list of a public TNO loader (``TNO`` ``VisionDataset``, "clib"); they were not
checked against the figshare download itself.

Recognising the bands
---------------------
A folder holding frame folders (``visual``, ``thermal``, ``rad``, ``dhv``, any case) is a
sequence: each frame folder gives one band (``dhv`` two), files pair by their frame number (the
last run of digits of the file stem), and the sequence's name is its path below the system folder
with ``_sequence`` dropped (``Duine``, ``Fire/part_1``). Any other folder holding images is a
still scene named by its path (``APC_1/view_2``; ``tank`` has the empty name). In a still scene a
file's band is read from its stem split at ``_`` and ``-`` into tokens (lower case, trailing digits
removed): the first token naming a band (``vis``; ``nir``, ``ii``; ``ir``, ``lwir``, ``rad``)
decides, else the first channel letter of the system's convention (Athena: ``r`` visual, ``g``
thermal, and ``1`` / ``2``; DHV and Triclobs: ``r``, ``g``, ``b`` = visual, NIR, thermal).
Images named as no-source (above) are listed in ``meta["other_files"]``; any other unrecognised
image is a problem. Non-image files (the ``REFRENCES`` PDFs, ``Thumbs.db``, ``colfuse.m``) are
ignored.

Every band is monochrome: a band stored with three channels (``tank``, Triclobs ``Farm``) becomes
its BT.601 luminance, rounded, and the sample lists it in ``meta["grey_from_colour"]``.

Problems — a missing band image or frame, a band matched by two files, an unrecognised image, an
unreadable file, sizes or data ranges that differ within a sample, selections that match nothing —
are collected over the selection and raised together as one
:class:`~fusebench.errors.SampleProblems` (an :class:`~fusebench.errors.InputError`; only the
selected samples are read and checked). In the public copy, Triclobs ``Marne_15`` and
``Movie_24`` have bands of different sizes, and ``Movie_01``'s NIR image differs in size from its
visual and thermal images: leave them out with ``exclude`` (or ``bands``, for ``Movie_01``), or in
a suite skip whatever the loader rejects with ``skip_invalid = true`` (docs/running.md).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ParameterError
from ..images import SUPPORTED_SUFFIXES
from ..registry import register_dataset
from .folder import check_files, show_path
from .open_sets import as_grey
from .problems import Problems
from .sample import Sample

# System name → folder, in the order samples come.
SYSTEMS = {
    "Athena": "Athena_images",
    "DHV": "DHV_images",
    "FEL": "FEL_images",
    "Triclobs": "Triclobs_images",
    "tank": "tank",
}
BANDS = ("visual", "nir", "thermal")

# Bands each system's scenes have, and the Triclobs scenes recorded without a thermal camera.
SYSTEM_BANDS = {
    "Athena": ("visual", "thermal"),
    "DHV": BANDS,
    "FEL": ("visual", "thermal"),
    "Triclobs": BANDS,
    "tank": ("visual", "thermal"),
}
WITHOUT_THERMAL = {"Triclobs": ("Balls", "House", "Veluwe", "Vlasakkers", "pancake_house")}

# Frame folder (lower case) → bands it holds, with the channel each band is taken from (None: all).
FRAME_FOLDERS = {
    "visual": (("visual", None),),
    "thermal": (("thermal", None),),
    "rad": (("thermal", None),),
    "dhv": (("visual", 0), ("nir", 1)),
}

# Still scenes: tokens naming a band, channel letters (consulted only when no token names a band),
# and tokens marking images that are not sources.
NAME_TOKENS = {
    "vis": "visual",
    "nir": "nir",
    "ii": "nir",
    "ir": "thermal",
    "lwir": "thermal",
    "rad": "thermal",
}
CHANNEL_TOKENS = {
    "Athena": {"r": "visual", "1": "visual", "g": "thermal", "2": "thermal"},
    "DHV": {"r": "visual", "g": "nir", "b": "thermal"},
    "Triclobs": {"r": "visual", "g": "nir", "b": "thermal"},
}
OTHER_TOKENS = {"Athena": {"rg"}, "Triclobs": {"photo", "daylight", "ref", "rgb"}}

FRAME_NUMBER = re.compile(r"(\d+)\D*$")


@dataclass
class _Entry:
    """One sample to be: its frame (None for a still) and band → (file, channel or None)."""

    frame: int | None
    files: dict[str, tuple[Path, int | None]]
    other: tuple[Path, ...] = ()
    problems: list[str] = field(default_factory=list)


@dataclass
class _Scene:
    """A still scene (one entry) or a sequence (one entry per frame) of one system."""

    system: str
    name: str
    bands: tuple[str, ...]
    entries: list[_Entry]
    problems: list[str] = field(default_factory=list)
    folders: dict[str, list[str]] = field(default_factory=dict)  # sequences: band → frame folders

    @property
    def path(self) -> str:
        """``<system>/<name>``, the prefix of the scene's sample ids."""
        return "/".join(part for part in (self.system, self.name) if part)

    def sample_id(self, entry: _Entry) -> str:
        return self.path + ("" if entry.frame is None else f"/{entry.frame}")


def check_selection(params: Mapping[str, Any]) -> None:
    """Systems, bands and frames, checked before the archive is read (the registered check)."""
    _systems(params["systems"])
    _bands(params["bands"])
    _frames(params["frames"])


@register_dataset(
    "tno",
    has_reference=False,
    modalities=BANDS,
    citation='A. Toet, "TNO Image Fusion Dataset", figshare, 2014, '
    "https://doi.org/10.6084/m9.figshare.1008029",
    check=check_selection,
)
def tno(
    *,
    root: str = "",
    systems: tuple = (),
    sequences: tuple = (),
    frames: tuple = (),
    bands: tuple = (),
    exclude: tuple = (),
):
    """The TNO Image Fusion Dataset: visual, NIR and thermal night imagery of every camera system.

    Layouts, how bands are recognised and what was verified are in the module docstring.

    Parameters
    ----------
    root : str
        The archive's ``TNO_Image_Fusion_Dataset`` folder, holding ``Athena_images``,
        ``DHV_images``, ``FEL_images``, ``Triclobs_images`` and ``tank`` (or some of them);
        required.
    systems : tuple of str
        Camera systems to read, from ``Athena``, ``DHV``, ``FEL``, ``Triclobs``, ``tank`` (any
        case). Empty: every one present in ``root``.
    sequences : tuple of str
        Sequences or still scenes to read, each a name (``Duine``, ``Marne_01``), a path prefix
        (``Fire`` selects ``Fire/part_1`` … ``part_3``, ``APC_1`` its three views) or either
        qualified by its system (``FEL/Duine``). Empty: all of the selected systems.
    frames : tuple of int
        Frame numbers to keep from the selected sequences (``7404``); still scenes, having no
        frames, are then left out. Empty: every frame.
    bands : tuple of str
        Sources, in this order, from ``visual``, ``nir``, ``thermal``; scenes recorded without
        one of them (Athena and FEL have no NIR band, five Triclobs scenes no thermal one) are
        left out. Empty: every band the scene has, in the order visual, nir, thermal.
    exclude : tuple of str
        Samples to leave out: sample ids or id prefixes (``Triclobs/Movie_24``,
        ``FEL/Duine/7410``), with or without the system.

    Returns
    -------
    iterator of Sample
        Id ``<system>/<sequence>/<frame>`` for frames (``FEL/Duine/7404``,
        ``DHV/Fire/part_1/12``) and ``<system>/<scene>`` for stills (``Triclobs/Marne_01``,
        ``Athena/APC_1/view_2``, ``tank``); ordered by system, sequence and frame number.
        Sources are grey, 8-bit valued as stored, named by their band; no reference. ``meta``:
        ``system``, ``sequence`` (the sequence or scene name), ``frame`` (int, None for stills),
        ``source_files`` (one path per source), ``other_files`` (images of the scene that are no
        source) and, where a band was stored in colour, ``grey_from_colour``.

    Raises
    ------
    ParameterError
        ``root`` empty, an unknown system or band, a band given twice, a frame that is no number.
    InputError
        A root that is no folder or holds no system folder, or one
        :class:`~fusebench.errors.SampleProblems` listing every problem (see the module
        docstring), separated by ``"; "``.
    """
    if not root:
        raise ParameterError("tno: root is required (the TNO_Image_Fusion_Dataset folder)")
    chosen = _systems(systems)
    wanted_bands = _bands(bands)
    wanted_frames = _frames(frames)
    sequences, exclude = _names(sequences), _names(exclude)
    base = Path(root).expanduser()
    if not base.is_dir():
        raise InputError(f"tno: root {base} does not exist or is not a directory")
    present = [system for system, folder in SYSTEMS.items() if (base / folder).is_dir()]
    if not present:
        raise InputError(
            f"tno: {base} holds none of the camera-system folders "
            f"{', '.join(SYSTEMS.values())}; root must be the archive's "
            "TNO_Image_Fusion_Dataset folder"
        )
    problems = Problems()
    problems.extend(
        f"no folder {SYSTEMS[system]} for system {system}"
        for system in chosen
        if system not in present
    )
    scenes = [
        scene
        for system in present
        if not chosen or system in chosen
        for scene in _discover(system, base / SYSTEMS[system], base, problems)
    ]
    selected, unmatched = _select(scenes, sequences, wanted_frames, wanted_bands, exclude)
    return _samples(selected, unmatched, base, problems)


def _samples(selected, unmatched: list[str], base: Path, problems: Problems) -> Iterator[Sample]:
    """The selected samples without a problem, read one at a time; then every problem raised."""
    found = 0
    for scene, entries, needed, scene_problems in selected:
        problems.extend(scene_problems)
        for entry in entries:
            sample_id = scene.sample_id(entry)
            read: dict[Path, tuple[np.ndarray, float] | None] = {}  # this sample's files only
            problems.extend(_entry_problems(scene, entry, needed, base, read), sample_id)
            # the samples without a problem are yielded for a suite that skips the others
            if not problems.general and not problems.rejects(sample_id):
                found += 1
                yield _sample(scene, entry, needed, read)
    problems.extend(unmatched)
    if not found and not problems:
        problems.append("no sample matches the selection")
    problems.raise_if_any("tno", str(base))


def _names(values) -> tuple[str, ...]:
    values = (values,) if isinstance(values, str) else tuple(values)
    return tuple(str(value).strip().strip("/") for value in values if str(value).strip())


def _systems(values) -> tuple[str, ...]:
    by_lower = {name.lower(): name for name in SYSTEMS}
    chosen, unknown = [], []
    for value in _names(values):
        name = by_lower.get(value.lower().removesuffix("_images"))
        (chosen if name else unknown).append(name or value)
    if unknown:
        raise ParameterError(
            f"tno: unknown system(s) {', '.join(map(repr, unknown))}; valid: {', '.join(SYSTEMS)}"
        )
    return tuple(dict.fromkeys(chosen))


def _bands(values) -> tuple[str, ...]:
    chosen = _names(values)
    unknown = [band for band in chosen if band not in BANDS]
    if unknown or len(set(chosen)) < len(chosen):
        raise ParameterError(
            f"tno: bands must be distinct names from {', '.join(BANDS)}; got {', '.join(chosen)}"
        )
    return chosen


def _frames(values) -> tuple[int, ...]:
    try:
        return tuple(dict.fromkeys(int(value) for value in _names(values)))
    except ValueError:
        raise ParameterError(f"tno: frames must be frame numbers, got {values!r}") from None


def _listing(directory: Path, problems: Problems) -> tuple[list[str], list[str]]:
    """Sub-folders and image files of ``directory`` (sorted, hidden entries skipped)."""
    try:
        entries = sorted(name for name in os.listdir(directory) if not name.startswith("."))
    except OSError as exc:
        problems.append(f"cannot list {directory} ({exc.strerror or exc})")
        return [], []
    folders = [name for name in entries if (directory / name).is_dir()]
    images = [
        name
        for name in entries
        if Path(name).suffix.lower() in SUPPORTED_SUFFIXES and (directory / name).is_file()
    ]
    return folders, images


def _discover(system: str, top: Path, base: Path, problems: Problems) -> list[_Scene]:
    """Every scene below a system folder, depth first in name order; nothing is read."""
    scenes = []
    pending = [(top, "")]
    while pending:
        directory, relative = pending.pop()
        folders, images = _listing(directory, problems)
        frame_folders = [name for name in folders if name.lower() in FRAME_FOLDERS]
        name = "/".join(part.removesuffix("_sequence") for part in relative.split("/") if part)
        if frame_folders:
            scenes.append(_sequence(system, name, directory, frame_folders, images, base, problems))
        elif images:
            scenes.append(_still(system, name, directory, images, base))
        pending.extend(
            (directory / sub, f"{relative}/{sub}".lstrip("/"))
            for sub in reversed(folders)
            if sub not in frame_folders
        )
    return scenes


def _scene_bands(system: str, name: str, present) -> tuple[str, ...]:
    without = ("thermal",) if name in WITHOUT_THERMAL.get(system, ()) else ()
    expected = {band for band in SYSTEM_BANDS[system] if band not in without} | set(present)
    return tuple(band for band in BANDS if band in expected)


def _still(system: str, name: str, directory: Path, images: list[str], base: Path) -> _Scene:
    by_band: dict[str, list[Path]] = {}
    other, problems = [], []
    for image in images:
        path = directory / image
        kind = _classify(system, Path(image).stem)
        if kind == "other":
            other.append(path)
        elif kind is None:
            problems.append(
                f"unrecognised image {show_path(base, path)}: its name gives no band of "
                f"{system} ({', '.join(SYSTEM_BANDS[system])})"
            )
        else:
            by_band.setdefault(kind, []).append(path)
    scene = _Scene(system, name, _scene_bands(system, name, by_band), [])
    for band, paths in sorted(by_band.items()):
        if len(paths) > 1:
            listing = ", ".join(show_path(base, path) for path in paths)
            problems.append(f"ambiguous: {scene.path} has {listing} for the {band} band")
    files = {band: (paths[0], None) for band, paths in by_band.items()}
    scene.entries.append(_Entry(None, files, tuple(other), problems))
    return scene


def _classify(system: str, stem: str) -> str | None:
    """The band a still image's stem names, ``"other"`` for no source, None when unrecognised."""
    raw = [token for token in re.split(r"[_\-\s]+", stem.lower()) if token]
    tokens = [re.sub(r"\d+$", "", token) or token for token in raw]
    if any(token in OTHER_TOKENS.get(system, ()) for token in tokens):
        return "other"
    channels = CHANNEL_TOKENS.get(system, {})
    named = [NAME_TOKENS[token] for token in tokens if token in NAME_TOKENS]
    lettered = [channels[token] for token in tokens if token in channels]
    return (named or lettered or [None])[0]


def _sequence(
    system: str,
    name: str,
    directory: Path,
    frame_folders: list[str],
    images: list[str],
    base: Path,
    problems: Problems,
) -> _Scene:
    """A frame sequence: frames keyed by number across its frame folders."""
    scene = _Scene(system, name, (), [])
    if images:
        listing = ", ".join(show_path(base, directory / image) for image in images)
        scene.problems.append(f"{scene.path}: images beside its frame folders: {listing}")
    frames: dict[int, dict[str, tuple[Path, int | None]]] = {}
    for folder in frame_folders:
        for band, _ in FRAME_FOLDERS[folder.lower()]:
            scene.folders.setdefault(band, []).append(folder)
        seen: dict[int, Path] = {}
        for image in _listing(directory / folder, problems)[1]:
            path = directory / folder / image
            number = FRAME_NUMBER.search(Path(image).stem)
            if number is None:
                scene.problems.append(f"{show_path(base, path)}: no frame number in the file name")
                continue
            frame = int(number[1])
            if frame in seen:
                scene.problems.append(
                    f"ambiguous: frame {frame} of {scene.path} has "
                    f"{show_path(base, seen[frame])}, {show_path(base, path)}"
                )
                continue
            seen[frame] = path
            for band, channel in FRAME_FOLDERS[folder.lower()]:
                frames.setdefault(frame, {})[band] = (path, channel)
    for band, folders in sorted(scene.folders.items()):
        if len(folders) > 1:
            scene.problems.append(
                f"{scene.path}: {band} frames in several folders ({', '.join(folders)})"
            )
    scene.bands = _scene_bands(system, name, scene.folders)
    scene.entries = [_Entry(frame, files) for frame, files in sorted(frames.items())]
    return scene


def _within(name: str, path: str) -> bool:
    return path == name or path.startswith(name + "/")


def _select(
    scenes: list[_Scene],
    sequences: tuple[str, ...],
    frames: tuple[int, ...],
    bands: tuple[str, ...],
    exclude: tuple[str, ...],
):
    """The selected samples by scene, and the selections that match nothing.

    Returns ``[(scene, entries, bands to read, the scene's problems)]`` in scene order and the
    problems of unmatched ``sequences``, ``frames`` and ``exclude`` entries. A scene's own problems
    count only when it is selected (and, under ``frames`` or ``exclude``, keeps a sample).
    """
    used_sequences, used_frames, used_exclude = set(), set(), set()
    selected = []
    for scene in scenes:
        hits = {
            name for name in sequences if _within(name, scene.name) or _within(name, scene.path)
        }
        used_sequences |= hits
        needed = bands or scene.bands
        if (sequences and not hits) or not set(needed) <= set(scene.bands):
            continue
        chosen = []
        for entry in scene.entries:
            sample_id = scene.sample_id(entry)
            dropped = {
                name
                for name in exclude
                if _within(name, sample_id) or _within(name, sample_id.partition("/")[2])
            }
            used_exclude |= dropped
            if frames and entry.frame not in frames:
                continue
            used_frames.add(entry.frame)
            if not dropped:
                chosen.append(entry)
        scene_problems = []
        if chosen or not (frames or exclude):
            absent = [band for band in needed if scene.folders and band not in scene.folders]
            scene_problems = scene.problems + [
                f"{scene.path}: no {band} frames (no frame folder "
                f"{' or '.join(n for n, held in FRAME_FOLDERS.items() if band in dict(held))})"
                for band in absent
            ]
        selected.append((scene, chosen, needed, scene_problems))
    searched = ", ".join(sorted({scene.system for scene in scenes})) or "no system"
    unmatched = [
        f"sequences: {name!r} matches no sequence or scene of {searched}"
        for name in sequences
        if name not in used_sequences
    ]
    unmatched += [
        f"frames: {frame} is in none of the selected sequences"
        for frame in frames
        if frame not in used_frames
    ]
    unmatched += [
        f"exclude: {name!r} matches no sample of the selection"
        for name in exclude
        if name not in used_exclude
    ]
    return selected, unmatched


def _entry_problems(
    scene: _Scene,
    entry: _Entry,
    needed: tuple[str, ...],
    base: Path,
    read: dict[Path, tuple[np.ndarray, float] | None],
) -> list[str]:
    """Missing bands, then (when complete) what reading the files finds."""
    sample_id = scene.sample_id(entry)
    problems = list(entry.problems)
    # a band whose frame folder is absent altogether is reported once for the scene
    missing = [
        band
        for band in needed
        if band not in entry.files and (not scene.folders or band in scene.folders)
    ]
    if missing:
        has = ", ".join(
            dict.fromkeys(
                show_path(base, entry.files[band][0]) for band in BANDS if band in entry.files
            )
        )
        kind = "frame" if entry.frame is not None else "image"
        problems.append(
            f"missing partner: {sample_id} has {has or 'nothing'} but no "
            f"{' or '.join(missing)} {kind}"
        )
    if problems or any(band not in entry.files for band in needed):
        return problems
    paths = list(dict.fromkeys(entry.files[band][0] for band in needed))
    problems.extend(check_files(sample_id, paths, base, read))
    for band in needed:
        path, channel = entry.files[band]
        if channel is not None and read[path] is not None and read[path][0].ndim != 3:
            problems.append(
                f"{show_path(base, path)}: a dhv frame must be a false-colour (visual, NIR, 0) "
                "image, found a grey one"
            )
    return problems


def _sample(
    scene: _Scene,
    entry: _Entry,
    needed: tuple[str, ...],
    read: dict[Path, tuple[np.ndarray, float] | None],
) -> Sample:
    sources, converted = [], []
    for band in needed:
        path, channel = entry.files[band]
        image, data_range = read[path]
        if channel is not None:
            sources.append(image[..., channel])
        else:
            sources.append(as_grey(image, data_range))
            if image.ndim == 3:
                converted.append(band)
    meta = {
        "system": scene.system,
        "sequence": scene.name,
        "frame": entry.frame,
        "source_files": tuple(str(entry.files[band][0]) for band in needed),
        "other_files": tuple(str(path) for path in entry.other),
    }
    if converted:
        meta["grey_from_colour"] = tuple(converted)
    return Sample(
        id=scene.sample_id(entry),
        sources=sources,
        reference=None,
        data_range=read[entry.files[needed[0]][0]][1],
        source_names=needed,
        meta=meta,
    )
