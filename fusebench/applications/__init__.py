"""The thesis' application pipelines, built on the algorithms and metrics.

- :mod:`.registration`: registering infrared and visible frames (ch. 2);
- :mod:`.enhancement`: context enhancement of night-time imagery (ch. 3);
- :mod:`.cwd`: concealed-weapon detection and the multiresolution mosaic (ch. 4).

The registered algorithms that use them (``cwd``, ``context_enhance``, ``aindane``) are thin
wrappers in :mod:`fusebench.algorithms`.
"""

# the algorithms package imports the pipelines its wrappers call; importing it first means a
# pipeline imported on its own never meets a half-initialised algorithms package
from .. import algorithms  # noqa: F401, E402
