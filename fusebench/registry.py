"""Name → plugin registries for fusion algorithms, metrics and datasets.

Built-in plugins register with the decorators below when their module is imported; third-party
plugins are found through the entry-point groups ``fusebench.algorithms``, ``fusebench.metrics`` and
``fusebench.datasets`` (an entry point names the module or decorated function to import, as pytest
plugins do). A plugin's tunable parameters are the keyword parameters of its function that have
defaults; the names the harness itself supplies (``sources``, ``fused``, ``data_range`` ...) are
not parameters.

Every plugin has a *variant*. A variant is either a different function registered under the same
name, or the same function with some parameters pinned
(``variants={"toet": {"select": "ratio-1"}}``, or for metrics
``register_metric(name, variant="toet", pins={...})``). The first variant registered under a name
is its default. Plugins are addressed as ``"name"`` or ``"name:variant"``.

Numeric parameters are checked before a plugin is called (:meth:`Plugin.bind`, the one place the
API, the CLI and suites go through): against the range the plugin declares
(``ranges={"levels": (1, 16)}``, a :class:`~fusebench.ranges.Range`), else as any finite number;
a plugin's ``check`` then sees the parameters together. Both are checked against the defaults when
the plugin registers.

Metrics carry a typed :class:`MetricInfo` per variant (``plugin.info``): direction, kind, the
harness inputs the function takes (read from its signature and checked against the kind when it is
registered, so a contradiction fails at import, not at scoring), range, citation, colour behaviour
and a one-line summary of how the variant differs.
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import importlib
import importlib.util
import inspect
import math
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from importlib import metadata
from importlib.metadata import entry_points, packages_distributions
from types import MappingProxyType
from typing import Any, TypeVar

from .errors import (
    FuseBenchError,
    ParameterError,
    RegistrationError,
    UnknownNameError,
)
from .plugin_imports import (
    PLUGIN_FILE_MODULE,
    import_timeout,
    time_limit,
)
from .plugin_imports import import_plugins as import_plugins  # its old address
from .plugin_params import (
    Numeric,
    RangeSpec,
    check_defaults,
    check_number,
    coerce_param,
    numbers_of,
)

DEFAULT_VARIANT = "default"
DIRECTIONS = ("higher", "lower", "zero")  # which value is best; "zero": closest to 0
DIRECTION_PHRASES = {
    "higher": "higher is better",
    "lower": "lower is better",
    "zero": "closest to 0 is best",
}
METRIC_KINDS = ("reference", "blind", "target", "fused")
# what the harness can pass a metric, in the order MetricInfo.inputs lists them
METRIC_INPUTS = ("fused", "sources", "reference", "target_mask", "data_range", "features")
# per kind: the images its function must take, and those it must not
KIND_IMAGES = {
    "reference": (("reference",), ("sources", "target_mask")),
    "blind": (("sources",), ("reference", "target_mask")),
    "target": (("target_mask",), ("reference",)),
    "fused": ((), ("sources", "reference", "target_mask")),
}
# a plugin function; the registration decorators return it unchanged
_PluginFunc = TypeVar("_PluginFunc", bound=Callable[..., Any])
# a plugin's check of its bound parameters together (inner < outer …); raises FuseBenchError
ParamCheck = Callable[[Mapping[str, Any]], None]


@dataclass(frozen=True)
class MetricInfo:
    """What one metric variant is, for the harness, reports and listings.

    Attributes
    ----------
    direction : {"higher", "lower", "zero"}
        Which values are better.
    kind : {"reference", "blind", "target", "fused"}
        What it scores against: a ground truth, the sources, the sample's target mask, or
        nothing (the fused image alone: entropy, spatial frequency …).
    inputs : tuple of str
        The harness-supplied arguments its function takes (:data:`METRIC_INPUTS`).
    range : tuple of float
        The values it can take.
    citation : str
        Where this variant's definition comes from.
    colour : bool
        True: it receives colour images as they are; False: the harness reduces them (the
        ``colour`` mode of :func:`fusebench.score`).
    summary : str
        One line: what the variant computes, or how it departs from the default.
    """

    direction: str
    kind: str
    inputs: tuple[str, ...]
    range: tuple[float, float] = (-math.inf, math.inf)
    citation: str = ""
    colour: bool = False
    summary: str = ""

    @property
    def takes_sources(self) -> bool:
        """True when the metric's function takes the sources."""
        return "sources" in self.inputs


