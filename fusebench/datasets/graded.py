"""``graded_distortions``: graded distortions, SYNTHETIC opinion scores (for the machinery only).

Five levels of each distortion type on a few bundled reference images, each level scored with a
made-up DMOS, so that ``fusebench subjective`` (docs/reports.md) runs fully offline, in tests and
in tutorials. The scores are **not** opinions of anybody: correlations computed on them say how a
metric follows the levels of the model below, nothing about human perception. Use ``live`` or
``subjective_csv`` for real subjective data.

Distortions
-----------
The renderers of :mod:`fusebench.datasets.distortions`, at fixed parameter ladders (level 1 …
5, mildest first):

``gaussian_blur``
    σ = 0.5, 1, 2, 3, 5 pixels.
``gaussian_noise``
    σ = 2, 5, 10, 20, 35 grey levels.
``jpeg``
    quality 75, 40, 20, 10, 5.
``salt_pepper``
    density 0.005, 0.01, 0.03, 0.06, 0.1.

Each type's random field (noise, salt & pepper draws) is drawn once per image from the seed, so
the levels of one type differ only in their parameter.

Synthetic score model
---------------------
For image i, type t and level k (1 … 5), the model value is

    m = 100 · w_t · (k / 5)^γ_t · c_i,

with per-type weights w and exponents γ (:data:`TYPE_WEIGHTS`, :data:`TYPE_EXPONENTS`: blur
0.85 / 0.9, noise 0.75 / 0.8, JPEG 0.8 / 1.1, salt & pepper 0.65 / 1.0) and a content factor
c_i = 0.85 + 0.3 u_i, u_i uniform on [0, 1) drawn from the seed and the image's name. The score is
DMOS-like (0 … 100, higher = worse):

    score = clip(m + s · z, 0, 100),  s = 3 + 0.06 m,

z standard normal, drawn from the seed, the image and the type; ``score_std`` is s, so a perfect
predictor of m has an outlier ratio (|score − Q(x)| > 2 s) near 5 %. Nothing in the model looks at
the pixels: a metric correlates with the scores only as far as it is monotone in the levels and
puts the types and images on one scale, which is what the logistic fit and the criteria are about.
The weights and exponents differ per type so that a metric which orders the levels within each
type can still misplace whole types against each other, as pooled real data does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..registry import register_dataset
from .bundled import check_reference_images, reference_images
from .common import DATA_RANGE, SEED_RANGE, WORKING_SIZE, random_stream
from .distortions import DISTORTIONS
from .sample import Sample

DEFAULT_IMAGES = ("camera", "ascent", "astronaut", "coins", "moon")
DEFAULT_TYPES = ("gaussian_blur", "gaussian_noise", "jpeg", "salt_pepper")
LEVELS = 5
LADDERS = {
    "gaussian_blur": (0.5, 1.0, 2.0, 3.0, 5.0),
    "gaussian_noise": (2.0, 5.0, 10.0, 20.0, 35.0),
    "jpeg": (75, 40, 20, 10, 5),
    "salt_pepper": (0.005, 0.01, 0.03, 0.06, 0.1),
}
"""Distortion type → its parameter at levels 1 … 5.

The parameter is the renderer's parameter of :data:`DISTORTIONS`.
"""

TYPE_WEIGHTS = {"gaussian_blur": 0.85, "gaussian_noise": 0.75, "jpeg": 0.8, "salt_pepper": 0.65}
TYPE_EXPONENTS = {"gaussian_blur": 0.9, "gaussian_noise": 0.8, "jpeg": 1.1, "salt_pepper": 1.0}
CONTENT_FACTOR = (0.85, 0.3)  # c = 0.85 + 0.3 u
SCORE_STD = (3.0, 0.06)  # s = 3 + 0.06 m
SCORE_RANGE = (0.0, 100.0)
CANDIDATE = "distorted"


def synthetic_score(distortion: str, level: int, content: float) -> float:
    """The model value m of a level (module docstring), before the rating noise."""
    return (
        100.0 * TYPE_WEIGHTS[distortion] * (level / LEVELS) ** TYPE_EXPONENTS[distortion] * content
    )


def check_graded(params: Mapping[str, Any]) -> None:
    """The distortion types and reference images, checked before any image is made."""
    distortion_types(params["types"])
    check_reference_images({**params, "folder": ""})


def distortion_types(types: Sequence[Any]) -> tuple[str, ...]:
    """The distortion types as names; distinct, known and at least one.

    Raises
    ------
    ParameterError
        An unknown or repeated type, or no types.
    """
    names = tuple(str(name) for name in types)
    unknown = [name for name in names if name not in LADDERS]
    if unknown or not names or len(set(names)) < len(names):
        raise ParameterError(
            f"graded_distortions: types must be distinct names from "
            f"{', '.join(LADDERS)}; got {', '.join(names) or 'none'}"
        )
    return names


@register_dataset(
    "graded_distortions",
    has_reference=True,
    ranges={"size": WORKING_SIZE, **SEED_RANGE},
    check=check_graded,
)
def graded_distortions(
    *, images: tuple = DEFAULT_IMAGES, size: int = 128, types: tuple = DEFAULT_TYPES, seed: int = 0
):
    """Five graded levels per distortion type, SYNTHETIC scores (for exercising the machinery only).

    The ladders and the score model are in the module docstring. Each distorted image is a
    candidate sample scored against its reference, as in ``live``.

    Parameters
    ----------
    images : tuple of str
        Bundled reference images (see :data:`fusebench.datasets.bundled.BUNDLED_IMAGES`), as grey.
    size : int
        Working size: shorter side resized to ``size`` and the centre square kept; 0 = native.
    types : tuple of str
        Distortion types, each once, from ``gaussian_blur``, ``gaussian_noise``, ``jpeg``,
        ``salt_pepper``.
    seed : int
        Seed of the distortions' random fields, the content factors and the rating noise.

    Yields
    ------
    Sample
        Id ``"<image>/<type>/<level>"`` (level 1 … 5), by image, type and level; ``reference`` the
        undistorted image, no sources, ``meta["candidates"] = {"distorted": image}``. ``meta`` also
        has ``score`` (synthetic DMOS), ``score_std``, ``synthetic`` (True), ``distortion``,
        ``level``, ``parameter``, ``parameter_name`` and ``reference_name`` (the image's name).

    Raises
    ------
    ParameterError
        An unknown or repeated type, or no types.
    """
    types = distortion_types(types)
    for image, reference in reference_images(images, "", size, False, DEFAULT_IMAGES):
        low, span = CONTENT_FACTOR
        content = low + span * random_stream(seed, image, "content").uniform()
        for name in types:
            distortion = DISTORTIONS[name]
            render = distortion.renderer(reference, random_stream(seed, image, name))
            noise = random_stream(seed, image, name, "opinion").standard_normal(LEVELS)
            for level, parameter in enumerate(LADDERS[name], start=1):
                model = synthetic_score(name, level, content)
                spread = SCORE_STD[0] + SCORE_STD[1] * model
                score = float(np.clip(model + spread * noise[level - 1], *SCORE_RANGE))
                yield Sample(
                    id=f"{image}/{name}/{level}",
                    sources=[],
                    reference=reference,
                    data_range=DATA_RANGE,
                    meta={
                        "candidates": {CANDIDATE: render(parameter)},
                        "score": score,
                        "score_std": spread,
                        "synthetic": True,
                        "distortion": name,
                        "level": level,
                        "parameter": parameter,
                        "parameter_name": distortion.parameter,
                        "reference_name": image,
                    },
                )
