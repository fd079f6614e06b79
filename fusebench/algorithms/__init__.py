"""Built-in fusion algorithms (docs/algorithms.md). Importing this package registers them."""

from . import baselines, cwd, enhancement, pyramids, steerable, wavelets  # noqa: F401  (registration)
