"""Built-in fusion-quality metrics (docs/metrics.md). Importing this package registers them.

Modules by family: :mod:`.error` (rmse, nlse, psnr, corr), :mod:`.information` (histograms,
entropy, mutual information; de, mi), :mod:`.structural` (SSIM map; ssim), :mod:`.target`
(target_contrast, background_ssim, detection_accuracy, detection_reliability against a
ground-truth target mask). Shared by the families:
:mod:`.windows` (sliding-window filters and local moments), :mod:`.features` (the feature cache).
"""

from . import (  # noqa: F401  (registration)  # noqa: F401  (registration: qabf, piella_q, piella_qw, piella_qe)
    error,
    gradient,
    information,
    information_measures,  # noqa: F401  (registration: nmi, te, qncie, fmi)
    mef_ssim,  # noqa: F401  (registration: mef_ssim)
    pc_metrics,  # noqa: F401  (registration: pref, fssim, pblind, fblind, pblind_prime)
    perceptual,  # noqa: F401  (registration: qcb, qcv, vif)
    piella,
    similarity,  # noqa: F401  (registration: psnr/mse/rmse/ssim_sources, cc, scd)
    statistics,  # noqa: F401  (registration: en, sd, sf, ag, ei)
    structural,
    structural_measures,  # noqa: F401  (registration: qsf, qm, qc, qy)
    target,  # noqa: F401  (registration: target_contrast, background_ssim, detection_*)
)
