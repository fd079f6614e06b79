"""The unit every dataset yields."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Sample:
    """One fusion problem.

    Attributes
    ----------
    id : str
        Stable identifier within its dataset (e.g. ``"camera/halves"``).
    sources : list of ndarray
        Two or more float64 images of one H × W in their native scale; empty when the sample
        brings ready-made images to score instead (``meta["candidates"]``).
    reference : ndarray or None
        Ground-truth fused image, when the dataset has one.
    data_range : float
        255, 65535 or 1.0.
    source_names : tuple of str
        Modality or role of each source (``("visible", "infrared")``, ``("near", "far")``).
    meta : dict
        Anything else the generator knows: ground-truth masks, parameters, achieved RMSE.
        ``meta["candidates"]`` (label → image) holds images to score as if fused, with no fusion
        (the equal-RMSE distortion set). ``meta["target_mask"]`` (bool, H × W) is the ground-truth
        target region that target metrics score against. A study whose algorithms fuse other
        images than those they are scored against gives them as ``meta["fusion_sources"]``, and
        ``meta["crop"]`` (pixels) is cut from every side of the fused image before it is scored
        (the misregistration study: :mod:`fusebench.studies.robustness`).
    """

    id: str
    sources: list[np.ndarray]
    reference: np.ndarray | None = None
    data_range: float = 255.0
    source_names: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def fusion_sources(self) -> list[np.ndarray]:
        """What algorithms fuse: ``meta["fusion_sources"]``, else the sources."""
        return self.meta.get("fusion_sources", self.sources)

    @property
    def crop(self) -> int:
        """Pixels cut from every side of a fused image before scoring (``meta["crop"]``, 0)."""
        return int(self.meta.get("crop", 0))

    def cropped(self, fused: np.ndarray) -> np.ndarray:
        """``fused`` with :attr:`crop` pixels cut from every side."""
        margin = self.crop
        return fused[margin:-margin, margin:-margin] if margin else fused

    @property
    def target_mask(self) -> np.ndarray | None:
        """The ground-truth target region (``meta["target_mask"]``), or None."""
        return self.meta.get("target_mask")

    def __post_init__(self) -> None:
        if not self.source_names:
            self.source_names = tuple(f"source{i + 1}" for i in range(len(self.sources)))
