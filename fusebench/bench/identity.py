"""A plugin's identity: what names the version of its code in the keys of its results.

- fusebench's own plugins (modules ``fusebench.*``): ``fusebench==<version>``. The fusebench
  version is in every key already, so built-in results keep the keys they always had (run
  directories of built-in suites resume as before).
- A plugin whose module is a file that an installed distribution installed (listed in its
  ``RECORD``): ``<distribution>==<version>``.
- Any other plugin: ``sha256:<hex>`` of its source. That is a suite's ``plugins = [...]`` file, a
  module outside every distribution, an editable install (``pip install -e``: its ``RECORD``
  lists no source file, and its version does not change with its code), or a checkout that
  shadows an installed copy (``PYTHONPATH``). The source is the file of the module that defines
  the function (its SHA-256, as ``sha256sum`` prints it) or, for a module inside a package, every
  ``.py`` file of its top-level package.

A suite's plugin file is named by the bytes it was imported from (``import_plugins`` imports an
edited file again). Any other module is hashed the first time a plan names it in a process; one
edited after that, in a process that still runs its old code (a notebook), is an error rather than
results keyed by code that did not compute them.

Modules that a plugin imports from outside its package (a helper module beside a plugin file) are
not part of its identity; neither are the versions of the libraries it calls.
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from .. import __version__
from ..errors import FuseBenchError
from ..plugin_imports import PLUGIN_FILE_HASH
from ..registry import Plugin, provider

BUILTIN_PACKAGE = "fusebench"
BUILTIN_IDENTITY = f"{BUILTIN_PACKAGE}=={__version__}"
# (module, id of the function) → (the function, kept alive so that its id stays its own, and its
# source hash when a plan first named it in this process)
_first_seen: dict[tuple[str, int], tuple[object, str]] = {}


def is_builtin(plugin: Plugin) -> bool:
    """True for fusebench's own plugins (defined in a module of the ``fusebench`` package)."""
    module = getattr(plugin.func, "__module__", None) or ""
    return module == BUILTIN_PACKAGE or module.startswith(BUILTIN_PACKAGE + ".")


class Identities:
    """The identities of the plugins of one plan, each module's source hashed once.

    Attributes
    ----------
    found : dict
        ``(kind, "name:variant")`` → identity, for every plugin asked about.
    """

    def __init__(self) -> None:
        self.found: dict[tuple[str, str], str] = {}
        self._plugins: dict[tuple[str, str], Plugin] = {}
        self._modules: dict[str, str] = {}  # module name → identity
        self._installed: dict[str, set[Path]] = {}  # distribution → the files it installed

    def of(self, plugin: Plugin) -> str:
        """The plugin's identity (module docstring)."""
        known = self.found.get((plugin.kind, plugin.key))
        if known is None:
            known = self._identify(plugin)
            self.found[(plugin.kind, plugin.key)] = known
            self._plugins[(plugin.kind, plugin.key)] = plugin
        return known

    def key_parts(self, plugin: Plugin) -> tuple[str, ...]:
        """What the plugin adds to the keys of its results: nothing for a built-in."""
        identity = self.of(plugin)
        return () if is_builtin(plugin) else (identity,)

    def records(self) -> list[dict[str, Any]]:
        """The plugins asked about that are not fusebench's own, for the run's provenance.

        Returns
        -------
        list of dict
            Per plugin, sorted: kind, plugin (``name:variant``), identity, module, the file it
            was read from, and the distribution and version that provide it (None for code
            outside one).
        """
        records = []
        for (kind, key), identity in sorted(self.found.items()):
            plugin = self._plugins[(kind, key)]
            if is_builtin(plugin):
                continue
            file = _module_file(sys.modules.get(getattr(plugin.func, "__module__", None) or ""))
            records.append(
                {
                    "kind": kind,
                    "plugin": key,
                    "identity": identity,
                    **provider(plugin),
                    "file": None if file is None else str(file),
                }
            )
        return records

    def _identify(self, plugin: Plugin) -> str:
        if is_builtin(plugin):
            return BUILTIN_IDENTITY
        name = getattr(plugin.func, "__module__", None) or ""
        module = sys.modules.get(name)
        file = _module_file(module)
        if file is None:  # defined interactively, or not by Python code: its own source
            return "sha256:" + _function_hash(plugin)
        if name not in self._modules:
            self._modules[name] = self._versioned(plugin, file) or "sha256:" + _imported_hash(
                plugin, module, file
            )
        return self._modules[name]

    def _versioned(self, plugin: Plugin, file: Path) -> str | None:
        """``dist==version`` when ``file`` is one its distribution installed, else None."""
        found = provider(plugin)
        distribution, version = found["distribution"], found["version"]
        if distribution is None or version is None:
            return None
        if distribution not in self._installed:
            self._installed[distribution] = _installed_files(distribution)
        return f"{distribution}=={version}" if file in self._installed[distribution] else None


