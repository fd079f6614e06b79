"""Built-in datasets (SPEC §5). Importing this package registers them."""

from . import generated  # noqa: F401  (registration)
from .sample import Sample

__all__ = ["Sample"]
