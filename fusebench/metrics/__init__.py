"""Built-in fusion-quality metrics (docs/metrics.md). Importing this package registers them.

Modules by family: :mod:`.error` (rmse, nlse, psnr, corr), :mod:`.information` (histograms,
entropy, mutual information; de, mi), :mod:`.structural` (SSIM map; ssim), :mod:`.target`
(target_contrast, background_ssim, detection_accuracy, detection_reliability against a
ground-truth target mask). Shared by the families:
:mod:`.windows` (sliding-window filters and local moments), :mod:`.features` (the feature cache).
"""

from . import (  # importing a module registers its metrics
    error,
    fmi,  # fmi
    gradient,
    information,
    information_measures,  # nmi, te, qncie
    mef_ssim,  # mef_ssim
    pblind_prime,  # pblind_prime
    pc_metrics,  # pref, fssim, pblind, fblind
    perceptual,  # qcb, qcv, vif
    piella,  # qabf, piella_q, piella_qw, piella_qe
    similarity,  # psnr/mse/rmse/ssim_sources, cc, scd
    ssim_measures,  # qc, qy
    statistics,  # en, sd, sf, ag, ei
    structural,
    structural_measures,  # qsf, qm
    target,  # target_contrast, background_ssim, detection_*
)
