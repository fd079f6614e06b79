"""Fused images that fusebench did not make: published methods' results, a network's outputs.

A *results pattern* names, for every sample of a dataset, the file of one or several methods::

    VIFB/output/fused_images/{id}_{method}.jpg     # {method} becomes each column's label
    runs/mynet/{id}.*                              # one method, labelled by the caller

Placeholders
    ``{id}`` (required, once) is the sample id; an id with slashes (``FEL/Duine/7404``) spans
    folders. ``{method}`` (at most once) is the method's label and matches within one path
    component. ``{root}`` (only at the start) is the dataset's root folder, so that one ``--root``
    moves sources and results together.
Wildcards
    ``*``, ``?`` and ``[...]`` match within one path component, as in the ``folder`` dataset's
    patterns (an extension may be a glob: ``{id}.*``); they only match, they name nothing.

Matching knows the sample ids, so a file is matched to the longest id that fits: with samples
``walking`` and ``walking2``, ``walking2_ADF.jpg`` is method ``ADF`` of ``walking2``, never method
``2_ADF`` of ``walking``; method names may hold underscores (``DCT_Corr``). Hidden files (a leading
``.``) are never taken. Files that have the pattern's shape but no sample's id are reported as
*stray*, samples without a method's file as *missing*, and a sample with two files for one method
(``x_M.jpg`` beside ``x_M.png``) as *ambiguous*; nothing is dropped silently.

Files are read where they are, never copied: :func:`file_hash` (SHA-256 of the bytes) names a
result in the run store, so a re-saved file is scored again and an untouched one never is.
"""

from __future__ import annotations

import hashlib
import os
import re
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ImageReadError, InputError, ParameterError, first_of
from .folder import glob_tokens, set_regex
from .sample import Sample

PLACEHOLDER = re.compile(r"\{([^{}]*)\}")
PLACEHOLDERS = ("id", "method", "root")
WILDCARDS = "*?["


@dataclass(frozen=True)
class ResultsPattern:
    """A parsed results pattern.

    Attributes
    ----------
    text : str
        As given.
    label : str or None
        The fixed label of a pattern without ``{method}``.
    uses_root : bool
        The pattern starts with ``{root}``.
    """

    text: str
    label: str | None
    uses_root: bool

    @property
    def has_method(self) -> bool:
        """True when the pattern has a ``{method}`` placeholder."""
        return "{method}" in self.text

    def resolve(self, base: Path, root: str | None = None) -> Path:
        """The pattern as an absolute path: ``{root}`` replaced, relative to ``base``."""
        text = self.text
        if self.uses_root:
            if not root:
                raise ParameterError(
                    f"results {self.text!r}: {{root}} needs a dataset with a root folder"
                )
            text = str(root).rstrip("/") + text[len("{root}") :]
        path = Path(text).expanduser()
        return path if path.is_absolute() else Path(base, path).absolute()


