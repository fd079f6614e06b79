"""Experiments that run through the bench runner, so they get its store, workers and resume.

- :mod:`.robustness`: how metrics respond to misregistered sources (the ``misregistered``
  dataset and :func:`~.robustness.misregistration_study`);
- :mod:`.subjective`: metrics against subjective scores (:func:`~.subjective.subjective_study`);
- the equal-RMSE distortion ordering is a plain suite (``suites/thesis-distortions.toml``: the
  ``distortions`` dataset's candidate images scored by reference metrics).

Reports render what they stored (:mod:`fusebench.reports`). Importing this package registers the
studies' datasets.
"""

from . import robustness  # noqa: F401  (registers the misregistered dataset)
