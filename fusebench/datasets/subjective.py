"""``live`` and ``subjective_csv``: distorted images with subjective scores (docs/datasets.md).

Each distorted image becomes one :class:`~fusebench.datasets.Sample` in the *candidate* form of
:mod:`fusebench.datasets.distortions`: ``sources`` is empty, ``reference`` is the undistorted image,
and ``meta["candidates"] = {"distorted": image}``. The runner therefore scores the distorted image
as if it were a fused image against the reference (reference metrics only), one result row per
image, with ``algorithm`` = ``distorted``. The subjective score travels in the metadata:

``meta["score"]``
    The subjective score (LIVE: DMOS, larger = worse).
``meta["score_std"]``
    Its standard deviation, only when the data has one (LIVE's ``dmos_realigned.mat``, or a CSV
    ``std`` column).
``meta["reference_name"]``, ``meta["distorted_file"]``, ``meta["reference_file"]``
    The reference's name (to group images by content) and the two paths read.
``meta["is_reference"]``
    True when the "distorted" image is a copy of its reference.

Images are read eagerly, each file once (a reference shared by many distorted images is one array).
LIVE's colour images are about 768 × 512 × 3, i.e. 9.4 MB each as float64: the ``gblur`` subset
without its reference copies holds 145 distorted images and 29 references, about 1.6 GB.

LIVE release 2 layout
---------------------
What the loader relies on, with where it was verified:

- ``refimgs/<name>.bmp``: the 29 reference images; one folder per distortion type, ``jp2k``,
  ``jpeg``, ``wn`` (white noise), ``gblur`` (Gaussian blur), ``fastfading`` (JPEG2000 bit stream
  through a simulated Rayleigh fast-fading channel), holding ``img<i>.bmp`` and ``info.txt``.
- ``info.txt``: one line per image of the folder,
  ``<source image> <destination image> <parameter>``; the parameter is the bit rate (jp2k, jpeg:
  achieved rate), the noise or blur σ (wn, gblur) or the receiver SNR (fastfading).
- ``dmos.mat``: ``dmos`` and ``orgs``, 982 entries each; ``orgs(i) == 1`` marks a copy of the
  reference image (its DMOS is 0), ``orgs(i) == 0`` a valid distorted entry. The entries are the
  types concatenated in the order jp2k (227), jpeg (233), wn (174), gblur (174), fastfading (174),
  entry k of a type being ``<type>/img<k>.bmp``; 203 of the 982 are reference copies, leaving 779
  distorted images.
- ``refnames_all.mat``: ``refnames_all``, a 1 × 982 cell array; entry i is the file name in
  ``refimgs`` of image i's reference.
- ``dmos_realigned.mat`` (published separately from the zip): ``dmos_new`` (the realigned DMOS),
  ``orgs`` and ``dmos_std``, in the same order.

Sources: the release's own ``readme.txt`` (LIVE, UT Austin, 2005; a copy is in the public-code index
searched for this module), which gives the file list, the ``info.txt`` line format and parameters,
the 982 = 227 + 233 + 174 + 174 + 174 concatenation, the ``orgs`` flag and ``refnames_all``, and
"982 images, out of which 203 were the reference images"; QUALINET's database list
(``QUALINET/databases``, ``_posts/2020-01-01-live_image_quality_assessment_database.md``: the
``databaserelease2.zip`` download and the citation); and public loaders that read the same files,
e.g. ``ranjiewwen/IQA-paper`` ``Get_LIVE_Data.m`` (``dmos_realigned.mat`` with ``dmos_new`` and
``orgs``, 1 × 982 ``refnames_all``, 779 entries with ``orgs == 0``) and several Python loaders with
the ``(jp2k, 227), (jpeg, 233), (wn, 174), (gblur, 174), (fastfading, 174)`` table and
``dmos_realigned.mat['dmos_std']``. Not verified against a copy of the database itself.

Counting rule
-------------
The loader does not hard-code the per-type counts: a type's count is the number of images its
``info.txt`` lists, which must be exactly ``img1.bmp`` … ``img<n>.bmp``, each once. The types'
entries are then placed in the ``.mat`` vectors in the release order (jp2k, jpeg, wn, gblur,
fastfading), so the counts of all five must sum to the vectors' length, and
``dmos``/``orgs``/``refnames_all`` (and ``dmos_std``) must have that one length. With 982 entries
the counts must be the release's. The alignment is checked entry by entry for the selected types:
the reference named by ``info.txt`` must be the one ``refnames_all`` names (compared ignoring case
and a ``.bmp`` suffix).

Problems are collected and raised together as one :class:`~fusebench.errors.InputError`, in two
stages: first the structure (``info.txt`` and ``.mat`` files and their agreement), since it decides
which images belong to the subset; then every image of the subset (missing, unreadable, sizes or
data ranges that differ from the reference's).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ImageReadError, InputError, ParameterError
from ..images import read_image
from ..registry import register_dataset
from .folder import show_path
from .sample import Sample

LIVE_TYPES = ("jp2k", "jpeg", "wn", "gblur", "fastfading")
"""The distortion types in the order of the ``.mat`` vectors."""

RELEASE2_COUNTS = {"jp2k": 227, "jpeg": 233, "wn": 174, "gblur": 174, "fastfading": 174}
"""Images per type in LIVE release 2 (982 in all), used only to check a full copy."""

PARAMETER_NAMES = {
    "jp2k": "bitrate",
    "jpeg": "bitrate",
    "wn": "sigma",
    "gblur": "sigma",
    "fastfading": "snr",
}
"""What the third field of each type's ``info.txt`` is."""

