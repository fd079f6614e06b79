"""Benchmark suite files (TOML): which datasets, algorithm configurations and metrics to run.

A suite file::

    [suite]
    name = "quickstart"               # names the default run directory runs/<name>
    output = "runs/quickstart"        # optional; relative paths are relative to the current directory
    output_mode = "image"             # "image" (clip + round, the default) or "raw" (SPEC §1)
    metrics = ["rmse", "psnr", {name = "ssim"}]   # "name[:variant]" or a table with parameters

    [[datasets]]
    name = "bars"
    size = 256                        # any further key is a dataset parameter

    [[algorithms]]
    name = "laplacian"
    levels = 4                        # any further key is an algorithm parameter

    [[algorithms]]
    name = "rolp:toet"                # "name:variant", or name = "rolp" + variant = "toet"
    label = "rolp-toet-3"             # optional column label
    levels = 3

``metrics`` may also be a top-level key (it must then precede the first table, as TOML requires)
or an array of tables ``[[metrics]]``. Each entry is ``"name[:variant]"`` or a table with ``name``,
optional ``variant`` and the metric's parameters.

Every name and parameter is checked against the registries when the suite is read, so a typo
fails before any computation, with a message naming the suite file.
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..errors import FuseBenchError, SuiteError
from ..registry import ALGORITHMS, DATASETS, METRICS, Registry

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

OUTPUT_MODES = ("image", "raw")
SUITE_KEYS = ("name", "output", "output_mode", "metrics")
TOP_LEVEL_KEYS = ("suite", "datasets", "algorithms", "metrics")
# Keys of a [[datasets]] / [[algorithms]] / metric table that are not plugin parameters.
ENTRY_KEYS = ("name", "variant", "label")
PLAIN_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


@dataclass(frozen=True)
class PluginConfig:
    """One configured plugin of a suite: a dataset, an algorithm configuration or a metric.

    Attributes
    ----------
    label : str
        How results and tables name this configuration, unique within its kind in a suite.
        Default: the name, with the variant when it is not the default (``rolp:toet``) and, for
        algorithms, the non-default parameters (``laplacian(levels=3,rule=consistency)``).
    name, variant : str
        The registered plugin (``variant`` always explicit, e.g. ``"default"``).
    params : dict
        The parameters that differ from the plugin's defaults, converted to the defaults' types.
    """

    label: str
    name: str
    variant: str
    params: Mapping[str, Any]

    @property
    def key(self) -> str:
        """``name:variant``, the registry address."""
        return f"{self.name}:{self.variant}"

    @property
    def params_json(self) -> str:
        """The non-default parameters as compact JSON with sorted keys (``"{}"`` when none)."""
        return json.dumps(dict(self.params), sort_keys=True, separators=(",", ":"), default=str)


@dataclass(frozen=True)
class Suite:
    """A validated benchmark suite.

    Attributes
    ----------
    name : str
        Suite name.
    output : Path
        Run directory (results.csv, fused/ ...).
    output_mode : str
        ``"image"`` or ``"raw"``: what the metrics see of the fused array.
    datasets, algorithms, metrics : tuple of PluginConfig
        In the order of the suite file. ``algorithms`` may be empty when every sample brings its
        own candidate images (``sample.meta["candidates"]``).
    source : str
        Where the suite came from (its file name), used in messages.
    """

    name: str
    output: Path
    output_mode: str
    datasets: tuple[PluginConfig, ...]
    algorithms: tuple[PluginConfig, ...]
    metrics: tuple[PluginConfig, ...]
    source: str = "<suite>"


def load_suite(path: str | Path, output: str | Path | None = None) -> Suite:
    """Read and validate a suite file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    output : str or Path, optional
        Run directory overriding the file's ``[suite] output``.

    Returns
    -------
    Suite

    Raises
    ------
    SuiteError
        Missing or invalid file, unknown names or parameters; the message names the file.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            document = tomllib.load(handle)
    except FileNotFoundError:
        raise SuiteError(f"{path}: no such suite file") from None
    except OSError as exc:
        raise SuiteError(f"{path}: cannot read suite file ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SuiteError(f"{path}: invalid TOML ({exc})") from None
    return parse_suite(document, source=str(path), default_name=path.stem, output=output)


def parse_suite(document: Mapping[str, Any], source: str = "<suite>", default_name: str = "suite",
                output: str | Path | None = None) -> Suite:
    """Validate a parsed suite document (the dict a TOML file gives).

    Parameters
    ----------
    document : mapping
        Tables ``suite``, ``datasets``, ``algorithms`` and the ``metrics`` list.
    source : str
        Name used in error messages (the file name).
    default_name : str
        Suite name when ``[suite] name`` is absent.
    output : str or Path, optional
        Run directory overriding ``[suite] output``.

    Returns
    -------
    Suite
    """

    def fail(message: str) -> SuiteError:
        return SuiteError(f"{source}: {message}")

    _reject_unknown_keys(document, TOP_LEVEL_KEYS, "top level", fail)
    settings = document.get("suite", {})
    if not isinstance(settings, Mapping):
        raise fail("[suite] must be a table")
    _reject_unknown_keys(settings, SUITE_KEYS, "[suite]", fail)

    name = settings.get("name", default_name)
    if not isinstance(name, str) or not PLAIN_NAME.fullmatch(name):
        raise fail(f"[suite] name must be a plain name (letters, digits, '.', '_', '-'), got {name!r}")
    output_mode = settings.get("output_mode", "image")
    if output_mode not in OUTPUT_MODES:
        raise fail(f"[suite] output_mode must be one of {', '.join(OUTPUT_MODES)}, got {output_mode!r}")
    if output is None:
        output = settings.get("output", Path("runs") / name)
        if not isinstance(output, (str, Path)) or not str(output):
            raise fail(f"[suite] output must be a directory path, got {output!r}")

    if "metrics" in settings and "metrics" in document:
        raise fail("metrics are listed both at the top level and in [suite]; keep one list")
    datasets = _parse_entries(document.get("datasets", []), DATASETS, "datasets", fail)
    algorithms = _parse_entries(document.get("algorithms", []), ALGORITHMS, "algorithms", fail)
    metrics = _parse_entries(settings.get("metrics", document.get("metrics", [])), METRICS, "metrics",
                             fail)
    if not datasets:
        raise fail("no [[datasets]] listed")
    if not metrics:
        raise fail("no metrics listed (e.g. metrics = [\"rmse\", \"ssim\"] in [suite])")
    return Suite(name, Path(output), output_mode, datasets, algorithms, metrics, source)


def _reject_unknown_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str, fail) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise fail(f"unknown key(s) {', '.join(unknown)} in {where}; valid: {', '.join(allowed)}")