@dataclass(frozen=True)
class Plugin:
    """A registered algorithm, metric or dataset: the function, its parameters and metadata."""

    kind: str
    name: str
    variant: str
    func: Callable[..., Any]
    defaults: Mapping[str, Any]
    fixed: Mapping[str, Any] = field(default_factory=dict)
    choices: Mapping[str, tuple[Any, ...]] = field(default_factory=dict)
    meta: Mapping[str, Any] = field(default_factory=dict)
    info: MetricInfo | None = None  # metrics only; ``meta`` then mirrors it as a mapping
    numbers: Mapping[str, Numeric] = field(default_factory=dict)  # every numeric parameter
    check: ParamCheck | None = None  # the parameters' check together, after each one's

    @property
    def key(self) -> str:
        """``name:variant``, the unambiguous address of this plugin."""
        return f"{self.name}:{self.variant}"

    @property
    def description(self) -> str:
        """A metric's summary, else the first line of the function's docstring."""
        if self.info is not None and self.info.summary:
            return self.info.summary
        return first_line(self.func)

    @property
    def params(self) -> dict[str, Any]:
        """Parameters a user may set, with their defaults (those pinned by the variant excluded)."""
        return {k: v for k, v in self.defaults.items() if k not in self.fixed}

    def bind(
        self, params: Mapping[str, Any] | None = None, *, partial: bool = False
    ) -> dict[str, Any]:
        """Validate user parameters and return the full keyword set for the function.

        String values (from the CLI or a suite file) are converted to the type of the default.
        Numbers are checked against their range (:attr:`numbers`) before anything uses them.

        Parameters
        ----------
        params : mapping, optional
            Parameter name → value.
        partial : bool
            ``params`` are some of a configuration's: each is checked, but not the plugin's
            :attr:`check` of all of them together (a suite checks its entries key by key).

        Raises
        ------
        ParameterError
            A value of the wrong type, outside its range or its choices, a pinned parameter, or
            parameters that the plugin's check rejects together.
        UnknownNameError
            An unknown parameter.
        """
        params = dict(params or {})
        pinned = sorted(set(params) & set(self.fixed))
        if pinned:
            raise ParameterError(
                f"{self.kind} {self.key}: parameter(s) {', '.join(pinned)} are fixed by the variant"
            )
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            valid = ", ".join(sorted(self.params)) or "none"
            raise UnknownNameError(
                f"{self.kind} {self.key}: unknown parameter(s) {', '.join(unknown)}; valid: {valid}"
            )
        bound = {**self.defaults, **self.fixed}
        for name, value in params.items():
            spec = self.numbers.get(name)
            bound[name] = (
                coerce_param(self, name, value)
                if spec is None
                else check_number(self, name, value, spec)
            )
        for name, allowed in self.choices.items():
            if bound[name] not in allowed:
                raise ParameterError(
                    f"{self.kind} {self.key}: {name}={bound[name]!r} is not one of "
                    f"{', '.join(map(repr, allowed))}"
                )
        if self.check is not None and not partial:
            try:
                self.check(MappingProxyType(bound))
            except FuseBenchError as exc:
                # checks shared with the function name it ("folder: ..."): named once here
                message = str(exc).removeprefix(f"{self.name}: ")
                raise type(exc)(f"{self.kind} {self.key}: {message}") from None
        return bound

    def param_range(self, name: str) -> str | None:
        """The declared range of parameter ``name`` in interval notation (``[1, 16]``), if any."""
        spec = self.numbers.get(name)
        if spec is None or not spec.declared:
            return None
        return spec.range.interval(integer=spec.integer)


_cited: set[int] = set()  # functions whose References section the registry wrote


def _cite(func: Callable[..., Any], citation: str) -> None:
    """Add a registered citation to the function's docstring as a NumPy "References" entry.

    A docstring that has its own References section is left alone; one without gets a section,
    and each further citation (a variant citing another copy) another entry.
    """
    doc = func.__doc__
    if not citation or not doc or citation in doc:
        return
    ours = id(func) in _cited
    if "References\n" in doc and not ours:
        return
    lines = doc.expandtabs().splitlines()
    indent = min((len(line) - len(line.lstrip()) for line in lines[1:] if line.strip()), default=0)
    pad = " " * indent
    number = doc.count(f"{pad}.. [") + 1
    text = doc.rstrip()
    if not ours:
        text += f"\n\n{pad}References\n{pad}----------"
    func.__doc__ = f"{text}\n{pad}.. [{number}] {citation}\n{pad}"
    _cited.add(id(func))