SUBSETS = LIVE_TYPES + ("all",)
CANDIDATE = "distorted"
LIVE_CITATION = (
    'H. R. Sheikh, Z. Wang, L. Cormack and A. C. Bovik, "LIVE Image Quality Assessment '
    'Database Release 2", http://live.ece.utexas.edu/research/quality; H. R. Sheikh, '
    "M. F. Sabir and A. C. Bovik, IEEE Trans. Image Processing 15(11), 2006"
)

_IMAGE_NAME = re.compile(r"img([1-9][0-9]*)\.bmp", re.IGNORECASE)
Read = tuple[np.ndarray, float]


class _Images:
    """Image files read once each; an unreadable one is noted once in ``problems``."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        self.read: dict[Path, Read | None] = {}

    def get(self, path: Path) -> Read | None:
        if path not in self.read:
            try:
                self.read[path] = read_image(path)
            except ImageReadError as exc:
                self.read[path] = None
                self.problems.append(str(exc))
        return self.read[path]


def _shown(base: Path, path: Path) -> str:
    try:
        return show_path(base, path)
    except ValueError:  # outside root (an absolute path in a CSV)
        return str(path)


def _pair(
    name: str, distorted: Path, reference: Path, images: _Images, base: Path, problems: list[str]
) -> tuple[Read, Read] | None:
    """The distorted and reference images, or None (problems noted) when they cannot be paired."""
    pair = images.get(distorted), images.get(reference)
    if pair[0] is None or pair[1] is None:
        return None
    (first, first_range), (second, second_range) = pair
    if first.shape[:2] != second.shape[:2]:
        problems.append(
            f"size mismatch in {name}: {_shown(base, distorted)} "
            f"{first.shape[0]}×{first.shape[1]}, {_shown(base, reference)} "
            f"{second.shape[0]}×{second.shape[1]}"
        )
        return None
    if first_range != second_range:
        problems.append(
            f"data range mismatch in {name}: {_shown(base, distorted)} {first_range:g}, "
            f"{_shown(base, reference)} {second_range:g}"
        )
        return None
    return pair


def _fail(label: str, problems: list[str]) -> InputError:
    count = f"{len(problems)} problem{'s' * (len(problems) > 1)}"
    return InputError(f"{label}: {count}: " + "; ".join(problems))


def _root(name: str, root: str) -> Path:
    if not root:
        raise ParameterError(f"{name}: root is required (the folder holding the images)")
    base = Path(root).expanduser()
    if not base.is_dir():
        raise InputError(f"{name}: root {base} does not exist or is not a directory")
    return base


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


# --------------------------------------------------------------------------------------------- LIVE


class _Entry:
    """One line of an ``info.txt``."""

    __slots__ = ("reference", "file", "parameter")

    def __init__(self, reference: str, file: str, parameter: float | str | None):
        self.reference, self.file, self.parameter = reference, file, parameter


def _read_info(base: Path, kind: str, problems: list[str]) -> dict[int, _Entry] | None:
    """Image number → entry of ``<kind>/info.txt``; None when it cannot be used."""
    where = f"{kind}/info.txt"
    try:
        text = (base / kind / "info.txt").read_text(encoding="latin-1")
    except FileNotFoundError:
        problems.append(
            f"{where}: no such file (every type's info.txt is needed to place the "
            "selected one in the .mat files' order)"
        )
        return None
    except OSError as exc:
        problems.append(f"{where}: cannot read ({exc.strerror or exc})")
        return None
    entries: dict[int, _Entry] = {}
    usable = True
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        match = _IMAGE_NAME.fullmatch(fields[1]) if len(fields) in (2, 3) else None
        if match is None:
            problems.append(
                f"{where} line {number}: expected '<reference> img<i>.bmp <parameter>', "
                f"got {line.strip()!r}"
            )
            usable = False
            continue
        index = int(match.group(1))
        if index in entries:
            problems.append(f"{where} line {number}: img{index}.bmp is listed twice")
            usable = False
            continue
        entries[index] = _Entry(
            fields[0], fields[1], _number(fields[2]) if len(fields) == 3 else None
        )
    if not entries:
        problems.append(f"{where}: lists no image")
        return None
    missing = sorted(set(range(1, max(entries) + 1)) - set(entries))
    if missing:
        shown = ", ".join(f"img{i}.bmp" for i in missing[:5]) + (" …" if len(missing) > 5 else "")
        problems.append(f"{where}: lists images up to img{max(entries)}.bmp but not {shown}")
        usable = False
    return entries if usable else None


def _load_mat(path: Path, problems: list[str]) -> dict[str, Any] | None:
    from scipy.io import loadmat

    try:
        return loadmat(str(path))
    except Exception as exc:  # noqa: BLE001 - scipy raises many types for bad files (and v7.3)
        problems.append(f"{path.name}: cannot read as a MATLAB file ({type(exc).__name__}: {exc})")
        return None


def _vector(
    content: dict[str, Any], file: str, name: str, problems: list[str], required: bool = True
) -> np.ndarray | None:
    """Variable ``name`` as a 1-D array (1 × N or N × 1), or None (problem noted if required)."""
    if name not in content:
        if required:
            found = ", ".join(sorted(k for k in content if not k.startswith("__"))) or "none"
            problems.append(f"{file}: no variable {name!r} (it has {found})")
        return None
    array = np.asarray(content[name])
    if array.ndim > 2 or (array.ndim == 2 and min(array.shape) != 1) or array.size == 0:
        problems.append(f"{file}: {name} should be a 1 × N vector, not of shape {array.shape}")
        return None
    return array.ravel()


def _numeric(
    array: np.ndarray | None, file: str, name: str, problems: list[str]
) -> np.ndarray | None:
    if array is None:
        return None
    try:
        return array.astype(np.float64)
    except (TypeError, ValueError):
        problems.append(f"{file}: {name} is not numeric ({array.dtype})")
        return None


def _names(array: np.ndarray | None, file: str, problems: list[str]) -> list[str] | None:
    """The strings of a cell array (or of a char matrix read as strings)."""
    if array is None:
        return None
    if array.dtype.kind == "U":
        return [str(name).strip() for name in array]
    names = []
    for item in array:
        value = np.ravel(item)
        if value.size != 1 or not isinstance(value[0], str):
            problems.append(f"{file}: refnames_all should be a cell array of file names")
            return None
        names.append(str(value[0]).strip())
    return names


def _read_scores(base: Path, realigned: bool, problems: list[str]):
    """(file name, scores, orgs, std or None) from ``dmos_realigned.mat`` or ``dmos.mat``."""
    if realigned and (base / "dmos_realigned.mat").is_file():
        file, score_name, std_name = "dmos_realigned.mat", "dmos_new", "dmos_std"
    else:
        file, score_name, std_name = "dmos.mat", "dmos", None
    if not (base / file).is_file():
        also = " (nor dmos_realigned.mat)" if realigned else ""
        problems.append(f"{file}: no such file{also}")
        return None
    content = _load_mat(base / file, problems)
    if content is None:
        return None
    scores = _numeric(_vector(content, file, score_name, problems), file, score_name, problems)
    orgs = _numeric(_vector(content, file, "orgs", problems), file, "orgs", problems)
    std = None
    if std_name is not None:
        std = _numeric(
            _vector(content, file, std_name, problems, required=False), file, std_name, problems
        )
    if orgs is not None and not np.isin(orgs, (0, 1)).all():
        problems.append(f"{file}: orgs should hold only 0 and 1")
        orgs = None
    if scores is None or orgs is None:
        return None
    return file, score_name, scores, orgs, (std_name, std) if std is not None else None


def _offsets(
    infos: dict[str, dict[int, _Entry]], file: str, lengths: dict[str, int], problems: list[str]
) -> dict[str, int] | None:
    """Position of each type's img1 in the vectors, once the counts and lengths agree."""
    if len(set(lengths.values())) > 1:
        listing = ", ".join(f"{name} {length}" for name, length in lengths.items())
        problems.append(f"the .mat vectors differ in length: {listing}")
        return None
    length = next(iter(lengths.values()))
    counts = {kind: len(infos[kind]) for kind in LIVE_TYPES}
    listing = ", ".join(f"{kind} {count}" for kind, count in counts.items())
    if sum(counts.values()) != length:
        problems.append(
            f"the info.txt files list {sum(counts.values())} images ({listing}) but "
            f"{file} has {length} entries (ordered {', '.join(LIVE_TYPES)})"
        )
        return None
    if length == sum(RELEASE2_COUNTS.values()) and counts != RELEASE2_COUNTS:
        expected = ", ".join(f"{kind} {count}" for kind, count in RELEASE2_COUNTS.items())
        problems.append(f"the info.txt files list {listing}; LIVE release 2 has {expected}")
        return None
    offsets, start = {}, 0
    for kind in LIVE_TYPES:
        offsets[kind] = start
        start += counts[kind]
    return offsets


