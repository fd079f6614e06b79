"""One exception family for every error a user can cause.

The CLI turns any :class:`FuseBenchError` into a single line on stderr and exit code 2.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


class FuseBenchError(Exception):
    """Base class of every error fusebench raises for bad input or usage."""


class InputError(FuseBenchError, ValueError):
    """Bad image data: wrong shape/dtype, NaN/Inf, mismatched sources, too small for the levels."""


class ImageReadError(FuseBenchError, OSError):
    """A file that cannot be read as an image (missing, unreadable, truncated, unsupported)."""


class OutputError(FuseBenchError, OSError):
    """A file or folder that cannot be written (permission, a file in the way, no space left)."""


class StoreError(FuseBenchError):
    """A run directory's result store that cannot be read: damaged, or of another schema."""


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


# why a write failed, by errno: the words of the one-line message
WRITE_REASONS = {
    getattr(errno, name): reason
    for name, reason in (
        ("EACCES", "permission denied"),
        ("EPERM", "permission denied"),
        ("EROFS", "read-only file system"),
        ("ENOSPC", "no space left on device"),
        ("EDQUOT", "disk quota exceeded"),
        ("EFBIG", "file too large"),
        ("EISDIR", "it is a directory"),
    )
    if hasattr(errno, name)  # EDQUOT is POSIX only
}


@contextmanager
def writing(path: str | os.PathLike[str]) -> Iterator[None]:
    """Turn an :class:`OSError` raised inside into an :class:`OutputError` that names ``path``.

    Every writer of fusebench (files, folders, the run directory) writes inside it, so that
    permission, a file or folder in the way and a full disk are one line: ``cannot write
    report.md: permission denied``. Wrap writes only: a failure to read the user's inputs is
    another error.

    Parameters
    ----------
    path : str or path-like
        What is being written, as the user named it.
    """
    try:
        yield
    except (OutputError, BrokenPipeError):  # a reader that left ends the command quietly
        raise
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {write_reason(Path(path), exc)}") from exc


def write_reason(path: Path, exc: OSError) -> str:
    """Why writing ``path`` failed with ``exc``, in a few words."""
    if exc.errno in (errno.ENOTDIR, errno.EEXIST):
        # a file where a folder should be, on the way or at the end (mkdir and open end here)
        on_the_way = [*reversed(path.parents), path]
        blocking = next((p for p in on_the_way if p.exists() and not p.is_dir()), None)
        if blocking is not None:
            return f"{blocking} is a file, not a directory"
    if exc.errno in WRITE_REASONS:
        return WRITE_REASONS[exc.errno]
    reason = exc.strerror or str(exc)
    return reason[:1].lower() + reason[1:]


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
