"""Benchmark suite files (TOML): which datasets, algorithm configurations and metrics to run.

A suite file::

    [suite]
    name = "quickstart"               # names the default run directory runs/<name>
    run_dir = "runs/quickstart"       # optional; relative paths start from the current directory
    output = "image"                  # "image" (clip + round) or "raw", see docs/conventions.md
    keep_fused = "all"                # fused images written: "all" (the default; samples' own
                                      # candidate images too), "none" or a list of algorithm labels
    timeout = 900                     # seconds per task (fusing one sample with one configuration
                                      # and scoring it); > 0 and ≤ 1000000, 900 by default
    plugins = ["my_plugins.py"]       # modules to import first (dotted names, or .py files
                                      # relative to the suite file); workers import them too
    register = false                  # true: register each sample's sources to its first by
                                      # mutual information and crop to the common view before
                                      # fusing (fusebench.bench.align)
    colour = "luminance"              # how colour images are scored: "luminance" (the default)
                                      # or "per-channel" (VIFB's and MEFB's MATLAB code)
    metrics = ["rmse", "psnr", {name = "ssim"}]   # "name[:variant]" or a table with parameters
                                      # and an optional label ({name = "psnr_sources",
                                      # variant = "vifb", label = "Psnr"}: tables show the label)

    [[datasets]]
    name = "bars"
    size = 256                        # any further key is a dataset parameter, except:
    samples = ["bars"]                # only these sample ids; exclude = [...]: all but these
    limit = 10                        # at most the first 10 samples
    skip_invalid = false              # true: leave out (and report) samples the loader rejects

    [[algorithms]]
    name = "laplacian"
    levels = [3, 4]                   # an array: a parameter grid, one configuration per value
    rule = ["max-abs", "consistency"]

    [[algorithms]]
    name = "rolp:toet"                # "name:variant", or name = "rolp" + variant = "toet"
    label = "rolp-toet-3"             # optional column label
    levels = 3

    [[results]]                       # ready-made fused images, scored beside the algorithms
    pattern = "VIFB/output/fused_images/{id}_{method}.jpg"   # {method} becomes the label
    [[results]]
    label = "MyNet"                   # a fixed label when the pattern has no {method}
    pattern = "{root}/../mynet/{id}.*"   # {root}: the dataset's root; extensions may be globs
    datasets = ["vifb"]               # dataset labels whose samples it serves (default: all)

Results patterns (:mod:`fusebench.datasets.results`) are relative to the suite file's folder
(or absolute); their files are read where they are and their scores keyed by the files' content.

``metrics`` may also be a top-level key (it must then precede the first table, as TOML requires)
or an array of tables ``[[metrics]]``. Each entry is ``"name[:variant]"`` or a table with ``name``,
optional ``variant`` and the metric's parameters.

Parameter grids (``[[algorithms]]`` only): an array given for a parameter whose default is not a
sequence, or an array of arrays for one whose default is (``sizes = [[3, 5], [7, 9]]``), lists
values to try. The entry expands to the Cartesian product of its grids, in the order the
parameters appear in the table and the values in the order listed. Default labels name every
non-default parameter (``laplacian(levels=3,rule=consistency)``); a given ``label = "lap"``
becomes ``lap(levels=3,rule=consistency)``, naming the grid parameters only.

A dataset with a parameter ``root`` reads a folder: ``root`` must name an existing directory
(relative to the current directory; kept as an absolute path), and the ``root`` argument of
:func:`load_suite` (the CLI's ``--root``) replaces it for every such dataset.

Every name and parameter is checked against the registries when the suite is read, so a typo
fails before any computation: by :meth:`fusebench.registry.Plugin.bind`, the rule the plugins are
called with (declared ranges, choices, each plugin's check of its parameters together), so that
what is valid here is not rejected for its values when the datasets are loaded. All problems are
reported together, each with its line in the file.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..color import COLOUR_MODES
from ..datasets.results import parse_pattern, split_static
from ..errors import FuseBenchError
from ..images import OUTPUT_MODES
from ..plugin_imports import import_plugins
from ..ranges import check_timeout
from ..registry import ALGORITHMS, DATASETS, METRICS, Plugin, Registry
from .selection import SampleSelection, split_selection
from .suite_config import (
    PluginConfig,
    ResultsConfig,
    Suite,
    SuiteProblem,
    SuiteValidationError,
    config_label,
)
from .toml_lines import TomlLines, entry_name

# the suite's configuration types live in suite_config; importing them from here still works
__all__ = [
    "ENTRY_KEYS",
    "PluginConfig",
    "ResultsConfig",
    "Suite",
    "SuiteProblem",
    "SuiteValidationError",
    "config_label",
    "load_suite",
    "parse_suite",
    "validate_suite",
]

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

SUITE_KEYS = (
    "name",
    "run_dir",
    "output",
    "keep_fused",
    "timeout",
    "plugins",
    "register",
    "colour",
    "metrics",
)
RENAMED_KEYS = {"output_mode": 'output_mode was renamed output ("image" or "raw")'}
TOP_LEVEL_KEYS = ("suite", "datasets", "algorithms", "results", "metrics")
RESULTS_KEYS = ("pattern", "label", "datasets")
DEFAULT_TIMEOUT = 900.0
# Keys of a [[datasets]] / [[algorithms]] / metric table that are not plugin parameters.
ENTRY_KEYS = ("name", "variant", "label")
PLAIN_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")
TOML_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)")


def load_suite(
    path: str | Path, run_dir: str | Path | None = None, root: str | Path | None = None
) -> Suite:
    """Read and validate a suite file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    run_dir : str or Path, optional
        Run directory overriding the file's ``[suite] run_dir``.
    root : str or Path, optional
        Folder replacing the ``root`` parameter of every dataset that has one.

    Returns
    -------
    Suite

    Raises
    ------
    SuiteValidationError
        Every problem found (missing or invalid file, unknown names or parameters ...).
    """
    suite, problems = _load(Path(path), run_dir, root)
    if problems:
        raise SuiteValidationError(str(path), problems)
    if suite is None:  # a suite is missing only with problems
        raise RuntimeError(f"{path}: neither a suite nor a problem found")
    return suite


def validate_suite(
    path: str | Path, run_dir: str | Path | None = None, root: str | Path | None = None
) -> list[SuiteProblem]:
    """The problems of a suite file, as :func:`load_suite` finds them.

    Parameters
    ----------
    path, run_dir, root
        As for :func:`load_suite`.

    Returns
    -------
    list of SuiteProblem
        Empty when the suite is valid.
    """
    return _load(Path(path), run_dir, root)[1]


def parse_suite(
    document: Mapping[str, Any],
    source: str = "<suite>",
    default_name: str = "suite",
    run_dir: str | Path | None = None,
    root: str | Path | None = None,
    text: str | None = None,
) -> Suite:
    """Validate a parsed suite document (the dict a TOML file gives).

    Parameters
    ----------
    document : mapping
        Tables ``suite``, ``datasets``, ``algorithms`` and the ``metrics`` list.
    source : str
        Name used in messages (the file name).
    default_name : str
        Suite name when ``[suite] name`` is absent.
    run_dir : str or Path, optional
        Run directory overriding ``[suite] run_dir``.
    root : str or Path, optional
        Folder replacing the ``root`` parameter of every dataset that has one.
    text : str, optional
        The file's text, to give each problem its line (None: problems have no line).

    Returns
    -------
    Suite

    Raises
    ------
    SuiteValidationError
        Every problem found.
    """
    content = json.dumps(document, sort_keys=True, default=str).encode()
    suite, problems = _Parser(document, text, run_dir, root).parse(
        source, default_name, hashlib.sha256(content).hexdigest()
    )
    if problems:
        raise SuiteValidationError(source, problems)
    if suite is None:  # a suite is missing only with problems
        raise RuntimeError(f"{source}: neither a suite nor a problem found")
    return suite


def _load(
    path: Path, run_dir: str | Path | None, root: str | Path | None
) -> tuple[Suite | None, list[SuiteProblem]]:
    try:
        data = path.read_bytes()
        text = data.decode("utf-8")
        document = tomllib.loads(text)
    except FileNotFoundError:
        return None, [SuiteProblem(None, "no such suite file")]
    except OSError as exc:
        return None, [SuiteProblem(None, f"cannot read suite file ({exc.strerror or exc})")]
    except UnicodeDecodeError:
        return None, [SuiteProblem(None, "cannot read suite file (not UTF-8 text)")]
    except tomllib.TOMLDecodeError as exc:
        position = TOML_POSITION.search(str(exc))
        if position is None:
            return None, [SuiteProblem(None, f"invalid TOML ({exc})")]
        message = TOML_POSITION.sub(f" (column {position[2]})", str(exc))
        return None, [SuiteProblem(int(position[1]), f"invalid TOML: {message}")]
    except ValueError:  # tomllib converts digits with int(), which refuses thousands of them
        limit = sys.get_int_max_str_digits()
        return None, [SuiteProblem(None, f"invalid TOML: an integer of more than {limit} digits")]
    return _Parser(document, text, run_dir, root).parse(
        str(path), path.stem, hashlib.sha256(data).hexdigest()
    )


class _Parser:
    """Validates one suite document, collecting problems instead of stopping at the first."""

    def __init__(
        self,
        document: Mapping[str, Any],
        text: str | None,
        run_dir: str | Path | None,
        root: str | Path | None,
    ):
        self.document = document
        self.lines = TomlLines(text)
        self.run_dir = run_dir
        self.root = root
        self.root_used = False
        self.problems: list[SuiteProblem] = []

    def problem(self, line: int | None, message: str) -> None:
        self.problems.append(SuiteProblem(line, message))

    def parse(
        self, source: str, default_name: str, content_hash: str
    ) -> tuple[Suite | None, list[SuiteProblem]]:
        document, lines = self.document, self.lines
        for key in document:
            if key not in TOP_LEVEL_KEYS:
                self.problem(
                    lines.table_line(key) or lines.key_line(key, -1),
                    f"unknown key {key} at the top level; valid: {', '.join(TOP_LEVEL_KEYS)}",
                )
        suite_header = lines.table_header("suite")
        settings = document.get("suite", {})
        if not isinstance(settings, Mapping):
            self.problem(lines.key_line("suite", -1), "[suite] must be a table")
            settings = {}

        def setting_line(key: str) -> int | None:
            return lines.key_line(key, suite_header)

        for key in settings:
            if key not in SUITE_KEYS:
                self.problem(
                    setting_line(key),
                    RENAMED_KEYS.get(key)
                    or f"unknown key {key} in [suite]; valid: {', '.join(SUITE_KEYS)}",
                )
        name = settings.get("name", default_name)
        if not isinstance(name, str) or not PLAIN_NAME.fullmatch(name):
            self.problem(
                setting_line("name"),
                f"[suite] name must be a plain name (letters, digits, '.', '_', '-'), got {name!r}",
            )
            name = default_name
        output = settings.get("output", "image")
        if output not in OUTPUT_MODES:
            self.problem(
                setting_line("output"),
                '[suite] output is now "image" or "raw" (what the metrics see), '
                f"got {output!r}; the run directory is run_dir",
            )
        run_dir = settings.get("run_dir", f"runs/{name}")
        if not isinstance(run_dir, str) or not run_dir:
            self.problem(
                setting_line("run_dir"),
                f"[suite] run_dir must be a directory path, got {run_dir!r}",
            )
        timeout = settings.get("timeout", DEFAULT_TIMEOUT)
        try:
            timeout = check_timeout(timeout, "[suite] timeout")
        except FuseBenchError as exc:
            self.problem(setting_line("timeout"), str(exc))
        register = settings.get("register", False)
        if not isinstance(register, bool):
            self.problem(
                setting_line("register"),
                f"[suite] register must be true or false, got {register!r}",
            )

        colour = settings.get("colour", "luminance")
        if colour not in COLOUR_MODES:
            self.problem(
                setting_line("colour"),
                f"[suite] colour must be one of "
                f"{', '.join(map(repr, COLOUR_MODES))}, got {colour!r}",
            )

        plugins = self.plugins(settings.get("plugins", []), source, setting_line("plugins"))
        # the cross-checks (--root, keep_fused) only speak when their section is otherwise valid
        before = len(self.problems)
        datasets = self.section(document.get("datasets", []), DATASETS)
        if self.root is not None and not self.root_used and len(self.problems) == before:
            self.problem(None, "--root given, but no dataset of the suite takes a root")
        before = len(self.problems)
        algorithms = self.section(document.get("algorithms", []), ALGORITHMS)
        keep = settings.get("keep_fused", "all")
        keep_fused = self.keep_fused(
            keep, algorithms, setting_line("keep_fused"), checked=len(self.problems) == before
        )
        if "metrics" in settings:
            if "metrics" in document:
                self.problem(
                    setting_line("metrics"),
                    "metrics are listed both at the top level and in [suite]; keep one list",
                )
            metrics = self.section(settings["metrics"], METRICS, header=suite_header, tables=False)
        else:
            metrics = self.section(document.get("metrics", []), METRICS)
        results = self.results(
            document.get("results", []), datasets, algorithms, _suite_folder(source)
        )
        if results and register:
            self.problem(
                setting_line("register"),
                "[suite] register = true aligns and crops the "
                "sources, which [[results]] images were not made "
                "from; register their sources apart",
            )
        if not document.get("datasets"):
            self.problem(None, "no [[datasets]] listed")
        if not settings.get("metrics", document.get("metrics")):
            self.problem(None, 'no metrics listed (e.g. metrics = ["rmse", "ssim"] in [suite])')
        if self.problems:
            return None, sorted(self.problems, key=lambda p: (p.line is None, p.line or 0))
        return Suite(
            name,
            Path(self.run_dir if self.run_dir is not None else run_dir),
            output,
            keep_fused,
            keep == "all",
            float(timeout),
            datasets,
            algorithms,
            metrics,
            source,
            content_hash,
            plugins,
            register,
            results,
            colour,
        ), []

    def plugins(self, value: Any, source: str, line: int | None) -> tuple[str, ...]:
        """Import the suite's plugin modules before its names are checked.

        Plugins are module names or .py files, the files relative to the suite file.
        """
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            self.problem(
                line, f"[suite] plugins must be a list of module names or .py files, got {value!r}"
            )
            return ()
        base = _suite_folder(source)
        plugins = tuple(
            str((base / spec).resolve()) if spec.endswith(".py") else spec for spec in value
        )
        try:
            import_plugins(plugins)
        except FuseBenchError as exc:
            self.problem(line, str(exc))
        return plugins

    def results(
        self,
        entries: Any,
        datasets: tuple[PluginConfig, ...],
        algorithms: tuple[PluginConfig, ...],
        base: Path,
    ) -> tuple[ResultsConfig, ...]:
        """Validate the ``[[results]]`` tables: pattern, label, dataset labels, folders."""
        if not isinstance(entries, list):
            self.problem(self.lines.key_line("results", -1), "results must be [[results]] tables")
            return ()
        places = self.lines.places("results", entries, -1)
        configs, labels = [], {config.label for config in algorithms}
        by_label = {config.label: config for config in datasets}
        for number, (entry, (line, header)) in enumerate(zip(entries, places), start=1):
            where = f"results #{number}"

            # the defaults bind this entry's place (the closure is only called in this iteration)
            def key_line(
                key: str, header: int | None = header, line: int | None = line
            ) -> int | None:
                return (self.lines.key_line(key, header) if header is not None else None) or line

            if not isinstance(entry, Mapping):
                self.problem(line, f'{where}: expected a table with pattern = "..."')
                continue
            before = len(self.problems)
            for key in entry:
                if key not in RESULTS_KEYS:
                    self.problem(
                        key_line(key),
                        f"{where}: unknown key {key}; valid: {', '.join(RESULTS_KEYS)}",
                    )
            try:
                pattern = parse_pattern(entry.get("pattern"), entry.get("label"))
            except FuseBenchError as exc:
                self.problem(key_line("pattern"), f"{where}: {exc}")
                continue
            served = entry.get("datasets", [])
            if not isinstance(served, list) or not all(isinstance(d, str) for d in served):
                self.problem(
                    key_line("datasets"),
                    f"{where}: datasets must be a list of dataset labels, got {served!r}",
                )
                continue
            unknown = [label for label in served if label not in by_label]
            if unknown:
                self.problem(
                    key_line("datasets"),
                    f"{where}: unknown dataset label(s) {', '.join(map(repr, unknown))}; "
                    f"labels: {', '.join(by_label) or 'none'}",
                )
                continue
            if pattern.label is not None:
                if pattern.label in labels:
                    self.problem(
                        key_line("label"),
                        f"{where}: label {pattern.label!r} is already "
                        "an algorithm's or another result's label",
                    )
                labels.add(pattern.label)
            for dataset in [by_label[label] for label in served] or list(datasets):
                root = dataset.params.get("root")
                if pattern.uses_root and not root:
                    self.problem(
                        key_line("pattern"),
                        f"{where}: {{root}} needs a root folder, and "
                        f"dataset {dataset.label} has none",
                    )
                    continue
                folder = split_static(pattern.resolve(base, root))[0]
                if not folder.is_dir():
                    self.problem(key_line("pattern"), f"{where}: folder {folder} does not exist")
                if not pattern.uses_root:
                    break  # the same folder for every dataset
            if len(self.problems) == before:
                configs.append(ResultsConfig(pattern, tuple(served), base))
        return tuple(configs)

    def keep_fused(
        self, value: Any, algorithms: tuple[PluginConfig, ...], line: int | None, checked: bool
    ) -> frozenset[str]:
        """Resolve ``keep_fused`` to labels; unknown labels are a problem when ``checked``."""
        labels = [config.label for config in algorithms]
        if value == "all":
            return frozenset(labels)
        if value == "none":
            return frozenset()
        if not isinstance(value, list) or not all(isinstance(label, str) for label in value):
            self.problem(
                line,
                '[suite] keep_fused must be "all", "none" or a list of algorithm labels, '
                f"got {value!r}",
            )
            return frozenset()
        unknown = [label for label in value if label not in labels]
        if unknown and checked:
            self.problem(
                line,
                f"[suite] keep_fused names unknown algorithm label(s) "
                f"{', '.join(map(repr, unknown))}; labels: {', '.join(labels) or 'none'}",
            )
        return frozenset(value)

    def section(
        self, entries: Any, registry: Registry, header: int = -1, tables: bool = True
    ) -> tuple[PluginConfig, ...]:
        """Validate the entries of one section; labels (metrics: name and variant) must be unique.

        ``header`` and ``tables`` say where the entries are written
        (:meth:`.toml_lines.TomlLines.places`).
        """
        section = f"{registry.kind}s"
        if not isinstance(entries, list):
            self.problem(
                self.lines.key_line(section, header),
                f"{section} must be a list (use [[{section}]] tables)",
            )
            return ()
        places = self.lines.places(section, entries, header, tables)
        configs, seen, repeated = [], set(), set()
        for number, (entry, (line, entry_header)) in enumerate(zip(entries, places), start=1):
            name = entry_name(entry)
            where = f"{registry.kind} #{number}" + (f" ({name})" if name else "")
            for config in self.entry(entry, registry, where, line, entry_header):
                if config.label in seen and config.label not in repeated:
                    repeated.add(config.label)
                    hint = (
                        "list each metric variant once"
                        if registry is METRICS
                        else 'give the entries distinct labels (label = "...")'
                    )
                    self.problem(line, f"{where}: {config.label!r} listed more than once; {hint}")
                seen.add(config.label)
                configs.append(config)
        return tuple(configs)

    def entry(
        self, entry: Any, registry: Registry, where: str, line: int | None, header: int | None
    ) -> list[PluginConfig]:
        """The configurations of one entry (several for a parameter grid); none after a problem."""

        def key_line(key: str) -> int | None:
            return (self.lines.key_line(key, header) if header is not None else None) or line

        if isinstance(entry, str):
            entry = {"name": entry}
        if not isinstance(entry, Mapping):
            self.problem(line, f"{where}: expected a name or a table, got {entry!r}")
            return []
        name, variant, label = (entry.get(key) for key in ENTRY_KEYS)
        if not isinstance(name, str) or not name:
            self.problem(line, f'{where}: missing name = "..."')
            return []
        if variant is not None and not isinstance(variant, str):
            self.problem(key_line("variant"), f"{where}: variant must be a string, got {variant!r}")
            return []
        before = len(self.problems)
        if label is not None and (not isinstance(label, str) or not label.strip()):
            self.problem(
                key_line("label"), f"{where}: label must be a non-empty string, got {label!r}"
            )
        given = {k: v for k, v in entry.items() if k not in ENTRY_KEYS}
        if "metrics" in given and registry is not METRICS:
            # TOML puts a `metrics = [...]` line written after a table header into that table.
            self.problem(
                key_line("metrics"),
                f"{where}: metrics belong in [suite] (or at the top level, before the first table)",
            )
            del given["metrics"]
        try:
            plugin = registry.get(name, variant)
        except FuseBenchError as exc:
            self.problem(line, f"{where}: {exc}")
            return []
        selection = SampleSelection()
        if registry is DATASETS:  # samples, exclude, limit, skip_invalid: which samples to run
            selection, given, wrong = split_selection(given, plugin.params)
            for key, message in wrong:
                self.problem(key_line(key), f"{where}: {message}")

        root_line = key_line("root")
        if registry is DATASETS and self.root is not None and "root" in plugin.params:
            given["root"] = str(self.root)
            root_line = line  # the folder came from the command line, not from this entry
            self.root_used = True
        values, grids = {}, {}
        for key, value in given.items():
            if _is_grid(plugin, key, value):
                if registry is not ALGORITHMS:
                    self.problem(
                        key_line(key),
                        f"{where}: {key}: parameter grids (arrays of values) "
                        f"are only for [[algorithms]]",
                    )
                    continue
                if not value:
                    self.problem(
                        key_line(key), f"{where}: {key} = [] is an empty grid (no value to try)"
                    )
                    continue
                grids[key] = tries = [_from_toml(v) for v in value]
            else:
                values[key] = _from_toml(value)
                tries = [values[key]]
            for candidate in tries:
                try:  # each value alone; the plugin's check of them together comes below
                    plugin.bind({key: candidate}, partial=True)
                except FuseBenchError as exc:
                    # the entry is named already; drop the plugin prefix the registry adds
                    message = str(exc).removeprefix(f"{plugin.kind} {plugin.key}: ")
                    self.problem(
                        root_line if key == "root" else key_line(key), f"{where}: {message}"
                    )
        if len(self.problems) > before:
            return []

        configs, rejected = [], set()
        for combination in itertools.product(*grids.values()):
            try:  # the plugin's check of the values together (inner < outer, a dataset's names)
                bound = plugin.bind({**values, **dict(zip(grids, combination))})
            except FuseBenchError as exc:
                message = str(exc).removeprefix(f"{plugin.kind} {plugin.key}: ")
                if message not in rejected:  # once, however many grid points it rejects
                    self.problem(line, f"{where}: {message}")
                rejected.add(message)
                continue
            params = {k: bound[k] for k in given if bound[k] != plugin.params[k]}
            if registry is DATASETS and params.get("root"):
                # absolute, so that workers, reports and exports run elsewhere find the same folder
                params["root"] = os.path.abspath(Path(params["root"]).expanduser())
            if label is None:
                # several configurations of one algorithm are the norm (levels, rules), so their
                # parameters go into the label; a dataset or metric is named by itself
                text = _default_label(
                    plugin.name,
                    plugin.variant,
                    registry.default_variant(plugin.name),
                    params if registry is ALGORITHMS else {},
                )
            else:
                text = config_label(label, {k: bound[k] for k in grids})
            configs.append(PluginConfig(text, plugin.name, plugin.variant, params, selection))
        if registry is DATASETS and "root" in plugin.params:
            self.check_root(plugin.bind(values, partial=True)["root"], where, root_line)
        return [] if rejected else configs

    def check_root(self, root: Any, where: str, line: int | None) -> None:
        if not str(root):
            self.problem(line, f'{where}: no root folder given (root = "..." or --root)')
        elif not Path(root).expanduser().exists():
            self.problem(line, f"{where}: root folder {str(root)!r} does not exist")
        elif not Path(root).expanduser().is_dir():
            self.problem(line, f"{where}: root {str(root)!r} is not a folder")


def _suite_folder(source: str) -> Path:
    """Where a suite's relative file names start: its file's folder (else the current one)."""
    return Path(source).parent.absolute() if Path(source).is_file() else Path.cwd()


def _is_grid(plugin: Plugin, key: str, value: Any) -> bool:
    """An array for a scalar parameter, or an array of arrays for a sequence parameter."""
    if not isinstance(value, list) or key not in plugin.defaults:
        return False
    if isinstance(plugin.defaults[key], (tuple, list)):
        return bool(value) and all(isinstance(v, list) for v in value)
    return True


def _from_toml(value: Any) -> Any:
    """TOML arrays become tuples, the registries' type for sequence parameters."""
    return tuple(_from_toml(v) for v in value) if isinstance(value, list) else value


def _default_label(name: str, variant: str, default_variant: str, params: Mapping[str, Any]) -> str:
    """``name[:variant][(k=v,...)]``: the variant when it is not the default, then ``params``."""
    return config_label(name if variant == default_variant else f"{name}:{variant}", params)