def _same_name(first: str, second: str) -> bool:
    def plain(name: str) -> str:
        name = name.strip().lower()
        return name[:-4] if name.endswith(".bmp") else name

    return plain(first) == plain(second)


@register_dataset("live", has_reference=True, choices={"subset": SUBSETS}, citation=LIVE_CITATION)
def live(
    *,
    root: str = "",
    subset: str = "gblur",
    realigned: bool = True,
    include_references: bool = False,
):
    """LIVE Image Quality Assessment Database release 2: distorted images with their DMOS.

    The layout, the sources it was verified from and the counting rule are in the module
    docstring. Each image is a candidate sample scored against its reference.

    Parameters
    ----------
    root : str
        The release folder (``databaserelease2``: ``refimgs/``, ``gblur/`` …, ``dmos.mat``,
        ``refnames_all.mat``); required.
    subset : str
        Distortion type: ``gblur`` (the thesis' table B.1), ``jp2k``, ``jpeg``, ``wn``,
        ``fastfading``, or ``all`` for the five in the release order.
    realigned : bool
        Use the realigned DMOS of ``dmos_realigned.mat`` (``dmos_new``, with ``dmos_std``) when
        that file is in ``root``; otherwise, or when False, the original ``dmos`` of ``dmos.mat``
        (which has no standard deviation).
    include_references : bool
        Keep the entries with ``orgs = 1`` (copies of the reference, DMOS ≈ 0), flagged
        ``meta["is_reference"]``. Off by default: they are not distorted, and the usual evaluation
        (Sheikh et al. 2006's 779 images, the thesis' table B.1) leaves them out.

    Returns
    -------
    list of Sample
        Id ``"<type>/img<i>"``, in the release order and by image number; ``sources`` empty,
        ``reference`` the reference image, ``meta["candidates"] = {"distorted": image}``.
        ``meta`` also has ``score`` (DMOS), ``score_std`` (realigned file only), ``score_file``,
        ``distortion`` (the type), ``parameter`` (third field of ``info.txt``, a float when
        numeric) and ``parameter_name`` (``bitrate``, ``sigma``, ``snr``), ``reference_name``,
        ``is_reference``, ``index`` (1-based position in the .mat vectors), ``distorted_file`` and
        ``reference_file``.

    Raises
    ------
    ParameterError
        ``root`` empty or ``subset`` unknown.
    InputError
        One error listing every problem (see the module docstring), separated by ``"; "``.
    """
    base = _root("live", root)
    if subset not in SUBSETS:
        raise ParameterError(f"live: subset must be one of {', '.join(SUBSETS)}, not {subset!r}")
    label = f"live {base}"
    problems: list[str] = []
    infos = {kind: _read_info(base, kind, problems) for kind in LIVE_TYPES}
    scores = _read_scores(base, realigned, problems)
    refnames = None
    if (base / "refnames_all.mat").is_file():
        content = _load_mat(base / "refnames_all.mat", problems)
        if content is not None:
            refnames = _names(
                _vector(content, "refnames_all.mat", "refnames_all", problems),
                "refnames_all.mat",
                problems,
            )
    else:
        problems.append("refnames_all.mat: no such file")
    if problems or scores is None or refnames is None:
        raise _fail(label, problems)

    file, score_name, dmos, orgs, std = scores
    lengths = {
        f"{file} {score_name}": len(dmos),
        f"{file} orgs": len(orgs),
        "refnames_all.mat refnames_all": len(refnames),
    }
    if std is not None:
        lengths[f"{file} {std[0]}"] = len(std[1])
    offsets = _offsets(infos, file, lengths, problems)
    if offsets is None:
        raise _fail(label, problems)

    selected = []  # (kind, image number, position in the vectors)
    for kind in LIVE_TYPES if subset == "all" else (subset,):
        for number, entry in sorted(infos[kind].items()):
            position = offsets[kind] + number - 1
            if orgs[position] == 1 and not include_references:
                continue
            if not _same_name(entry.reference, refnames[position]):
                problems.append(
                    f"{kind}/info.txt: img{number}.bmp is a version of {entry.reference} "
                    f"but refnames_all entry {position + 1} names {refnames[position]}"
                )
            if not math.isfinite(dmos[position]):
                problems.append(
                    f"{file}: {score_name} entry {position + 1} ({kind}/img{number}.bmp) "
                    f"is {dmos[position]}"
                )
            if std is not None and not (math.isfinite(std[1][position]) and std[1][position] >= 0):
                problems.append(
                    f"{file}: {std[0]} entry {position + 1} ({kind}/img{number}.bmp) "
                    f"is {std[1][position]}"
                )
            selected.append((kind, number, position))
    if problems:
        raise _fail(label, problems)

    images = _Images(problems)
    samples = []
    for kind, number, position in selected:
        entry = infos[kind][number]
        distorted = base / kind / entry.file
        reference = base / "refimgs" / refnames[position]
        pair = _pair(f"{kind}/img{number}", distorted, reference, images, base, problems)
        if pair is None or problems:
            continue
        (image, data_range), (truth, _) = pair
        meta = {"candidates": {CANDIDATE: image}, "score": float(dmos[position])}
        if std is not None:
            meta["score_std"] = float(std[1][position])
        meta.update(
            {
                "score_file": file,
                "distortion": kind,
                "parameter": entry.parameter,
                "parameter_name": PARAMETER_NAMES[kind],
                "reference_name": refnames[position],
                "is_reference": bool(orgs[position] == 1),
                "index": position + 1,
                "distorted_file": str(distorted),
                "reference_file": str(reference),
            }
        )
        samples.append(
            Sample(
                id=f"{kind}/img{number}",
                sources=[],
                reference=truth,
                data_range=data_range,
                meta=meta,
            )
        )
    if problems:
        raise _fail(label, problems)
    return samples