def parse_pattern(text: object, label: object = None) -> ResultsPattern:
    """Check a results pattern and its label.

    Raises
    ------
    ParameterError
        Every problem of the pattern in one message: empty, unknown or repeated placeholders,
        no ``{id}``, ``{root}`` elsewhere than at the start, ``**``, a label together with
        ``{method}`` or neither of them.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f"results pattern must be a non-empty string, got {text!r}")
    problems = []
    names = PLACEHOLDER.findall(text)
    unknown = sorted({name for name in names if name not in PLACEHOLDERS})
    if unknown:
        problems.append(
            f"unknown placeholder(s) {', '.join('{' + n + '}' for n in unknown)} "
            f"(valid: {{id}}, {{method}}, {{root}})"
        )
    if "{" in PLACEHOLDER.sub("", text) or "}" in PLACEHOLDER.sub("", text):
        problems.append("unbalanced { or }")
    if names.count("id") != 1:
        problems.append("needs {id} exactly once (where the sample id goes)")
    if names.count("method") > 1:
        problems.append("{method} may appear once")
    if "{root}" in text[len("{root}") :] or (names.count("root") and not text.startswith("{root}")):
        problems.append("{root} may only start the pattern")
    if "**" in text:
        problems.append("** is not supported (use one * per folder level)")
    has_method = "method" in names
    if label is not None and (not isinstance(label, str) or not label.strip()):
        problems.append(f"label must be a non-empty string, got {label!r}")
    elif has_method and label is not None:
        problems.append("give either {method} in the pattern or a fixed label, not both")
    elif not has_method and label is None:
        problems.append('a pattern without {method} needs a label (label = "MyNet")')
    if problems:
        raise ParameterError(f"results pattern {text!r}: " + "; ".join(problems))
    return ResultsPattern(
        text, label if isinstance(label, str) else None, text.startswith("{root}")
    )


@dataclass
class ResultsFound:
    """What a results pattern found for a set of samples.

    Attributes
    ----------
    pattern : ResultsPattern
    path : Path
        The resolved pattern (absolute, ``{root}`` replaced).
    files : dict
        Sample id → label → file, for the samples given, in the samples' order.
    labels : list of str
        Every label found (fixed label or the ``{method}`` values), sorted.
    missing : dict
        Label → sample ids without a file for it.
    stray : list of Path
        Files of the pattern's shape that match no sample id.
    ambiguous : list of (str, str, list of Path)
        Sample id, label and the files that compete for it (none of them is taken).
    """

    pattern: ResultsPattern
    path: Path
    files: dict[str, dict[str, Path]] = field(default_factory=dict)
    labels: list[str] = field(default_factory=list)
    missing: dict[str, list[str]] = field(default_factory=dict)
    stray: list[Path] = field(default_factory=list)
    ambiguous: list[tuple[str, str, list[Path]]] = field(default_factory=list)

    @property
    def count(self) -> int:
        """Files taken."""
        return sum(len(by_label) for by_label in self.files.values())

    def coverage(self, total: int) -> list[tuple[str, int, int]]:
        """(label, samples with a file, ``total``) of each label."""
        return [(label, total - len(self.missing.get(label, ())), total) for label in self.labels]

    def problems(self) -> list[str]:
        """Every problem, one line each, with paths."""
        lines = []
        if not self.labels:
            lines.append(f"{self.path}: matches no result file")
        for label, samples in self.missing.items():
            lines.append(
                f"{label}: no file for {len(samples)} sample(s): {first_of(list(samples))}"
            )
        for sample, label, paths in self.ambiguous:
            lines.append(
                f"{label}: sample {sample} has several files "
                f"({', '.join(map(str, paths))}); none is taken"
            )
        if self.stray:
            lines.append(
                f"{len(self.stray)} file(s) match no sample: "
                f"{first_of([str(p) for p in self.stray])}"
            )
        return lines


def find_results(
    sample_ids: Iterable[str],
    pattern: ResultsPattern,
    *,
    base: str | Path = ".",
    root: str | None = None,
) -> ResultsFound:
    """The result files of ``pattern`` for the given sample ids.

    Parameters
    ----------
    sample_ids : iterable of str
    pattern : ResultsPattern
        From :func:`parse_pattern`.
    base : str or Path
        Folder a relative pattern is relative to (a suite's folder).
    root : str, optional
        The dataset's root, for ``{root}``.

    Returns
    -------
    ResultsFound
        Problems are collected in it, not raised (see :meth:`ResultsFound.problems`).
    """
    ids = list(dict.fromkeys(sample_ids))
    path = pattern.resolve(Path(base), root)
    found = ResultsFound(pattern, path)
    folder, remainder = split_static(path)
    if not folder.is_dir():
        return found
    depth = remainder.count("/") + max((sample.count("/") for sample in ids), default=0)
    specific = _regex(remainder, ids)
    shape = _regex(remainder, None)
    matched: dict[tuple[str, str], list[Path]] = {}
    for relative in _files(folder, depth):
        match = specific.fullmatch(relative) if ids else None
        if match:
            label = match["method"] if pattern.has_method else pattern.label
            matched.setdefault((match["id"], label), []).append(folder / relative)
        elif shape.fullmatch(relative):
            found.stray.append(folder / relative)
    found.labels = sorted({label for _, label in matched})
    position = {sample: index for index, sample in enumerate(ids)}
    for (sample, label), paths in sorted(matched.items(), key=lambda item: position[item[0][0]]):
        if len(paths) > 1:
            found.ambiguous.append((sample, label, sorted(paths)))
        else:
            found.files.setdefault(sample, {})[label] = paths[0]
    for label in found.labels:
        absent = [sample for sample in ids if label not in found.files.get(sample, {})]
        if absent:
            found.missing[label] = absent
    found.stray.sort()
    return found


def split_static(path: Path) -> tuple[Path, str]:
    """(the folder before the first component with a placeholder or wildcard, the rest)."""
    parts = path.parts
    for index, part in enumerate(parts):
        if "{" in part or any(char in part for char in WILDCARDS):
            return Path(*parts[:index]), "/".join(parts[index:])
    return path.parent, path.name  # no placeholder at all cannot pass parse_pattern


def _regex(remainder: str, ids: Sequence[str] | None) -> re.Pattern:
    """The remainder of a pattern as a regex over '/'-joined relative paths.

    ``ids`` given: ``{id}`` is one of them, the longest first (so that the longest id that fits
    wins); None: any non-empty text (the pattern's shape, to find stray files).
    """
    pieces = []
    for index, text in enumerate(PLACEHOLDER.split(remainder)):
        if index % 2:  # a placeholder's name
            if text == "id":
                alternatives = sorted(ids, key=len, reverse=True) if ids is not None else None
                pieces.append(
                    "(?P<id>"
                    + ("|".join(map(re.escape, alternatives)) if alternatives else ".+")
                    + ")"
                )
            else:
                pieces.append("(?P<method>[^/]+)")
            continue
        for kind, value in glob_tokens(text):
            if kind == "*":
                pieces.append("[^/]*")
            elif kind == "?":
                pieces.append("[^/]")
            elif kind == "[]":
                pieces.append(set_regex(value))
            else:
                pieces.append(re.escape(value))
    return re.compile("".join(pieces), re.DOTALL)


def _files(folder: Path, depth: int) -> list[str]:
    """Relative '/'-joined paths of the files at most ``depth`` folders below ``folder``.

    Hidden names are left out.
    """
    listed = []
    for directory, subdirectories, names in os.walk(folder):
        relative = Path(directory).relative_to(folder)
        level = len(relative.parts)
        subdirectories[:] = (
            sorted(d for d in subdirectories if not d.startswith(".")) if level < depth else []
        )
        prefix = "" if level == 0 else relative.as_posix() + "/"
        listed += [prefix + name for name in sorted(names) if not name.startswith(".")]
    return listed


def file_hash(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes: what names a result image in the run store."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_result(path: str | os.PathLike, sample: Sample) -> np.ndarray:
    """A result file as an image of ``sample``, checked against its size and data range.

    Channels are kept as stored.

    Raises
    ------
    ImageReadError
        The file does not decode.
    InputError
        Its size or bit depth differs from the sample's.
    """
    from ..images import read_image

    image, data_range = read_image(path, keep_channels=True)
    like = sample.sources[0] if sample.sources else sample.reference
    if like is not None and image.shape[:2] != like.shape[:2]:
        raise InputError(
            f"{path}: {image.shape[1]}×{image.shape[0]} pixels, the sources are "
            f"{like.shape[1]}×{like.shape[0]}"
        )
    if data_range != sample.data_range:
        raise InputError(
            f"{path}: data range {data_range:g}, the sources' is {sample.data_range:g}"
        )
    return image


def probe_result(path: str | os.PathLike, size: tuple[int, int] | None) -> str | None:
    """What is wrong with a result file, from its header alone (None: nothing seen).

    Catches files that do not open as images and sizes that differ from the sample's (``size``,
    H × W of its sources; None: not checked) before any pixel is decoded; a file damaged further
    in fails when its task reads it.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            width, height = image.size
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        return f"{path}: not an image file ({' '.join(str(exc).split()) or type(exc).__name__})"
    if size is not None and (height, width) != size:
        return f"{path}: {width}×{height} pixels, the sources are {size[1]}×{size[0]}"
    return None


def load_results(
    samples: Sequence[Sample],
    pattern: str,
    label: str | None = None,
    *,
    base: str | Path = ".",
    root: str | None = None,
    strict: bool = True,
) -> dict[str, dict[str, np.ndarray]]:
    """Read the result images of a pattern for some samples, to score them in Python.

    Parameters
    ----------
    samples : sequence of Sample
        E.g. ``fusebench.load_dataset("vifb", root=...)``.
    pattern : str
        A results pattern (module docstring): ``"fused_images/{id}_{method}.jpg"``.
    label : str, optional
        The label of a pattern without ``{method}``.
    base : str or Path
        Folder a relative pattern is relative to (default: the current directory).
    root : str, optional
        What ``{root}`` stands for.
    strict : bool
        True: any problem (missing, stray or ambiguous files, a file that does not decode or
        differs in size from its sample) raises one :class:`InputError` listing them all.
        False: each problem is a warning and the files concerned are left out.

    Returns
    -------
    dict
        Sample id → label → image (float64, channels as stored, so that
        ``fusebench.score(..., colour="per-channel")`` sees what MATLAB's ``imread`` sees), for
        the samples that have at least one result.

    Examples
    --------
    >>> import fusebench
    >>> samples = fusebench.load_dataset("vifb", root="VIFB/input")       # doctest: +SKIP
    >>> fused = fusebench.load_results(samples, "VIFB/output/fused_images/{id}_{method}.jpg")
    ... # doctest: +SKIP
    >>> sample = samples[0]                                                # doctest: +SKIP
    >>> fusebench.score("qabf:hong2007", fused[sample.id]["ADF"], sources=sample.sources,
    ...                 colour="per-channel")                              # doctest: +SKIP
    """
    found = find_results(
        [s.id for s in samples], parse_pattern(pattern, label), base=base, root=root
    )
    problems = found.problems()
    images: dict[str, dict[str, np.ndarray]] = {}
    for sample in samples:
        for name, path in found.files.get(sample.id, {}).items():
            try:
                images.setdefault(sample.id, {})[name] = read_result(path, sample)
            except (ImageReadError, InputError) as exc:
                problems.append(str(exc))
    if problems and strict:
        raise InputError(f"results {pattern!r}: {len(problems)} problem(s): " + "; ".join(problems))
    for problem in problems:
        warnings.warn(f"results {pattern!r}: {problem}", stacklevel=2)
    return images