def _parse_entries(entries: Any, registry: Registry, section: str, fail) -> tuple[PluginConfig, ...]:
    """Validate the list of one section; labels (metrics: name and variant) must be unique."""
    if not isinstance(entries, list):
        raise fail(f"{section} must be a list (use [[{section}]] tables)")
    configs = []
    for number, entry in enumerate(entries, start=1):
        where = f"{section} #{number}"
        if isinstance(entry, str):
            entry = {"name": entry}
        if not isinstance(entry, Mapping):
            raise fail(f"{where}: expected a name or a table, got {entry!r}")
        try:
            configs.append(_parse_entry(entry, registry))
        except FuseBenchError as exc:
            raise fail(f"{where} ({entry.get('name', '?')}): {exc}") from None
    labels = [c.label for c in configs]
    duplicates = sorted({label for label in labels if labels.count(label) > 1})
    if duplicates:
        hint = ("list each metric variant once" if registry is METRICS
                else "give the entries distinct labels (label = \"...\")")
        raise fail(f"{section}: {', '.join(map(repr, duplicates))} listed more than once; {hint}")
    return tuple(configs)


def _parse_entry(entry: Mapping[str, Any], registry: Registry) -> PluginConfig:
    name, variant, label = (entry.get(key) for key in ENTRY_KEYS)
    if not isinstance(name, str) or not name:
        raise SuiteError("missing name = \"...\"")
    if variant is not None and not isinstance(variant, str):
        raise SuiteError(f"variant must be a string, got {variant!r}")
    if "metrics" in entry and registry is not METRICS:
        # TOML puts a `metrics = [...]` line written after a table header into that table.
        raise SuiteError("metrics belong in [suite] (or at the top level, before the first table)")
    if registry is METRICS and label is not None:
        raise SuiteError("metrics take no label; tables name them name[:variant]")
    plugin = registry.get(name, variant)
    given = {k: _from_toml(v) for k, v in entry.items() if k not in ENTRY_KEYS}
    bound = plugin.bind(given)
    params = {k: bound[k] for k in given if bound[k] != plugin.params[k]}
    if label is None:
        # several configurations of one algorithm are the norm (levels, rules), so their
        # parameters go into the label; a dataset or metric is named by itself
        label = _default_label(plugin.name, plugin.variant, registry.default_variant(plugin.name),
                               params if registry is ALGORITHMS else {})
    elif not isinstance(label, str) or not label.strip():
        raise SuiteError(f"label must be a non-empty string, got {label!r}")
    return PluginConfig(label, plugin.name, plugin.variant, params)


def _from_toml(value: Any) -> Any:
    """TOML arrays become tuples, the registries' type for sequence parameters."""
    return tuple(_from_toml(v) for v in value) if isinstance(value, list) else value


def _default_label(name: str, variant: str, default_variant: str, params: Mapping[str, Any]) -> str:
    """``name[:variant][(k=v,...)]``: the variant when it is not the default, then ``params``."""
    label = name if variant == default_variant else f"{name}:{variant}"
    if params:
        label += "(" + ",".join(f"{k}={_format_value(v)}" for k, v in sorted(params.items())) + ")"
    return label


def _format_value(value: Any) -> str:
    if isinstance(value, tuple):
        return "-".join(map(_format_value, value))
    return str(value).lower() if isinstance(value, bool) else str(value)