# ---------------------------------------------------------------------------------------------- CSV

CSV_COLUMNS = ("distorted", "reference", "score")
"""Required columns of :func:`subjective_csv`; ``std`` is optional."""

RESERVED_META = (
    "candidates",
    "score",
    "score_std",
    "reference_name",
    "is_reference",
    "line",
    "distorted_file",
    "reference_file",
)
"""Meta keys the loader sets, so not available as names of extra columns."""


def _score(text: str, what: str, where: str, problems: list[str], non_negative: bool = False):
    text = text.strip()
    if not text:
        problems.append(f"{where}: no {what}")
        return None
    try:
        value = float(text)
    except ValueError:
        problems.append(f"{where}: {what} {text!r} is not a number")
        return None
    if not math.isfinite(value):
        problems.append(f"{where}: {what} is {text} (not a finite number)")
        return None
    if non_negative and value < 0:
        problems.append(f"{where}: {what} {text} is negative")
        return None
    return value


def check_csv(params: Mapping[str, Any]) -> None:
    """A CSV file is named, and exists when the root does (the registered check).

    The root itself is the suite's to check (``fusebench validate`` names a missing one).
    """
    if not params["file"]:
        raise ParameterError("subjective_csv: file is required (the CSV, relative to root)")
    base = Path(params["root"]).expanduser()
    if params["root"] and base.is_dir() and not (base / params["file"]).is_file():
        raise InputError(f"subjective_csv {base / params['file']}: no such file")


