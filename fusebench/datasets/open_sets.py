"""Public visible/infrared and multi-focus test sets, read in the layout their users download.

Each loader is the generic :func:`~fusebench.datasets.folder.folder` loader with the set's glob
patterns and role names, so pairing, reading and the report of every problem at once (missing
partners, unreadable files, sizes or data ranges that differ within a sample, all with their paths)
are the folder loader's; the error names the dataset (``vifb /data/VIFB: 2 problems: …``).

``vifb``
    ``VI/<name>.jpg`` + ``IR/<name>.jpg``; sources (visible, infrared).
``mfifb``
    ``<name>/<name>_A.<ext>`` + ``<name>/<name>_B.<ext>``; sources (A, B).
``mefb``
    ``<folder>/<name>_A.<ext>`` + ``<folder>/<name>_B.<ext>``, ``_a``/``_b`` too (MEFB's folder
    and file names differ in case); sources (A, B); the id is ``<name>``.
``roadscene``
    ``crop_LR_visible/<name>.jpg`` + ``cropinfrared/<name>.jpg``; sources (visible, infrared).
``msrs``
    ``<split>/vi/<name>.png`` + ``<split>/ir/<name>.png``; sources (visible, infrared).
``llvip``
    ``visible/<split>/<name>.jpg`` + ``infrared/<split>/<name>.jpg``; sources (visible, infrared).

The sample id is ``<name>``. Infrared sources are always grey: an infrared file stored with three
channels is read as grey when the channels are equal (as :func:`~fusebench.images.read_image`
does) and otherwise converted to its BT.601 luminance, rounded (JPEG compression can make the
channels of a grey image differ slightly); such samples list the role in
``meta["grey_from_colour"]``. Visible and multi-focus sources keep their colour.

Patterns name the set's own extension (as distributed; files with another extension are not
read), so files such as the ``Thumbs.db`` that RoadScene ships in its visible folders are not taken
for images. Where to download each set and its terms are in
``docs/datasets.md``.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

from ..color import is_colour, luminance
from ..errors import InputError, ParameterError
from ..registry import register_dataset
from .folder import FolderLayout, folder_layout
from .listed import ListedSamples
from .problems import Problems
from .sample import Sample

SPLITS = ("test", "train")
CHECKOUT_INPUT = "input"  # where a benchmark repository keeps its source pairs


def as_grey(image: np.ndarray, data_range: float) -> np.ndarray:
    """BT.601 luminance of a colour image, rounded unless ``data_range`` is 1.0; grey unchanged.

    Rounding keeps integer-valued data integer-valued, as the file would have stored it.
    """
    if not is_colour(image):
        return image
    grey = luminance(image)
    return grey if data_range == 1.0 else np.round(grey)


def _load(
    dataset: str,
    root: str,
    sources: tuple[str, ...],
    names: tuple[str, ...],
    grey: tuple[str, ...] = (),
    checkout: bool = False,
) -> ListedSamples:
    """The folder loader on ``root`` with the set's patterns; roles in ``grey`` made grey."""
    return (
        _layout(dataset, root, sources, names, checkout)
        .samples()
        .converted(partial(_greyed, grey=grey), dataset)
    )


def _layout(
    dataset: str, root: str, sources: tuple[str, ...], names: tuple[str, ...], checkout: bool
) -> FolderLayout:
    """The folder listed by the set's patterns; errors name ``dataset``.

    ``checkout``: the set is also read from a checkout of its benchmark repository, whose
    ``input/`` folder holds the pairs (so that one root serves the sources and the repository's
    fused images).
    """
    if not root:
        raise ParameterError(f"{dataset}: root is required (the folder holding the dataset)")
    if checkout and Path(root, CHECKOUT_INPUT).is_dir():
        root = str(Path(root, CHECKOUT_INPUT))
    try:
        return folder_layout(root=root, sources=sources, names=names)
    except InputError as exc:
        # name the dataset the user asked for, not the loader underneath
        raise InputError(dataset + str(exc).removeprefix("folder")) from None


def _greyed(sample: Sample, grey: tuple[str, ...]) -> Sample:
    """``sample`` with its colour sources of the roles in ``grey`` made grey (and listed)."""
    converted = []
    for i, role in enumerate(sample.source_names):
        if role in grey and is_colour(sample.sources[i]):
            sample.sources[i] = as_grey(sample.sources[i], sample.data_range)
            converted.append(role)
    if converted:
        sample.meta["grey_from_colour"] = tuple(converted)
    return sample


