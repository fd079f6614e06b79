"""Coefficient combination rules shared by every multiresolution algorithm (docs/algorithms.md).

All rules take a list of same-shape coefficient arrays, one per source, and return one array.
Two-source rules generalise to N sources as documented per rule; ties go to the later source, as
in Rockinger's toolbox (``abs(M1) > abs(M2)`` selects M2 on equality).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..errors import ParameterError

DETAIL_RULES = ("max-abs", "salience-match", "consistency")
BASE_RULES = ("mean", "max-abs")

SALIENCE_WINDOW = 3
MATCH_THRESHOLD = 0.75
CONSISTENCY_WINDOW = 3


def _last_argmax(values: np.ndarray) -> np.ndarray:
    """Index of the maximum along axis 0, the last one on ties."""
    return values.shape[0] - 1 - np.argmax(values[::-1], axis=0)


def _pick(stack: np.ndarray, index: np.ndarray) -> np.ndarray:
    return np.take_along_axis(stack, index[None], axis=0)[0]


def select_max_abs(coeffs: list[np.ndarray]) -> np.ndarray:
    """Per coefficient, the source coefficient of largest magnitude."""
    stack = np.stack(coeffs)
    return _pick(stack, _last_argmax(np.abs(stack)))


def _salience_match_pair(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Burt & Kolczynski's rule for two coefficient arrays (Rockinger's ``selc`` case 2)."""
    size = SALIENCE_WINDOW

    def window_sum(x: np.ndarray) -> np.ndarray:
        return ndimage.uniform_filter(x, size, mode="mirror") * size * size

    salience_a, salience_b = window_sum(a * a), window_sum(b * b)
    match = 2 * window_sum(a * b) / (salience_a + salience_b + np.finfo(float).eps)
    a_more_salient = salience_a > salience_b
    selected = np.where(a_more_salient, a, b)
    w_min = 0.5 - 0.5 * (1 - match) / (1 - MATCH_THRESHOLD)
    more, less = np.where(a_more_salient, a, b), np.where(a_more_salient, b, a)
    averaged = (1 - w_min) * more + w_min * less
    return np.where(match > MATCH_THRESHOLD, averaged, selected)


def salience_match(coeffs: list[np.ndarray]) -> np.ndarray:
    """Burt's salience/match rule; N sources are folded pairwise from the first to the last."""
    result = coeffs[0]
    for other in coeffs[1:]:
        result = _salience_match_pair(result, other)
    return result


def consistency(coeffs: list[np.ndarray]) -> np.ndarray:
    """Li's rule: max-|c| over a 3×3 window decides, then a 3×3 majority vote smooths the choice."""
    stack = np.stack(coeffs)
    local_max = np.stack(
        [ndimage.maximum_filter(np.abs(c), CONSISTENCY_WINDOW, mode="mirror") for c in coeffs]
    )
    decision = _last_argmax(local_max)
    votes = np.stack(
        [
            ndimage.uniform_filter((decision == i).astype(float), CONSISTENCY_WINDOW, mode="mirror")
            for i in range(len(coeffs))
        ]
    )
    return _pick(stack, _last_argmax(np.round(votes * CONSISTENCY_WINDOW**2)))


_DETAIL = {"max-abs": select_max_abs, "salience-match": salience_match, "consistency": consistency}


def combine_details(coeffs: list[np.ndarray], rule: str = "max-abs") -> np.ndarray:
    """Combine one band-pass/high-pass band over sources with a detail rule."""
    try:
        return _DETAIL[rule](coeffs)
    except KeyError:
        raise ParameterError(
            f"unknown detail rule {rule!r}; valid: {', '.join(DETAIL_RULES)}"
        ) from None


def combine_base(coeffs: list[np.ndarray], rule: str = "mean") -> np.ndarray:
    """Combine the coarsest low-pass band over sources: their mean, or max-abs selection."""
    if rule == "mean":
        return np.mean(coeffs, axis=0)
    if rule == "max-abs":
        return select_max_abs(coeffs)
    raise ParameterError(f"unknown base rule {rule!r}; valid: {', '.join(BASE_RULES)}")
