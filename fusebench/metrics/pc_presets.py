"""The two generations of Kovesi's phase congruency as presets: what differs between them.

``liu2007`` (phasecong2, as Liu's ``myphasecong3.m``) and ``kovesi2010`` (phasecong3) differ in
the angular spread of the filters, the noise threshold, the spread width's offset, the moments'
S_xy factor, where the orientation comes from and which median estimates the noise; everything
else is :mod:`.phase_congruency`'s. Each preset validates its parameters (:meth:`_Preset.resolve`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError, UnknownNameError

EPSILON = 1e-4  # the codes' ε, against division by zero


def _gaussian_spread(angular_distance: np.ndarray, params: Mapping[str, float]) -> np.ndarray:
    """phasecong2: exp(−Δθ²/(2σ_θ²)), σ_θ = (π/norient)/dThetaOnSigma (overwrites Δθ)."""
    sigma = math.pi / params["norient"] / params["dThetaOnSigma"]
    exponent = np.square(angular_distance, out=angular_distance)
    exponent /= -2 * sigma**2
    return np.exp(exponent, out=exponent)


def _raised_cosine_spread(angular_distance: np.ndarray, params: Mapping[str, float]) -> np.ndarray:
    """phasecong3: (1 + cos(min(Δθ·norient/2, π)))/2, one period over two orientation steps.

    Overwrites Δθ.
    """
    scaled = np.multiply(angular_distance, params["norient"] / 2, out=angular_distance)
    # cos(π) = −1 exactly; cos itself (slow in float64) only where the spread is not clipped
    cosine = np.full_like(scaled, -1.0)
    np.cos(scaled, out=cosine, where=scaled < math.pi)
    cosine += 1
    cosine /= 2
    return cosine


def _propagated_threshold(sigma: float, noise_gain: float, params: Mapping[str, float]) -> float:
    """phasecong2: τ = √(N²/2), N² = 2μ_n·Σ_k(Σ_s F_e,s)²/Σ_k F_1², μ_n = 2σ²; T over 1.7."""
    tau = sigma * math.sqrt(2 * noise_gain)
    mean, spread = tau * math.sqrt(math.pi / 2), math.sqrt((2 - math.pi / 2) * tau**2)
    return (mean + params["k"] * spread) / 1.7


def _geometric_threshold(sigma: float, noise_gain: float, params: Mapping[str, float]) -> float:
    """phasecong3: the smallest scale's Rayleigh σ summed geometrically over the scales."""
    inverse_mult = 1 / params["mult"]
    total_tau = sigma * (1 - inverse_mult ** params["nscale"]) / (1 - inverse_mult)
    mean = total_tau * math.sqrt(math.pi / 2)
    spread = total_tau * math.sqrt((4 - math.pi) / 2)
    return max(mean + params["k"] * spread, EPSILON)


@dataclass(frozen=True)
class _Preset:
    """The parts of the algorithm in which the two generations differ."""

    name: str
    defaults: Mapping[str, float]
    angular_spread: Callable[[np.ndarray, Mapping[str, float]], np.ndarray]
    threshold: Callable[[float, float, Mapping[str, float]], float]
    # width = (ΣA/(max A + ε) − width_offset) / (nscale − width_offset)
    width_offset: int
    # b = xy_factor·S_xy/norient
    xy_factor: float
    # "moments": principal axis of the moments; "energy": direction of the summed odd energy
    orientation_from: str
    # liu2007's median is of the energy squared, phasecong3's of the amplitude
    median_of_squares: bool
    minimum_nscale: int

    def resolve(self, params: Mapping[str, Any]) -> dict[str, float]:
        """Defaults overridden by ``params``, validated."""
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            raise UnknownNameError(
                f"phase congruency preset {self.name!r}: unknown parameter(s) "
                f"{', '.join(unknown)}; valid: {', '.join(self.defaults)}"
            )
        resolved = {
            name: _number(name, value) for name, value in {**self.defaults, **params}.items()
        }
        for name in ("nscale", "norient"):
            resolved[name] = _integer(name, resolved[name])
        checks = {
            "nscale": (resolved["nscale"] >= self.minimum_nscale, f"≥ {self.minimum_nscale}"),
            "norient": (resolved["norient"] >= 1, "≥ 1"),
            "minWaveLength": (resolved["minWaveLength"] >= 2, "≥ 2 (pixels)"),
            "mult": (resolved["mult"] > 1, "> 1"),
            "sigmaOnf": (0 < resolved["sigmaOnf"] < 1, "in (0, 1)"),
            "k": (resolved["k"] >= 0, "≥ 0"),
            "cutOff": (0 <= resolved["cutOff"] <= 1, "in [0, 1]"),
            "noiseMethod": (
                resolved["noiseMethod"] in (-1, -2) or resolved["noiseMethod"] >= 0,
                "−1 (median), −2 (mode) or a fixed threshold ≥ 0",
            ),
        }
        if "dThetaOnSigma" in resolved:
            checks["dThetaOnSigma"] = (resolved["dThetaOnSigma"] > 0, "> 0")
        for name, (valid, requirement) in checks.items():
            if not valid:
                raise ParameterError(
                    f"phase congruency preset {self.name!r}: {name}="
                    f"{resolved[name]!r} must be {requirement}"
                )
        return resolved


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"phase congruency: {name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"phase congruency: {name} must be finite, got {value!r}")
    return float(value)


def _integer(name: str, value: float) -> int:
    if not value.is_integer():
        raise ParameterError(f"phase congruency: {name} must be an integer, got {value!r}")
    return int(value)


_COMMON_DEFAULTS = {"nscale": 4, "norient": 6, "minWaveLength": 3.0, "mult": 2.1, "sigmaOnf": 0.55}
_THRESHOLD_DEFAULTS = {"k": 2.0, "cutOff": 0.5, "g": 10.0, "noiseMethod": -1}

PRESETS: dict[str, _Preset] = {
    "liu2007": _Preset(
        name="liu2007",
        defaults={**_COMMON_DEFAULTS, "dThetaOnSigma": 1.2, **_THRESHOLD_DEFAULTS},
        angular_spread=_gaussian_spread,
        threshold=_propagated_threshold,
        width_offset=0,
        xy_factor=1.0,
        orientation_from="moments",
        median_of_squares=True,
        minimum_nscale=1,
    ),
    "kovesi2010": _Preset(
        name="kovesi2010",
        defaults={**_COMMON_DEFAULTS, **_THRESHOLD_DEFAULTS},
        angular_spread=_raised_cosine_spread,
        threshold=_geometric_threshold,
        width_offset=1,
        xy_factor=4.0,
        orientation_from="energy",
        median_of_squares=False,
        minimum_nscale=2,
    ),
}