@register_dataset(
    "vifb",
    has_reference=False,
    modalities=("visible", "infrared"),
    citation='X. Zhang, P. Ye and G. Xiao, "VIFB: A Visible and Infrared Image Fusion '
    'Benchmark", CVPR Workshops 2020',
)
def vifb(*, root: str = ""):
    """VIFB: 21 visible/infrared pairs (the benchmark's ``input/`` folder: ``VI/`` and ``IR/``).

    Parameters
    ----------
    root : str
        The folder holding ``VI/`` and ``IR/`` (``VIFB/input`` in the benchmark's repository), or
        a checkout of the repository (its ``input/`` is read; ``{root}/output/fused_images/…``
        then finds its fused images as ``[[results]]``); required.

    Returns
    -------
    ListedSamples
        Id ``<name>`` (``carLight``, ``fight`` …), sorted; sources (visible, infrared), visible in
        colour, infrared grey; no reference. ``meta["source_files"]`` holds the paths.

    Raises
    ------
    ParameterError
        ``root`` empty.
    InputError
        Every problem at once, as the ``folder`` loader reports them.
    """
    return _load(
        "vifb",
        root,
        ("VI/*.jpg", "IR/*.jpg"),
        ("visible", "infrared"),
        grey=("infrared",),
        checkout=True,
    )


@register_dataset(
    "mfifb",
    has_reference=False,
    modalities=("A", "B"),
    citation='X. Zhang, "Multi-focus Image Fusion: A Benchmark", arXiv:2005.01116, 2020',
)
def mfifb(*, root: str = ""):
    """MFIFB: real multi-focus pairs, one folder per pair (``<name>/<name>_A.*``, ``…_B.*``).

    Parameters
    ----------
    root : str
        The folder holding one folder per pair (``MFIFB/input`` in the benchmark's repository), or
        a checkout of the repository (its ``input/`` is read); required.

    Returns
    -------
    ListedSamples
        Id ``<name>`` (``lytro_01``, ``temple`` …), sorted; sources (A, B) as read (colour or grey,
        any supported extension, which may differ between A and B); no reference — the set has no
        all-in-focus ground truth.

    Raises
    ------
    ParameterError
        ``root`` empty.
    InputError
        Every problem at once, as the ``folder`` loader reports them.
    """
    return _load("mfifb", root, ("*/*_A.*", "*/*_B.*"), ("A", "B"), checkout=True)


@register_dataset(
    "mefb",
    has_reference=False,
    modalities=("A", "B"),
    citation='X. Zhang, "Benchmarking and comparing multi-exposure image fusion '
    'algorithms", Information Fusion 74, 111–131, 2021',
)
def mefb(*, root: str = ""):
    """MEFB: multi-exposure pairs, one folder per pair (``<folder>/<name>_A.*``, ``…_B.*``).

    MEFB was written on a case-insensitive file system: its lists say ``Garage`` for the folder
    ``input/garage``, and suffixes vary in case (``LivingRoom_A.JPG``). Pairs are therefore found
    by ``_A`` / ``_B`` in either case, whatever the folder is called, and named as their files
    are, which is how MEFB's code and fused images name them. The pairs present are taken (a
    partial copy is fine); the other exposures in a folder are not read. Files are decoded by
    their content (``input/Sky/*.png`` are JPEG files).

    Parameters
    ----------
    root : str
        The folder holding one folder per pair (``MEFB/input``), or a checkout of the
        repository (its ``input/`` is read); required.

    Returns
    -------
    ListedSamples
        Id ``<name>`` from the files (``Garage``, ``AirBellowsGap`` …), sorted; sources (A, B),
        under- and over-exposed, colour; no reference.

    Raises
    ------
    ParameterError
        ``root`` empty.
    InputError
        Every problem at once, as the ``folder`` loader reports them, and two folders whose pairs
        have one name.
    """
    layout = _layout("mefb", root, ("*/*_[Aa].*", "*/*_[Bb].*"), ("A", "B"), checkout=True)
    # named by the A file (a key without one is rejected, and keeps the folder's key)
    named = {key: Path(file).name.rsplit("_", 1)[0] for key, file in layout.matches[0].items()}
    keys: dict[str, list[str]] = {}
    for key, name in named.items():
        keys.setdefault(name.lower(), []).append(key)
    clashes = [
        ", ".join(str(layout.matches[0][key]) for key in found)
        for found in keys.values()
        if len(found) > 1
    ]
    if clashes:
        raise InputError(f"mefb {root}: pairs with one name: {'; '.join(clashes)}")
    by_id = {named.get(key, key): key for key in set().union(*layout.matches)}

    def read(sample_id: str, problems: Problems) -> Sample | None:
        sample = layout.read(by_id[sample_id], problems)
        return None if sample is None else replace(sample, id=sample_id)

    return ListedSamples(sorted(by_id), read, "mefb", str(layout.base), layout.listed)


