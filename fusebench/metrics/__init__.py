"""Built-in fusion-quality metrics (docs/metrics.md). Importing this package registers them.

Modules by family: :mod:`.error` (rmse, nlse, psnr, corr), :mod:`.information` (histograms,
entropy, mutual information; de, mi), :mod:`.structural` (SSIM map; ssim), :mod:`.target` (target_contrast, background_ssim against a
ground-truth target mask). Shared by the families:
:mod:`.windows` (sliding-window filters and local moments), :mod:`.features` (the feature cache).
"""

from . import error, information, structural  # noqa: F401  (registration)
from . import pc_metrics  # noqa: F401  (registration: pref, fssim, pblind, fblind, pblind_prime)
from . import gradient, piella  # noqa: F401  (registration: qabf, piella_q, piella_qw, piella_qe)
from . import target  # noqa: F401  (registration: target_contrast, background_ssim)
from . import statistics  # noqa: F401  (registration: en, sd, sf, ag, ei)
from . import similarity  # noqa: F401  (registration: psnr/mse/rmse/ssim_sources, cc, scd)
from . import perceptual  # noqa: F401  (registration: qcb, qcv, vif)
from . import mef_ssim  # noqa: F401  (registration: mef_ssim)
from . import information_measures  # noqa: F401  (registration: nmi, te, qncie, fmi)
from . import structural_measures  # noqa: F401  (registration: qsf, qm, qc, qy)
