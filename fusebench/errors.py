"""One exception family for every error a user can cause.

The CLI turns any :class:`FuseBenchError` into a single line on stderr and exit code 2.
"""


class FuseBenchError(Exception):
    """Base class of every error fusebench raises for bad input or usage."""


class InputError(FuseBenchError, ValueError):
    """Bad image data: wrong shape/dtype, NaN/Inf, mismatched sources, too small for the levels."""


class ImageReadError(FuseBenchError, OSError):
    """A file that cannot be read as an image (missing, unreadable, truncated, unsupported)."""


class UnknownNameError(FuseBenchError, LookupError):
    """An algorithm, metric, dataset, variant or parameter name that is not registered."""


class ParameterError(FuseBenchError, ValueError):
    """A parameter value of the wrong type or outside its allowed choices."""


class SuiteError(FuseBenchError):
    """A benchmark suite file that cannot be read or is inconsistent."""


class RegistrationError(FuseBenchError, TypeError):
    """A plugin registered inconsistently (e.g. a metric whose arguments contradict its kind)."""


class PluginError(FuseBenchError):
    """A plugin that broke its contract (docs/plugins.md, "What plugins receive").

    It wrote into its read-only inputs, returned complex values, exited or hung at import, or
    yielded duplicate sample ids.
    """


def first_of(items: list[str], *, shown: int = 10, separator: str = ", ") -> str:
    """The first ``shown`` items joined, and how many more there are: a listing for one line."""
    listed = separator.join(items[:shown])
    return listed + (f" … and {len(items) - shown} more" if len(items) > shown else "")
