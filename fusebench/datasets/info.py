"""A plain-text summary of what a dataset yields, or of the problems that stop it loading.

Backs ``fusebench datasets info NAME --root PATH [--param k=v]``.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable
from functools import partial
from typing import Any

import numpy as np

from ..errors import FuseBenchError, ImageReadError, InputError
from ..registry import DATASETS
from .sample import Sample, collect_samples

# "<loader> <root>: 3 problems: a; b; c", as the folder-based loaders phrase their one error
PROBLEM_LIST = re.compile(r"^(.*?): \d+ problems?: (.*)$", re.DOTALL)
SHOWN_SIZES = 5


def dataset_info(name: str, **params: Any) -> str:
    """Describe a dataset: counts, sizes, source names, data ranges, colour, reference, problems.

    Parameters
    ----------
    name : str
        Registered dataset, ``"name"`` or ``"name:variant"``.
    **params
        Dataset parameters (strings are converted as on the command line, e.g. ``root``).

    Returns
    -------
    str
        Lines of text: the dataset and parameters given, then either the number of samples (with
        the first and last id), the source-name tuples, per source role its colour/grey counts and
        value range, the image sizes (H × W), data ranges, references and candidate images — or,
        when the loader rejects the data, every problem it reported, one per line.

    Raises
    ------
    UnknownNameError, ParameterError
        Unknown dataset or parameter, or an invalid parameter value (the data is not read then).
    """
    plugin = DATASETS.get(name)
    lines = [f"dataset {plugin.key}: {plugin.description}"]
    error: FuseBenchError | None = None
    try:
        bound = plugin.bind(params)
    except (InputError, ImageReadError) as exc:  # its check found files missing, unread
        bound, error = dict(params), exc
    if params:
        lines.append("parameters: " + ", ".join(f"{key}={_text(bound[key])}" for key in params))
    if error is None:
        try:
            samples = collect_samples(plugin.key, partial(plugin.func, **bound))
        except (InputError, ImageReadError) as exc:
            error = exc
    if error is not None:
        problems = _problems(str(error).removeprefix(f"dataset {plugin.key}: "))
        lines.append("samples: none loaded, the loader rejected the data")
        lines.append(f"problems ({len(problems)}):")
        lines.extend(f"  - {problem}" for problem in problems)
        return "\n".join(lines)
    lines.extend(_summary(samples))
    lines.append("problems: none")
    return "\n".join(lines)


def _problems(message: str) -> list[str]:
    """The separate problems of a loader's error (the whole message when it is not a list)."""
    match = PROBLEM_LIST.match(message)
    return match[2].split("; ") if match else [message]


def _summary(samples: list[Sample]) -> list[str]:
    if not samples:
        return ["samples: 0"]
    lines = [
        f"samples: {len(samples)} (ids {samples[0].id} … {samples[-1].id})"
        if len(samples) > 1
        else f"samples: 1 (id {samples[0].id})"
    ]
    with_sources = [s for s in samples if s.sources]
    if with_sources:
        names = Counter(", ".join(s.source_names) for s in with_sources)
        lines.append("sources: " + _counts(names))
        roles: dict[str, list[np.ndarray]] = {}
        for sample in with_sources:
            for role, image in zip(sample.source_names, sample.sources):
                roles.setdefault(role, []).append(image)
        lines.extend(f"  {role}: {_images(images)}" for role, images in roles.items())
    else:
        lines.append("sources: none")
    sizes = Counter(_size(s) for s in samples)
    shown = Counter(dict(sizes.most_common(SHOWN_SIZES)))
    more = f"; and {len(sizes) - len(shown)} more sizes" if len(sizes) > len(shown) else ""
    lines.append("sizes (H × W): " + _counts(shown) + more)
    lines.append("data range: " + _counts(Counter(f"{s.data_range:g}" for s in samples)))
    references = [s.reference for s in samples if s.reference is not None]
    lines.append(
        f"reference: {len(references)} of {len(samples)} samples"
        + (f"; {_images(references)}" if references else "")
    )
    candidates = Counter(label for s in samples for label in s.meta.get("candidates", {}))
    if candidates:
        lines.append("candidates: " + _counts(candidates))
    return lines


def _images(images: Iterable[np.ndarray]) -> str:
    """Colour/grey counts and the value range of some images."""
    images = list(images)
    colour = sum(image.ndim == 3 for image in images)
    low = min(float(image.min()) for image in images)
    high = max(float(image.max()) for image in images)
    kinds = ", ".join(
        f"{kind} {n}" for kind, n in (("colour", colour), ("grey", len(images) - colour)) if n
    )
    return f"{kinds}; values {low:g} … {high:g}"


def _size(sample: Sample) -> str:
    image = (
        sample.sources[0]
        if sample.sources
        else sample.reference
        if sample.reference is not None
        else next(iter(sample.meta.get("candidates", {}).values()), None)
    )
    return "none" if image is None else f"{image.shape[0]} × {image.shape[1]}"


def _counts(counter: Counter) -> str:
    """``value (count); value (count)`` with the most frequent first."""
    return "; ".join(f"{value} ({count})" for value, count in counter.most_common())


def _text(value: Any) -> str:
    return ",".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)
