"""Built-in fusion-quality metrics (SPEC §4). Importing this package registers them."""

from . import reference  # noqa: F401  (registration)