@register_dataset(
    "roadscene",
    has_reference=False,
    modalities=("visible", "infrared"),
    citation='H. Xu, J. Ma, Z. Le, J. Jiang and X. Guo, "FusionDN: A Unified Densely '
    'Connected Network for Image Fusion", AAAI 2020',
)
def roadscene(*, root: str = ""):
    """RoadScene: 221 aligned visible/IR road scenes (``crop_LR_visible/``, ``cropinfrared/``).

    The aligned pair is the cropped low-resolution visible image and the cropped infrared image,
    which have one size; the repository's ``crop_HR_visible/`` (a larger visible crop) and
    ``infrared/`` (uncropped PNG) are not used.

    Parameters
    ----------
    root : str
        The repository folder (``RoadScene``); required.

    Returns
    -------
    ListedSamples
        Id ``<name>`` (``FLIR_00006`` …), sorted; sources (visible, infrared), visible in colour;
        no reference.

    Raises
    ------
    ParameterError
        ``root`` empty.
    InputError
        Every problem at once, as the ``folder`` loader reports them.
    """
    return _load(
        "roadscene",
        root,
        ("crop_LR_visible/*.jpg", "cropinfrared/*.jpg"),
        ("visible", "infrared"),
        grey=("infrared",),
    )


@register_dataset(
    "msrs",
    has_reference=False,
    modalities=("visible", "infrared"),
    choices={"split": SPLITS},
    citation='L. Tang, J. Yuan, H. Zhang, X. Jiang and J. Ma, "PIAFusion: A progressive '
    'infrared and visible image fusion network based on illumination aware", '
    "Information Fusion, 2022",
)
def msrs(*, root: str = "", split: str = "test"):
    """MSRS: multispectral road scenarios, ``<split>/vi/<name>.png`` with ``<split>/ir/<name>.png``.

    Parameters
    ----------
    root : str
        The repository folder (``MSRS``, holding ``train/`` and ``test/``); required.
    split : {"test", "train"}
        Which part to read (361 and 1083 pairs in the release).

    Returns
    -------
    ListedSamples
        Id ``<name>`` (``00004N``: N night, D day), sorted; sources (visible, infrared); no
        reference. Segmentation labels and other folders are not read.

    Raises
    ------
    ParameterError
        ``root`` empty or ``split`` unknown.
    InputError
        Every problem at once, as the ``folder`` loader reports them.
    """
    return _load(
        "msrs",
        root,
        (f"{split}/vi/*.png", f"{split}/ir/*.png"),
        ("visible", "infrared"),
        grey=("infrared",),
    )


@register_dataset(
    "llvip",
    has_reference=False,
    modalities=("visible", "infrared"),
    choices={"split": SPLITS},
    citation='X. Jia, C. Zhu, M. Li, W. Tang and W. Zhou, "LLVIP: A Visible-infrared '
    'Paired Dataset for Low-light Vision", ICCV Workshops 2021',
)
def llvip(*, root: str = "", split: str = "test"):
    """LLVIP: low-light pairs, ``visible/<split>/<name>.jpg`` with ``infrared/<split>/<name>.jpg``.

    The test split (3463 pairs of 1280 × 1024) would need about 145 GB as float64: suites read it
    one pair at a time, and so does iterating what this returns (:func:`fusebench.load_dataset`
    makes a list of every pair).

    Parameters
    ----------
    root : str
        The dataset folder (``LLVIP``, holding ``visible/``, ``infrared/`` and ``Annotations/``);
        required.
    split : {"test", "train"}
        Which part to read (3463 and 12025 pairs in the release).

    Returns
    -------
    ListedSamples
        Id ``<name>`` (``190001`` …), sorted; sources (visible, infrared); no reference. The
        pedestrian annotations are not read.

    Raises
    ------
    ParameterError
        ``root`` empty or ``split`` unknown.
    InputError
        Every problem at once, as the ``folder`` loader reports them.
    """
    return _load(
        "llvip",
        root,
        (f"visible/{split}/*.jpg", f"infrared/{split}/*.jpg"),
        ("visible", "infrared"),
        grey=("infrared",),
    )
