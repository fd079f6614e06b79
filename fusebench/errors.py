"""One exception family for every error a user can cause.

The CLI turns any :class:`FuseBenchError` into a single line on stderr and exit code 2.
"""

from __future__ import annotations

from typing import Any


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


def first_of(items: list[str], *, shown: int = 10, separator: str = ", ") -> str:
    """The first ``shown`` items joined, and how many more there are: a listing for one line."""
    listed = separator.join(items[:shown])
    return listed + (f" … and {len(items) - shown} more" if len(items) > shown else "")


class SampleProblems(InputError):
    """A dataset some of whose samples the loader rejects, with what it found per sample.

    Loaders that check every sample (``folder``, the loaders built on it, ``tno``) raise it
    instead of a plain :class:`InputError`, with the same one-line message, so that a suite can
    go on without the rejected samples (``exclude`` or ``skip_invalid`` in its ``[[datasets]]``
    table, docs/running.md).

    Attributes
    ----------
    dataset : str
        The registered dataset whose loader raised it (a loader that calls another and passes
        its error on unchanged does not vouch for that loader's samples).
    rejected : dict of str to list of str
        Sample id → its problems, in the dataset's order.
    general : list of str
        Problems of no single sample (a pattern that matches no file, a folder that cannot be
        listed): no selection of samples gets past them.
    accepted : list of Sample
        The samples that passed every check, in the dataset's order; empty when there are
        ``general`` problems.
    """

    def __init__(
        self,
        message: str,
        *,
        dataset: str = "",
        rejected: dict[str, list[str]] | None = None,
        general: list[str] | None = None,
        accepted: list[Any] | None = None,
    ):
        # defaults, so that unpickling (which passes the message alone) can rebuild it
        super().__init__(message)
        self.dataset = dataset
        self.rejected = rejected if rejected is not None else {}
        self.general = general if general is not None else []
        self.accepted = accepted if accepted is not None else []

    def renamed(
        self, message: str, dataset: str, accepted: list[Any] | None = None
    ) -> SampleProblems:
        """The same problems raised by ``dataset``, a loader built on the one that found them.

        ``accepted``: its samples, when it changes the ones the inner loader accepted.
        """
        return SampleProblems(
            message,
            dataset=dataset,
            rejected=self.rejected,
            general=self.general,
            accepted=self.accepted if accepted is None else accepted,
        )