def _module_file(module: ModuleType | None) -> Path | None:
    file = getattr(module, "__file__", None)
    return Path(file).resolve() if isinstance(file, str) and Path(file).is_file() else None


def _installed_files(distribution: str) -> set[Path]:
    """The files a distribution's ``RECORD`` lists, resolved (empty when it lists none)."""
    try:
        found = metadata.distribution(distribution)
    except metadata.PackageNotFoundError:
        return set()
    return {Path(str(found.locate_file(path))).resolve() for path in found.files or ()}


def _imported_hash(plugin: Plugin, module: ModuleType | None, file: Path) -> str:
    """The source hash of the code that runs, for a plugin outside a distribution.

    The bytes a plugin file was imported from; else the source now, checked against the source
    when a plan first named the plugin.

    Raises
    ------
    FuseBenchError
        The source changed since, while this process runs the code it imported before.
    """
    recorded = getattr(module, PLUGIN_FILE_HASH, None)
    if isinstance(recorded, str):
        return recorded
    digest = _source_hash(module, file)
    name = getattr(module, "__name__", "")
    first = _first_seen.setdefault((name, id(plugin.func)), (plugin.func, digest))[1]
    if first != digest:
        raise FuseBenchError(
            f"{plugin.kind} {plugin.key}: module {name} ({file}) changed since this process "
            "imported it; restart the process so that its results are computed by the code "
            "they are keyed by"
        )
    return digest


def _source_hash(module: ModuleType | None, file: Path) -> str:
    """SHA-256 of a module's file, or of every ``.py`` file of its top-level package.

    A package's hash is that of the lines ``<sha256>  <path>`` (paths relative to the package's
    folder, sorted), as ``sha256sum`` prints them.
    """
    name = getattr(module, "__name__", "")
    top = sys.modules.get(name.partition(".")[0])
    folders = [Path(folder) for folder in getattr(top, "__path__", None) or ()]
    if not folders:  # a top-level module: a plugin file, a script, a single-file module
        return hashlib.sha256(file.read_bytes()).hexdigest()
    lines = sorted(
        f"{hashlib.sha256(path.read_bytes()).hexdigest()}  {path.relative_to(folder)}\n"
        for folder in folders
        for path in folder.rglob("*.py")
        if path.is_file()
    )
    return hashlib.sha256("".join(lines).encode()).hexdigest()


def _function_hash(plugin: Plugin) -> str:
    """SHA-256 of the function's source, else of its name (code without source)."""
    func: Any = inspect.unwrap(plugin.func)
    try:
        text = inspect.getsource(func)
    except (OSError, TypeError):
        text = f"{getattr(func, '__module__', '')}.{getattr(func, '__qualname__', repr(func))}"
    return hashlib.sha256(text.encode()).hexdigest()


def identity_line(record: dict[str, Any]) -> str:
    """One plugin of a run's provenance as text: kind, plugin, identity and where it was read.

    Examples
    --------
    >>> identity_line({"kind": "metric", "plugin": "sf:default", "identity": "sf-lab==1.2",
    ...                "module": "sf_lab.metrics", "file": "/site/sf_lab/metrics.py"})
    'metric sf:default: sf-lab==1.2 (/site/sf_lab/metrics.py)'
    """
    return f"{record.get('kind')} {record.get('plugin')}: {identity_text(record)}"


def identity_text(record: dict[str, Any]) -> str:
    """A plugin's identity and the file (else the module) it was read from."""
    where = record.get("file") or record.get("module") or "?"
    return f"{record.get('identity')} ({where})"
