"""Former home of the concealed-weapon detection tables (thesis tables 4.2 and 4.3).

Reports compute no detection any more: :func:`fusebench.studies.cwd.detection_study` runs it
through the bench runner, :func:`fusebench.reports.detection.detection_tables` turns the stored
scores into the tables, and :func:`fusebench.studies.cwd.cwd_tables` (same call as before) runs the
study on samples in memory. The old names import from here with a DeprecationWarning.
"""

from __future__ import annotations

from .._moved import moved_names

__getattr__ = moved_names(__name__, "fusebench.studies.cwd")
