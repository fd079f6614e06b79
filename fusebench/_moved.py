"""Old import paths of moved names keep working, with a DeprecationWarning naming the new one."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from typing import Any


def moved_names(old: str, new: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) for ``old`` that finds its moved names in ``new``.

    Names module ``old`` no longer defines are looked up in module ``new``, with a
    DeprecationWarning.

    Parameters
    ----------
    old, new : str
        Dotted module names: where the names were, and where they are now.

    Examples
    --------
    At the end of the old module::

        __getattr__ = moved_names(__name__, "fusebench.applications.cwd")
    """

    def forward(name: str) -> Any:
        if name.startswith("__"):  # copy, pickle and inspect probe dunders: not ours to forward
            raise AttributeError(name)
        value = getattr(importlib.import_module(new), name)  # AttributeError when not there either
        warnings.warn(f"{old}.{name} has moved to {new}.{name}", DeprecationWarning, stacklevel=2)
        return value

    return forward