def first_line(func: Callable[..., Any]) -> str:
    """The first line of a function's docstring ('' without one)."""
    doc = inspect.getdoc(func) or ""
    return doc.splitlines()[0] if doc else ""


def split_spec(spec: str, variant: str | None = None) -> tuple[str, str | None]:
    """Split ``"name:variant"`` into its parts; an explicit ``variant`` must agree."""
    name, _, spec_variant = spec.partition(":")
    if spec_variant and variant and spec_variant != variant:
        raise ParameterError(
            f"{spec!r} names variant {spec_variant!r} but variant={variant!r} given"
        )
    return name.strip(), (spec_variant or variant or None)


class Registry:
    """Plugins of one kind, keyed by (name, variant)."""

    def __init__(
        self, kind: str, group: str, builtin_modules: tuple[str, ...], reserved: tuple[str, ...]
    ):
        self.kind = kind
        self.group = group
        self.builtin_modules = builtin_modules
        self.reserved = reserved
        self._plugins: dict[tuple[str, str], Plugin] = {}
        self._loaded = False

    def register(
        self,
        name: str,
        *,
        variants: Mapping[str, Mapping[str, Any]] | None = None,
        choices: Mapping[str, tuple[Any, ...]] | None = None,
        ranges: Mapping[str, RangeSpec] | None = None,
        check: ParamCheck | None = None,
        **meta: Any,
    ) -> Callable[[_PluginFunc], _PluginFunc]:
        """Decorator registering ``func`` under ``name`` (one entry per variant).

        Raises
        ------
        RegistrationError
            ``ranges`` naming an unknown or non-numeric parameter, or a default or pinned value
            outside its range.
        """

        def decorator(func: _PluginFunc) -> _PluginFunc:
            defaults = self._defaults_of(name, func)
            numbers = numbers_of(f"{self.kind} {name}", func, defaults, ranges)
            for variant, fixed in (variants or {DEFAULT_VARIANT: {}}).items():
                unknown = set(fixed) - set(defaults)
                if unknown:
                    raise TypeError(f"{name}:{variant} pins unknown parameters {sorted(unknown)}")
                self._add(
                    Plugin(
                        self.kind,
                        name,
                        variant,
                        func,
                        defaults,
                        dict(fixed),
                        dict(choices or {}),
                        dict(meta),
                        numbers=numbers,
                        check=check,
                    )
                )
            return func

        return decorator

    def add_metric(
        self,
        name: str,
        variant: str | None,
        func: Callable[..., Any],
        fixed: Mapping[str, Any],
        choices: Mapping[str, tuple[Any, ...]],
        given: Mapping[str, Any],
        *,
        ranges: Mapping[str, RangeSpec] | None = None,
        check: ParamCheck | None = None,
    ) -> Plugin:
        """Register one metric variant; unset fields of ``given`` come from the name's default.

        Raises
        ------
        RegistrationError
            Missing direction/kind on a name's first variant, values outside their choices, a
            function whose images contradict the kind, or ranges that do not fit (see
            :meth:`register`).
        """
        first = next((p for (n, _), p in self._plugins.items() if n == name), None)
        inherited = asdict(first.info) if first is not None and first.info is not None else {}
        inherited.pop("inputs", None)
        inherited.pop("summary", None)
        if first is not None and variant in (None, first.variant):
            variant = first.variant
        fields = {**inherited, **{k: v for k, v in given.items() if v is not None}}
        where = f"metric {name}:{variant or DEFAULT_VARIANT}"
        for key, allowed in (("direction", DIRECTIONS), ("kind", METRIC_KINDS)):
            if key not in fields:
                raise RegistrationError(
                    f"{where}: the first variant of a metric needs {key}= "
                    f"(one of {', '.join(allowed)})"
                )
            if fields[key] not in allowed:
                raise RegistrationError(
                    f"{where}: {key} must be one of {', '.join(allowed)}, got {fields[key]!r}"
                )
        inputs = metric_inputs(func, fields["kind"], where)
        info = MetricInfo(
            direction=fields["direction"],
            kind=fields["kind"],
            inputs=inputs,
            range=tuple(fields.get("range", (-math.inf, math.inf))),
            citation=fields.get("citation", ""),
            colour=bool(fields.get("colour", False)),
            summary=given.get("summary") or first_line(func),
        )
        defaults = self._defaults_of(name, func)
        unknown = set(fixed) - set(defaults)
        if unknown:
            raise RegistrationError(f"{where} pins unknown parameters {sorted(unknown)}")
        if ranges is None and check is None and first is not None and first.func is func:
            numbers, check = first.numbers, first.check  # another variant of the same function
        else:
            numbers = numbers_of(where, func, defaults, ranges)
        plugin = Plugin(
            self.kind,
            name,
            variant or DEFAULT_VARIANT,
            func,
            defaults,
            dict(fixed),
            dict(choices),
            MappingProxyType(asdict(info)),
            info,
            numbers=numbers,
            check=check,
        )
        self._add(plugin)
        return plugin

    def _defaults_of(self, name: str, func: Callable[..., Any]) -> dict[str, Any]:
        defaults = {}
        for param in inspect.signature(func).parameters.values():
            if param.name in self.reserved or param.kind in (
                param.VAR_POSITIONAL,
                param.VAR_KEYWORD,
            ):
                continue
            if param.default is param.empty:
                raise TypeError(
                    f"{self.kind} {name}: parameter {param.name!r} needs a default "
                    f"(harness-supplied names are {', '.join(self.reserved)})"
                )
            defaults[param.name] = param.default
        return defaults

    def _add(self, plugin: Plugin) -> None:
        check_defaults(plugin)
        existing = self._plugins.get((plugin.name, plugin.variant))
        if existing is not None and existing.func is not plugin.func:
            raise FuseBenchError(
                f"{self.kind} {plugin.key} is registered twice: by {existing.func.__module__} "
                f"and by {plugin.func.__module__}"
            )
        self._plugins[(plugin.name, plugin.variant)] = plugin
        citation = plugin.info.citation if plugin.info is not None else plugin.meta.get("citation")
        _cite(plugin.func, citation or "")

    def _ensure_loaded(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for module in self.builtin_modules:
            importlib.import_module(module)
        for ep in entry_points(group=self.group):
            try:
                with time_limit(import_timeout(), "importing it"):
                    ep.load()
            except (Exception, SystemExit) as exc:  # a broken plugin must not disable the tool
                reason = f"it called sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else exc
                warnings.warn(
                    f"fusebench: cannot load {self.kind} plugin {ep.name!r} ({ep.value}): {reason}",
                    stacklevel=2,
                )

    @contextlib.contextmanager
    def scoped(self) -> Iterator[Registry]:
        """A block whose registrations are forgotten when it ends (tests, one-off plugins).

        The built-ins and entry points are loaded first, so they stay registered.

        Examples
        --------
        >>> import fusebench
        >>> from fusebench.registry import METRICS
        >>> with METRICS.scoped():
        ...     @fusebench.register_metric("t_scoped_doc", kind="fused", direction="higher")
        ...     def constant(fused):
        ...         return 1.0
        ...     "t_scoped_doc" in METRICS.names()
        True
        >>> "t_scoped_doc" in METRICS.names()
        False
        """
        self._ensure_loaded()
        saved = dict(self._plugins)
        imported = {n: m for n, m in sys.modules.items() if n.startswith(PLUGIN_FILE_MODULE)}
        try:
            yield self
        finally:
            self._plugins = saved
            # plugin files imported in the block registered only there: forget the modules too,
            # so that the next suite naming them imports (and registers) them again; a file
            # imported again in the block (edited) gets back the module of the plugins restored
            for name in [n for n in sys.modules if n.startswith(PLUGIN_FILE_MODULE)]:
                if name not in imported:
                    del sys.modules[name]
            sys.modules.update(imported)

    def forget_module(self, module: str) -> None:
        """Forget the plugins whose function is defined in ``module`` (to import it anew)."""
        self._plugins = {
            key: plugin
            for key, plugin in self._plugins.items()
            if getattr(plugin.func, "__module__", None) != module
        }

    def __iter__(self) -> Iterator[Plugin]:
        self._ensure_loaded()
        return iter(
            sorted(
                self._plugins.values(),
                key=lambda p: (p.name, p.variant != self.default_variant(p.name), p.variant),
            )
        )

    def names(self) -> list[str]:
        """Registered names, sorted."""
        self._ensure_loaded()
        return sorted({name for name, _ in self._plugins})

    def default_variant(self, name: str) -> str:
        """The first variant registered under ``name``."""
        self._ensure_loaded()
        for plugin_name, variant in self._plugins:
            if plugin_name == name:
                return variant
        raise self._unknown(name)

    def get(self, spec: str, variant: str | None = None) -> Plugin:
        """The plugin ``"name"`` or ``"name:variant"``; else a clear error listing valid names."""
        self._ensure_loaded()
        name, variant = split_spec(spec, variant)
        default = self.default_variant(name)  # an unknown name fails here, whatever the variant
        variant = variant or default
        try:
            return self._plugins[(name, variant)]
        except KeyError:
            valid = sorted(v for n, v in self._plugins if n == name)
            close = difflib.get_close_matches(variant, valid, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            raise UnknownNameError(
                f"unknown variant {variant!r} of {self.kind} {name!r}; {hint}valid: "
                f"{', '.join(valid)}"
            ) from None

    def _unknown(self, name: str) -> UnknownNameError:
        close = difflib.get_close_matches(name, self.names(), n=1)
        hint = f"did you mean {close[0]}? " if close else ""
        return UnknownNameError(
            f"unknown {self.kind} {name!r}; {hint}valid: {', '.join(self.names())}"
        )


@functools.cache
def _distributions() -> Mapping[str, list[str]]:
    return packages_distributions()


def provider(plugin: Plugin) -> dict[str, str | None]:
    """Where a plugin comes from: its module, and the distribution and version that provide it.

    Those of the installed distribution; None for a plugin file of a suite or a module outside any
    distribution.
    """
    module = getattr(plugin.func, "__module__", None) or ""
    names = _distributions().get(module.partition(".")[0], [])
    distribution = names[0] if names else None
    version = None
    if distribution is not None:
        try:
            version = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            distribution = None
    return {"module": module, "distribution": distribution, "version": version}


ALGORITHMS = Registry(
    "algorithm", "fusebench.algorithms", ("fusebench.algorithms",), reserved=("sources",)
)
METRICS = Registry(
    "metric",
    "fusebench.metrics",
    ("fusebench.metrics",),
    reserved=("fused", "sources", "reference", "target_mask", "data_range", "features"),
)
# the studies' datasets (misregistered pairs) are built-in datasets too
DATASETS = Registry(
    "dataset", "fusebench.datasets", ("fusebench.datasets", "fusebench.studies"), reserved=()
)


def register_algorithm(
    name: str,
    *,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    choices: Mapping[str, tuple[Any, ...]] | None = None,
    citation: str = "",
    ranges: Mapping[str, RangeSpec] | None = None,
    check: ParamCheck | None = None,
) -> Callable[[_PluginFunc], _PluginFunc]:
    """Register a fusion algorithm ``func(sources, **params) -> fused``.

    ``sources`` is a list of 2-D float64 arrays of one shape (luminance; the harness applies the
    colour policy); the result is a 2-D float array of the same shape.

    ``ranges`` maps numeric parameters to their allowed values, ``(low, high)`` (both included)
    or a :class:`~fusebench.ranges.Range`; ``check(params)`` checks the bound parameters together
    and raises :class:`~fusebench.errors.ParameterError`. Both run before the function is called,
    for :func:`fusebench.fuse`, the CLI and suites alike (see :meth:`Plugin.bind`).
    """
    return ALGORITHMS.register(
        name, variants=variants, choices=choices, citation=citation, ranges=ranges, check=check
    )


def register_metric(
    name: str,
    *,
    variant: str | None = None,
    direction: str | None = None,
    kind: str | None = None,
    range: tuple[float, float] | None = None,
    citation: str | None = None,
    colour: bool | None = None,
    summary: str | None = None,
    pins: Mapping[str, Any] | None = None,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    choices: Mapping[str, tuple[Any, ...]] | None = None,
    needs: Any = None,
    ranges: Mapping[str, RangeSpec] | None = None,
    check: ParamCheck | None = None,
) -> Callable[[_PluginFunc], _PluginFunc]:
    """Register a metric; decorators stack to register one function under several variants.

    The function is called as
    ``func(fused, [sources | reference | target_mask], data_range, features, **params)``.

    Parameters
    ----------
    name : str
        The metric's name.
    variant : str, optional
        This registration's variant (default: ``"default"`` for a name's first registration).
        The first variant registered under a name is its default; later ones inherit its
        ``direction``, ``kind``, ``range``, ``colour`` and ``citation`` unless given.
    direction : {"higher", "lower", "zero"}
        Which values are better (required on a name's first variant).
    kind : {"reference", "blind", "target", "fused"}
        ``"reference"`` needs a ground truth, ``"blind"`` the sources, ``"target"`` the sample's
        ground-truth ``target_mask`` (and the sources if the function takes them), ``"fused"``
        nothing but the fused image (required on a name's first variant).
    range : (float, float), optional
        The values the metric can take.
    citation : str, optional
        Where this variant's definition comes from.
    colour : bool, optional
        True: colour images reach the function as they are.
    summary : str, optional
        One line on what this variant computes or how it departs from the default (default: the
        first line of the docstring).
    pins : mapping, optional
        Parameters this variant fixes (the same function registered as another variant).
    variants : mapping, optional
        The older form: variant name → pinned parameters, all with the same metadata.
    choices : mapping, optional
        Parameter → allowed values.
    needs : optional
        Accepted and ignored (features are taken from the cache by the function itself).
    ranges : mapping, optional
        Numeric parameter → allowed values: ``(low, high)``, both included, or a
        :class:`~fusebench.ranges.Range`. Without one, a numeric parameter takes any finite
        value (an integer one any int64).
    check : callable, optional
        ``check(params)``: checks the bound parameters together (``inner < outer``), raising
        :class:`~fusebench.errors.ParameterError`.

    Raises
    ------
    RegistrationError
        When registered: a missing direction or kind on the first variant, an unknown value, or a
        function whose arguments contradict the kind (a reference metric taking ``sources``, a
        blind one without them, a ``fused`` metric taking any image but ``fused`` …).

    Examples
    --------
    >>> import numpy as np, fusebench
    >>> @fusebench.register_metric("t_doc_mean", kind="fused", direction="higher",
    ...                            summary="mean grey level of the fused image")
    ... def mean_level(fused):
    ...     return float(np.mean(fused))
    >>> fusebench.score("t_doc_mean", np.full((4, 4), 3.0))
    3.0
    """
    if variants is not None and (variant is not None or pins is not None):
        raise RegistrationError(f"metric {name}: give variants= or variant=/pins=, not both")
    given = {
        "direction": direction,
        "kind": kind,
        "range": range,
        "citation": citation,
        "colour": colour,
        "summary": summary,
    }

    def decorator(func: _PluginFunc) -> _PluginFunc:
        registrations: Iterable[tuple[str | None, Mapping[str, Any]]] = (
            variants.items() if variants else [(variant, pins or {})]
        )
        for each, fixed in registrations:
            METRICS.add_metric(
                name, each, func, fixed, choices or {}, given, ranges=ranges, check=check
            )
        return func

    return decorator


def metric_inputs(func: Callable[..., Any], kind: str, where: str) -> tuple[str, ...]:
    """The harness inputs ``func`` takes, checked against ``kind``.

    Raises
    ------
    RegistrationError
        It does not take ``fused``, lacks an image its kind needs or takes one its kind never has.
    """
    parameters = inspect.signature(func).parameters
    inputs = tuple(name for name in METRIC_INPUTS if name in parameters)
    required, forbidden = KIND_IMAGES[kind]
    missing = [name for name in ("fused", *required) if name not in inputs]
    extra = [name for name in forbidden if name in inputs]
    if missing or extra:
        wrong = "; ".join(
            filter(
                None,
                [
                    f"its function does not take {', '.join(missing)}" if missing else "",
                    f"its function takes {', '.join(extra)}, "
                    f"which kind {kind!r} metrics are never given"
                    if extra
                    else "",
                ],
            )
        )
        raise RegistrationError(
            f"{where} (kind {kind!r}): {wrong}; kind {kind!r} takes "
            f"{', '.join(('fused', *required))}"
            + (f" and never {', '.join(forbidden)}" if forbidden else "")
        )
    return inputs


def register_dataset(
    name: str,
    *,
    has_reference: bool,
    modalities: tuple[str, ...] = (),
    citation: str = "",
    choices: Mapping[str, tuple[Any, ...]] | None = None,
    ranges: Mapping[str, RangeSpec] | None = None,
    check: ParamCheck | None = None,
) -> Callable[[_PluginFunc], _PluginFunc]:
    """Register a dataset ``func(**params) -> iterable of Sample``.

    ``ranges`` and ``check`` as for :func:`register_algorithm`. ``check`` is the place for what
    loading would reject without reading data (unknown image names, a missing folder), so that
    ``fusebench validate`` finds it.
    """
    return DATASETS.register(
        name,
        choices=choices,
        ranges=ranges,
        check=check,
        has_reference=has_reference,
        modalities=tuple(modalities),
        citation=citation,
    )
