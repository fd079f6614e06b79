"""Importing plugin modules: a suite's ``plugins = [...]`` and entry points, each one error at most.

A plugin file is imported under a name derived from its path and re-imported when its bytes
change; a module that raises, calls ``sys.exit`` or hangs past :func:`import_timeout` seconds is
one clear error naming it.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import math
import os
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

from .errors import FuseBenchError, ParameterError, PluginError

PLUGIN_FILE_MODULE = "fusebench_suite_plugin_"  # prefix of the module names of plugin files
# attribute of a plugin file's module: the SHA-256 of the file it was imported from
PLUGIN_FILE_HASH = "__fusebench_sha256__"
IMPORT_TIMEOUT_VARIABLE = "FUSEBENCH_IMPORT_TIMEOUT"
DEFAULT_IMPORT_TIMEOUT = 60.0  # seconds: generous for heavy imports (torch), short for a hang


def import_plugins(specs: tuple[str, ...]) -> None:
    """Import plugin modules named by a suite: dotted module names or paths of ``.py`` files.

    A file is imported once per process under a name derived from its absolute path, so a suite
    read twice, or by several worker processes, registers its plugins once in each. A file edited
    since it was imported is imported again, its plugins registered anew. Each import may take
    :func:`import_timeout` seconds.

    Raises
    ------
    FuseBenchError
        A plugin file that does not exist, or a module that raised while imported.
    PluginError
        A module that called ``sys.exit`` or was still importing after the time limit.
    """
    for spec in specs:
        try:
            with time_limit(import_timeout(), f"cannot import plugin {spec}"):
                _import_plugin(spec)
        except FuseBenchError:
            raise
        except SystemExit as exc:  # it must not end the harness, nor silently
            raise PluginError(
                f"cannot import plugin {spec}: it called sys.exit({exc.code!r})"
            ) from None
        except Exception as exc:
            raise FuseBenchError(
                f"cannot import plugin {spec}: {type(exc).__name__}: {exc}"
            ) from None


def _import_plugin(spec: str) -> None:
    """Import one plugin: a dotted module name, or a ``.py`` file under its own module name.

    A file edited since it was imported is imported again, its plugins registered anew: the code
    that runs is the code its results are keyed by (:mod:`fusebench.bench.identity`).
    """
    if not spec.endswith(".py"):
        importlib.import_module(spec)
        return
    path = Path(spec).resolve()
    module_name = PLUGIN_FILE_MODULE + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    loaded = sys.modules.get(module_name)
    if loaded is not None:
        now = _file_sha256(path)
        if now is None or now == getattr(loaded, PLUGIN_FILE_HASH, None):
            return  # unchanged, or unreadable now: the code imported stays
        from .registry import ALGORITHMS, DATASETS, METRICS  # registry imports this module

        for registry in (ALGORITHMS, METRICS, DATASETS):
            registry.forget_module(module_name)
        del sys.modules[module_name]
    loader_spec = importlib.util.spec_from_file_location(module_name, path)
    if loader_spec is None or not path.is_file():
        raise FuseBenchError(f"plugin file {spec} does not exist")
    source = path.read_bytes()
    module = importlib.util.module_from_spec(loader_spec)
    setattr(module, PLUGIN_FILE_HASH, hashlib.sha256(source).hexdigest())
    sys.modules[module_name] = module
    try:
        # the bytes hashed, not a cached .pyc of an earlier version of the same size and second
        exec(compile(source, str(path), "exec"), module.__dict__)
    except BaseException:
        del sys.modules[module_name]
        raise


def _file_sha256(path: Path) -> str | None:
    """SHA-256 of a file's bytes; None when it cannot be read."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def import_timeout() -> float:
    """Seconds one plugin module may take to import: ``FUSEBENCH_IMPORT_TIMEOUT``, else 60.

    Raises
    ------
    ParameterError
        The variable is set to something other than a positive number.
    """
    setting = os.environ.get(IMPORT_TIMEOUT_VARIABLE, "").strip()
    if not setting:
        return DEFAULT_IMPORT_TIMEOUT
    try:
        seconds = float(setting)
    except ValueError:
        seconds = math.nan
    if not (seconds > 0 and math.isfinite(seconds)):
        raise ParameterError(
            f"{IMPORT_TIMEOUT_VARIABLE} must be a positive number of seconds, not {setting!r}"
        )
    return seconds


class _TimeUp(BaseException):
    """Raised by the alarm in a block past its time (not an Exception: plugins do not catch it)."""


@contextlib.contextmanager
def time_limit(seconds: float, what: str) -> Iterator[None]:
    """Stop the block with a :class:`PluginError` "``what``: still running after N s".

    A hang at import would otherwise stop the run before any task timeout applies. The limit is
    a SIGALRM timer, so it holds only in the main thread of a POSIX process with no other timer
    running (elsewhere, e.g. in dask's worker threads, the block runs unlimited), and it
    interrupts Python code and blocking calls but not a C extension that never returns to the
    interpreter.
    """
    if (
        not hasattr(signal, "setitimer")
        or threading.current_thread() is not threading.main_thread()
        or signal.getitimer(signal.ITIMER_REAL)[0] > 0
    ):
        yield
        return
    armed = True

    def expire(signum: int, frame: object) -> None:
        if armed:
            raise _TimeUp

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _TimeUp:
        raise PluginError(
            f"{what}: still running after {seconds:g} s (a hang? "
            f"{IMPORT_TIMEOUT_VARIABLE} sets the limit)"
        ) from None
    finally:
        armed = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        if previous is not None:  # None: a handler not set from Python, which cannot be restored
            signal.signal(signal.SIGALRM, previous)