@register_dataset("subjective_csv", has_reference=True, check=check_csv)
def subjective_csv(*, root: str = "", file: str = "scores.csv"):
    """Distorted images with subjective scores listed in a CSV (distorted, reference, score[, std]).

    Parameters
    ----------
    root : str
        The folder the image paths are relative to (absolute paths are taken as they are);
        required.
    file : str
        The CSV file, relative to ``root``: comma-separated, UTF-8 (a byte-order mark is
        ignored), a header row naming the columns ``distorted``, ``reference``, ``score`` and
        optionally ``std`` (exact names, surrounding spaces ignored). Any other column is kept in
        each sample's ``meta`` under its name, as text (so a ``distortion`` column becomes
        ``meta["distortion"]``, as in ``live``). Blank rows are skipped.

    Returns
    -------
    list of Sample
        One per row, in file order; id = the ``distorted`` path as written; ``sources`` empty,
        ``reference`` the reference image, ``meta["candidates"] = {"distorted": image}``, and
        ``meta`` with ``score``, ``score_std`` (with a ``std`` column), ``reference_name`` (the
        ``reference`` path as written), ``is_reference`` (both paths name one file), ``line`` (of
        the CSV), ``distorted_file``, ``reference_file`` and the extra columns.

    Raises
    ------
    ParameterError
        ``root`` or ``file`` empty.
    InputError
        A CSV that cannot be read, or one error listing every problem, separated by ``"; "``:
        missing or repeated columns, extra columns named like the loader's meta keys, rows with
        the wrong number of fields, empty paths, a distorted path listed twice, scores or
        standard deviations that are not finite numbers (or negative, for ``std``), missing or
        unreadable images, and sizes or data ranges that differ between an image and its
        reference. Each image file is read (and reported) once.
    """
    base = _root("subjective_csv", root)
    if not file:
        raise ParameterError("subjective_csv: file is required (the CSV, relative to root)")
    path = base / file
    label = f"subjective_csv {path}"
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{label}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"{label}: cannot read ({getattr(exc, 'strerror', None) or exc})"
        ) from None
    reader = csv.reader(io.StringIO(text))
    try:
        rows = [(reader.line_num, row) for row in reader]
    except csv.Error as exc:
        raise InputError(f"{label}: not a valid CSV file (line {reader.line_num}: {exc})") from None
    rows = [(line, row) for line, row in rows if any(cell.strip() for cell in row)]
    if not rows:
        raise InputError(
            f"{label}: the file is empty (a header row distorted,reference,score is needed)"
        )

    problems: list[str] = []
    header = [name.strip() for name in rows[0][1]]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        problems.append(f"column(s) {', '.join(map(repr, repeated))} appear more than once")
    missing = [name for name in CSV_COLUMNS if name not in header]
    if missing:
        problems.append(
            f"missing column(s) {', '.join(missing)} (the header has "
            f"{', '.join(map(repr, header))}; needed: distorted, reference, score, "
            "optionally std)"
        )
    column = {name: header.index(name) for name in header}
    extras = [name for name in dict.fromkeys(header) if name not in CSV_COLUMNS + ("std",)]
    clashes = [name for name in extras if name in RESERVED_META or not name]
    if clashes:
        problems.append(
            f"extra column name(s) {', '.join(map(repr, clashes))} are reserved "
            f"(empty, or one of {', '.join(RESERVED_META)})"
        )
    if len(rows) == 1:
        problems.append("no data rows after the header")

    images = _Images(problems)
    first_line: dict[Path, int] = {}
    samples = []
    for line, row in rows[1:]:
        where = f"line {line}"
        if len(row) != len(header):
            problems.append(f"{where}: {len(row)} fields, the header has {len(header)}")
            continue
        cells = {name: row[index].strip() for name, index in column.items()}
        paths = {}
        for role in ("distorted", "reference"):
            if role in cells:
                if cells[role]:
                    paths[role] = base / cells[role]
                else:
                    problems.append(f"{where}: no {role} path")
        score = _score(cells["score"], "score", where, problems) if "score" in cells else None
        std = (
            _score(cells["std"], "std", where, problems, non_negative=True)
            if "std" in cells
            else None
        )
        distorted = paths.get("distorted")
        if distorted is not None:
            if distorted in first_line:
                problems.append(
                    f"{where}: {cells['distorted']} is already listed on line "
                    f"{first_line[distorted]}"
                )
                continue
            first_line[distorted] = line
        if len(paths) < 2:
            for found in paths.values():
                images.get(found)  # still report a missing or unreadable file
            continue
        pair = _pair(
            cells["distorted"], paths["distorted"], paths["reference"], images, base, problems
        )
        if pair is None or problems:
            continue
        (image, data_range), (truth, _) = pair
        meta: dict[str, Any] = {"candidates": {CANDIDATE: image}, "score": score}
        if std is not None:
            meta["score_std"] = std
        meta.update(
            {
                "reference_name": cells["reference"],
                "is_reference": paths["distorted"].resolve() == paths["reference"].resolve(),
                "line": line,
                "distorted_file": str(paths["distorted"]),
                "reference_file": str(paths["reference"]),
            }
        )
        meta.update({name: cells[name] for name in extras})
        samples.append(
            Sample(
                id=Path(cells["distorted"]).as_posix(),
                sources=[],
                reference=truth,
                data_range=data_range,
                meta=meta,
            )
        )
    if problems:
        raise _fail(label, problems)
    return samples
