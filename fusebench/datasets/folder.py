"""``folder``: samples read from image files in a folder, paired by file name.

Each source role is a glob pattern relative to ``root`` (``"ir/*.png"``, ``"*_A.*"``); files of
different patterns belong to one sample when they have the same *sample key*.

Patterns
    Components are separated by ``/``. ``*`` matches any run of characters within one component,
    ``?`` one character and ``[...]`` one character of a set (``[!...]`` outside it). As in the
    shell, a wildcard does not match a leading ``.``, so hidden files are never picked up. ``**``
    (any depth) is not supported; use one ``*`` per directory level.

Sample key
    The key is made of what the *capturing* stars matched, in order, joined by ``/``:

    - the ``*`` of each directory component (at most one per component);
    - the ``*`` of the file name outside its extension (at most one). The extension is what follows
      the file name's last literal ``.``; stars there only match (``*_A.*`` pairs ``x_A.jpg`` with
      ``x_B.bmp`` as key ``x``).

    ``?`` and ``[...]`` only match, and a capturing star matches at least one character (as long as
    possible). A key component equal to the one before it is dropped, so the layout
    ``<name>/<name>_A.jpg`` matched by ``*/*_A.*`` gives the key ``<name>``. Examples:
    ``ir/0001.png`` by ``ir/*.png`` → ``0001``; ``lytro-01_A.jpg`` by ``*_A.*`` → ``lytro-01``;
    ``day/ir/07.png`` by ``*/ir/*.png`` → ``day/07``; ``scene3/far.png`` by ``*/far.png`` →
    ``scene3``. A pattern needs at least one capturing star.

The folder is listed when the loader is called, and each sample's files are read as the sample is
taken (:class:`~fusebench.datasets.listed.ListedSamples`: a worker reads its samples alone).
Problems are collected over the whole folder (every matched file is read) and raised together,
after the samples without a problem, as one :class:`~fusebench.errors.SampleProblems` (an
:class:`~fusebench.errors.InputError`), which also says which samples have problems; no sample is
dropped silently (a suite may leave the rejected ones out: ``exclude``, ``skip_invalid``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..color import luminance
from ..errors import ImageReadError, InputError, ParameterError
from ..images import read_image
from ..registry import register_dataset
from .listed import ListedSamples
from .problems import Problems
from .sample import Sample


@dataclass(frozen=True)
class _Component:
    """One ``/``-separated piece of a pattern; ``regex`` is None for a literal name."""

    text: str
    regex: re.Pattern | None


@dataclass(frozen=True)
class _Pattern:
    """A parsed glob pattern: its text and its components."""

    text: str
    components: tuple[_Component, ...]


def glob_tokens(text: str) -> list[tuple[str, str]]:
    """Split a component into ``("*", _)``, ``("?", _)``, ``("[]", set)`` and ``("lit", char)``."""
    tokens, i = [], 0
    while i < len(text):
        char = text[i]
        if char == "[":
            end = i + 1
            end += text.startswith("!", end)
            end += text.startswith("]", end)  # a leading "]" belongs to the set, as in fnmatch
            end = text.find("]", end)
            if end > 0:
                tokens.append(("[]", text[i + 1 : end]))
                i = end + 1
                continue
        tokens.append((char, char) if char in "*?" else ("lit", char))
        i += 1
    return tokens


def set_regex(body: str) -> str:
    """The regex of a glob set ``[...]`` (``[!...]`` negated) from its body."""
    negate = body.startswith("!")
    body = body[negate:]
    # escape everything but "-" so that ranges keep working and regex set syntax cannot leak in
    return "[" + "^" * negate + "".join(c if c == "-" else re.escape(c) for c in body) + "]"


def _compile(text: str, file_name: bool, where: str, problems: list[str]) -> tuple[_Component, int]:
    """The component and its number of capturing stars; syntax problems go to ``problems``."""
    tokens = glob_tokens(text)
    if all(kind == "lit" for kind, _ in tokens):
        return _Component(text, None), 0
    dots = [i for i, token in enumerate(tokens) if token == ("lit", ".")]
    extension = dots[-1] if file_name and dots else len(tokens)
    captures = sum(kind == "*" for kind, _ in tokens[:extension])
    if captures > 1:
        part = "the file name (outside the extension)" if file_name else f"directory {text!r}"
        problems.append(f"{where}: more than one * in {part}; the sample key would be ambiguous")
    pieces = []
    for i, (kind, value) in enumerate(tokens):
        if kind == "*":
            pieces.append("(.+)" if i < extension else ".*")
        elif kind == "?":
            pieces.append(".")
        elif kind == "[]":
            pieces.append(set_regex(value))
        else:
            pieces.append(re.escape(value))
    return _Component(text, re.compile("".join(pieces), re.DOTALL)), captures


def _parse(text: str, problems: list[str]) -> _Pattern:
    where = f"pattern {text!r}"
    if not text:
        problems.append("empty pattern")
        return _Pattern(text, ())
    parts = text.split("/")
    if "" in parts or "**" in parts:
        problems.append(
            f"{where}: must be relative to root, with no empty component or ** "
            "(use one * per directory level)"
        )
        return _Pattern(text, ())
    compiled = [
        _compile(part, i == len(parts) - 1, where, problems) for i, part in enumerate(parts)
    ]
    if not any(captures for _, captures in compiled):
        problems.append(f"{where}: needs a * outside the file extension to name the sample")
    return _Pattern(text, tuple(component for component, _ in compiled))


def _key(captures: tuple[str, ...]) -> str:
    kept = [part for i, part in enumerate(captures) if i == 0 or part != captures[i - 1]]
    return "/".join(kept)


def _match(base: Path, pattern: _Pattern, problems: Problems) -> dict[str, Path]:
    """Key → file for one pattern; a key matched by several files is a problem of that key."""
    found: list[tuple[tuple[str, ...], Path]] = [((), base)]
    for depth, component in enumerate(pattern.components):
        is_last = depth == len(pattern.components) - 1
        step = []
        for captures, directory in found:
            if component.regex is None:
                candidates = [(directory / component.text, ())]
            else:
                try:
                    entries = sorted(os.listdir(directory))
                except OSError as exc:
                    problems.append(f"cannot list {directory} ({exc.strerror or exc})")
                    continue
                hidden_ok = component.text.startswith(".")
                candidates = [
                    (directory / name, match.groups())
                    for name in entries
                    if (hidden_ok or not name.startswith("."))
                    and (match := component.regex.fullmatch(name))
                ]
            step.extend(
                (captures + groups, path)
                for path, groups in candidates
                if (path.is_file() if is_last else path.is_dir())
            )
        found = step
    if not found:
        problems.append(f"{pattern.text} matches no file")
    by_key: dict[str, list[Path]] = {}
    for captures, path in found:
        by_key.setdefault(_key(captures), []).append(path)
    for key, paths in sorted(by_key.items()):
        if len(paths) > 1:
            listing = ", ".join(show_path(base, path) for path in sorted(paths))
            problems.add(f"ambiguous: {key} has {listing} for {pattern.text}", sample=key)
    return {key: paths[0] for key, paths in by_key.items()}


def show_path(base: Path, path: Path) -> str:
    """``path`` relative to ``base``, with forward slashes, for messages."""
    return path.relative_to(base).as_posix()


def _role_names(sources: tuple[str, ...], names: tuple[str, ...]) -> tuple[str, ...]:
    if names:
        if len(names) != len(sources):
            raise ParameterError(f"folder: {len(names)} names for {len(sources)} source patterns")
        if len(set(names)) != len(names) or not all(names):
            raise ParameterError(f"folder: names must be distinct and non-empty, got {names!r}")
        return names
    derived = []
    for i, pattern in enumerate(sources):
        first, _, rest = pattern.partition("/")
        is_directory = bool(rest) and all(kind == "lit" for kind, _ in glob_tokens(first))
        derived.append(first if is_directory else f"source{i + 1}")
    # a clash ("a/x/*.png", "a/y/*.png") falls back to numbered roles for all, never a mix
    return (
        tuple(derived)
        if len(set(derived)) == len(derived)
        else tuple(f"source{i + 1}" for i in range(len(sources)))
    )


def _patterns(
    sources: Any, reference: str, mask: str, names: Any
) -> tuple[tuple[str, ...], tuple[str, ...], list[str], list[_Pattern]]:
    """The source patterns, their role names, and every pattern's role and parsed form.

    Raises
    ------
    ParameterError
        Fewer than two source patterns, ``names`` of the wrong length, a pattern's syntax.
    """
    sources = (sources,) if isinstance(sources, str) else tuple(sources)
    names = (names,) if isinstance(names, str) else tuple(names)
    if len(sources) < 2:
        raise ParameterError(f"folder: sources needs two or more glob patterns, got {sources!r}")
    names = _role_names(sources, names)
    syntax: list[str] = []
    extras = [(role, text) for role, text in (("reference", reference), ("mask", mask)) if text]
    roles = ["source"] * len(sources) + [role for role, _ in extras]
    patterns = [_parse(text, syntax) for text in sources + tuple(text for _, text in extras)]
    if syntax:
        raise ParameterError("folder: " + "; ".join(syntax))
    return sources, names, roles, patterns


def check_patterns(params: Mapping[str, Any]) -> None:
    """The patterns and names, checked before the folder is listed (the registered check)."""
    _patterns(params["sources"], params["reference"], params["mask"], params["names"])


@register_dataset("folder", has_reference=False, check=check_patterns)
def folder(
    *, root: str = "", sources: tuple = (), reference: str = "", mask: str = "", names: tuple = ()
):
    """Image files from a folder, paired across glob patterns by name; optional reference and mask.

    The registry's ``has_reference`` is False because it depends on the parameters: samples carry
    a reference exactly when ``reference`` is given, and the runner looks at each sample's
    reference, so reference metrics score them then. The sample key is defined in the module
    docstring (``ir/0001.png`` by ``ir/*.png`` and ``vi/0001.png`` by ``vi/*.png`` → ``0001``).

    Parameters
    ----------
    root : str
        The folder; required.
    sources : tuple of str
        Two or more glob patterns relative to ``root``, one per source role, such as
        ``("ir/*.png", "vi/*.png")``, ``("*_A.*", "*_B.*")`` or ``("*/*_A.*", "*/*_B.*")``.
    reference : str
        Glob pattern of the ground-truth images, keyed like the sources; when given, every sample
        must have one.
    mask : str
        Glob pattern of ground-truth target masks (the warm targets, a concealed weapon), keyed
        like the sources; when given, every sample must have one, of the sources' size. Pixels
        above half the mask file's data range (the luminance of a colour file) are the target:
        ``meta["target_mask"]``, which the target metrics and the concealed-weapon tables use.
    names : tuple of str
        Role names, one per pattern. Default: each pattern's first component when it is a literal
        directory (``"ir"``), else ``source1``, ``source2`` …; numbered for all when those clash.

    Returns
    -------
    ListedSamples
        One sample per key, sorted by key (plain string order), each read as it is taken (the
        folder is listed at once); the id is the key. Images are as
        :func:`~fusebench.images.read_image` gives them (grey or colour, native scale);
        ``meta["source_files"]`` (and ``meta["reference_file"]``, ``meta["mask_file"]``) hold
        the paths.

    Raises
    ------
    ParameterError
        ``root`` empty, fewer than two patterns, a pattern without a capturing star or with more
        than one in a component, ``names`` of the wrong length.
    InputError
        A root that is no directory (at once). Else, once the samples without a problem are
        taken, one :class:`~fusebench.errors.SampleProblems` (an InputError) listing every
        problem, separated by ``"; "``, and the samples it rejects: a
        pattern matching no file, a key matched by several files of one pattern, a key missing
        from some patterns (``missing partner: 0002 has ir/0002.png but no match for vi/*.png``)
        or from the reference or mask, unreadable files, and sizes (H × W) or data ranges (the
        mask's aside) that differ within a sample.
    """
    return folder_layout(root, sources, reference, mask, names).samples()


def folder_layout(
    root: str, sources: Any, reference: str = "", mask: str = "", names: Any = ()
) -> FolderLayout:
    """The folder listed by the patterns, nothing read yet (:func:`folder`'s parameters)."""
    if not root:
        raise ParameterError("folder: root is required (the folder holding the images)")
    sources, names, roles, patterns = _patterns(sources, reference, mask, names)
    base = Path(root).expanduser()
    if not base.is_dir():
        raise InputError(f"folder: root {base} does not exist or is not a directory")
    listed = Problems()
    matches = [_match(base, pattern, listed) for pattern in patterns]
    return FolderLayout(base, patterns, roles, names, len(sources), matches, listed)


@dataclass(frozen=True)
class FolderLayout:
    """What listing a folder found: every pattern's files by sample key, and the roles.

    ``listed`` holds the problems of listing (a pattern matching no file, a key matched by several
    files of one pattern); the files are read by :meth:`read`, one sample at a time.
    """

    base: Path
    patterns: list[_Pattern]
    roles: list[str]  # "source", "reference" or "mask", one per pattern
    names: tuple[str, ...]
    source_count: int
    matches: list[dict[str, Path]]
    listed: Problems

    def samples(self) -> ListedSamples:
        """The samples of every key, sorted by key."""
        keys = sorted(set().union(*self.matches))
        return ListedSamples(keys, self.read, "folder", str(self.base), self.listed)

    def read(self, key: str, problems: Problems) -> Sample | None:
        """The sample of ``key``, or None having added its problems (every file is read)."""
        files = [found.get(key) for found in self.matches]
        read: dict[Path, tuple[np.ndarray, float] | None] = {}
        found = _check_sample(key, files, self.patterns, self.roles, self.base, self.matches, read)
        problems.extend(found, key)
        if found or problems.general or problems.rejects(key):
            return None
        count = self.source_count
        images = [read[path] for path in files[:count]]
        extra = dict(zip(self.roles[count:], files[count:]))
        meta: dict[str, Any] = {"source_files": tuple(str(path) for path in files[:count])}
        if "reference" in extra:
            meta["reference_file"] = str(extra["reference"])
        if "mask" in extra:
            image, data_range = read[extra["mask"]]
            meta["mask_file"] = str(extra["mask"])
            meta["target_mask"] = luminance(image) > data_range / 2
        return Sample(
            id=key,
            sources=[image for image, _ in images],
            reference=read[extra["reference"]][0] if "reference" in extra else None,
            data_range=images[0][1],
            source_names=self.names,
            meta=meta,
        )


def _check_sample(
    key: str,
    files: list[Path | None],
    patterns: list[_Pattern],
    roles: list[str],
    base: Path,
    matches: list[dict[str, Path]],
    read: dict[Path, tuple[np.ndarray, float] | None],
) -> list[str]:
    """Problems of one key's files; ``roles`` names each pattern's (source, reference, mask).

    Every file is read once into ``read`` (None when unreadable).
    """
    problems = []
    paths = [path for path in files if path is not None]
    # a pattern matching nothing is reported once, not as a missing partner of every key
    lacking = [i for i, (path, found) in enumerate(zip(files, matches)) if path is None and found]
    if lacking:
        has = ", ".join(show_path(base, path) for path in paths)
        missing = {roles[i] for i in lacking}
        kind = (
            f"missing {missing.pop()}"
            if missing in ({"reference"}, {"mask"})
            else "missing partner"
        )
        wanted = ", ".join(patterns[i].text for i in lacking)
        problems.append(f"{kind}: {key} has {has} but no match for {wanted}")
    for i, path in enumerate(paths):
        if path in paths[:i]:
            problems.append(f"{key}: {show_path(base, path)} is matched by two patterns")
    # a mask has the sources' size but may be stored at another bit depth
    images = [path for path, role in zip(files, roles) if path is not None and role != "mask"]
    problems += check_files(key, images, base, read)
    masks = [path for path, role in zip(files, roles) if path is not None and role == "mask"]
    if masks and not problems:
        problems += [
            problem
            for problem in check_files(key, images[:1] + masks, base, read)
            if not problem.startswith("data range mismatch")
        ]
    return problems


def check_files(
    key: str, paths: list[Path], base: Path, read: dict[Path, tuple[np.ndarray, float] | None]
) -> list[str]:
    """Problems of reading one sample's files: unreadable ones, sizes or data ranges that differ.

    Every file is read once into ``read`` (None when unreadable); paths are shown relative to
    ``base``.
    """
    problems = []
    readable = []
    for path in dict.fromkeys(paths):
        if path not in read:
            try:
                read[path] = read_image(path)
            except ImageReadError as exc:
                read[path] = None
                problems.append(str(exc))
        if read[path] is not None:
            readable.append((path, *read[path]))
    if len({image.shape[:2] for _, image, _ in readable}) > 1:
        listing = ", ".join(
            f"{show_path(base, path)} {image.shape[0]}×{image.shape[1]}"
            for path, image, _ in readable
        )
        problems.append(f"size mismatch in {key}: {listing}")
    if len({data_range for _, _, data_range in readable}) > 1:
        listing = ", ".join(
            f"{show_path(base, path)} {data_range:g}" for path, _, data_range in readable
        )
        problems.append(f"data range mismatch in {key}: {listing}")
    return problems
