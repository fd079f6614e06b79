"""Experiments that run through the bench runner, so they get its store, workers and resume.

- :mod:`.robustness`: how metrics respond to misregistered sources (the ``misregistered``
  dataset and :func:`~.robustness.misregistration_study`);
- :mod:`.subjective`: metrics against subjective scores (:func:`~.subjective.subjective_study`);
- :mod:`.cwd`: the concealed-weapon detection tables 4.2 and 4.3
  (:func:`~.cwd.detection_study`: the ``cwd_detection`` algorithm scored by
  ``detection_accuracy`` and ``detection_reliability``; also a plain suite,
  ``suites/thesis-cwd-detection.toml``);
- the equal-RMSE distortion ordering is a plain suite (``suites/thesis-distortions.toml``: the
  ``distortions`` dataset's candidate images scored by reference metrics).

Reports render what the runs stored (:mod:`fusebench.reports`), through rules the studies share
(:func:`fusebench.reports.detection.detection_tables` turns stored detection scores into tables
4.2 and 4.3). Importing this package registers the studies' datasets.
"""

from . import robustness  # noqa: F401  (registers the misregistered dataset)
