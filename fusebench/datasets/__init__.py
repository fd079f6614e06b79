"""Built-in datasets (docs/datasets.md). Importing this package registers them.

Generated sets (seeded, 8-bit valued, nothing downloaded): ``bars``, ``multifocus``, ``irvis``,
``distortions``, ``graded_distortions``, ``cwd`` (concealed-weapon scenes) and ``video`` (IR/EO
sequences for registration); their reference images come from :mod:`fusebench.datasets.bundled`.
Sets read from disk: ``folder`` (any layout by glob patterns), ``tno``, ``vifb``, ``mfifb``,
``roadscene``, ``msrs``, ``llvip``, and for subjective scores ``live`` and ``subjective_csv`` (see
docs/datasets.md).
"""

from . import (
    bars,
    cwd,
    distortions,
    folder,
    graded,
    irvis,
    multifocus,
    open_sets,
    subjective,
    tno,
    video,
)
from .listed import ListedSamples
from .sample import Sample

__all__ = ["ListedSamples", "Sample"]
