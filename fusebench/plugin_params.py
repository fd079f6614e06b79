"""How plugin parameters are checked: numeric kinds and ranges, and text converted to values.

:meth:`fusebench.registry.Plugin.bind` is the one caller: every value the API, the CLI and
suites give a plugin goes through :func:`coerce_param` and :func:`check_number`, and
:func:`check_defaults` checks a plugin's own defaults against its ranges when it registers.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .errors import ParameterError, RegistrationError
from .ranges import Range, shown

if TYPE_CHECKING:
    from .registry import Plugin

# what register_*(ranges=...) takes per parameter: a Range, or (low, high) with both ends included
RangeSpec = Range | tuple[float, float]


@dataclass(frozen=True)
class Numeric:
    """How the values of one numeric parameter are checked.

    Attributes
    ----------
    range : Range
        The values allowed (each value of a list parameter).
    integer : bool
        Integers only (the default is an int), else any real number.
    sequence : bool
        A list of such numbers (the default is a tuple of numbers).
    declared : bool
        The plugin declared the range (else it is every finite number, or int64).
    """

    range: Range
    integer: bool
    sequence: bool = False
    declared: bool = False

    def describe(self) -> str:
        """What one value must be, in words."""
        return self.range.describe(integer=self.integer)


def check_number(plugin: Plugin, name: str, value: Any, spec: Numeric) -> Any:
    """A numeric parameter's value, converted from text and checked against its range.

    A list parameter takes a list, comma-separated text, or one number (a list of one).
    """
    if not spec.sequence:
        parsed = spec.range.parse(value, integer=spec.integer)
        if parsed is None:
            raise ParameterError(
                f"{plugin.kind} {plugin.key}: {name}={shown(value)} is not {spec.describe()}"
            )
        return parsed
    if isinstance(value, str):
        items: list[Any] = [part for part in value.split(",") if part.strip()]
    elif isinstance(value, (tuple, list)):
        items = list(value)
    else:
        items = [value]
    checked = []
    for item in items:
        parsed = spec.range.parse(item, integer=spec.integer)
        if parsed is None:
            raise ParameterError(
                f"{plugin.kind} {plugin.key}: {name}={shown(value)}: {shown(item)} is not "
                f"{spec.describe()}"
            )
        checked.append(parsed)
    return tuple(checked)


def coerce_param(plugin: Plugin, name: str, value: Any) -> Any:
    """Convert a string value of a parameter that is no number to the type of its default."""
    default = plugin.defaults[name]
    if not isinstance(value, str) or isinstance(default, str):
        return value
    text = value.strip()
    try:
        if isinstance(default, bool):
            lowered = text.lower()
            if lowered in ("1", "true", "yes", "on"):
                return True
            if lowered in ("0", "false", "no", "off"):
                return False
            raise ValueError(text)
        if isinstance(default, (tuple, list)):
            # elements take the type of the default's elements; names stay text ("01" is not 1)
            parts = [part.strip() for part in text.split(",") if part.strip()]
            element = type(default[0]) if default and not isinstance(default[0], str) else str
            return tuple(_coerce_element(element, part) for part in parts)
    except ValueError:
        raise ParameterError(
            f"{plugin.kind} {plugin.key}: {name}={value!r} is not a valid {type(default).__name__}"
        ) from None
    return _literal(text)


def numbers_of(
    where: str,
    func: Callable[..., Any],
    defaults: Mapping[str, Any],
    ranges: Mapping[str, RangeSpec] | None,
) -> dict[str, Numeric]:
    """How each numeric parameter of ``func`` is checked: declared ranges, else every finite value.

    A parameter is numeric when its default is a number (an int is an integer unless annotated
    ``float``) or a non-empty tuple of numbers. A non-finite default without a declared range
    allows NaN and ±inf (the plugin evidently takes them).

    Raises
    ------
    RegistrationError
        ``ranges`` names an unknown or non-numeric parameter, or a range is malformed.
    """
    declared = dict(ranges or {})
    unknown = sorted(set(declared) - set(defaults))
    if unknown:
        raise RegistrationError(f"{where}: ranges for unknown parameter(s) {', '.join(unknown)}")
    annotations = {p.name: p.annotation for p in inspect.signature(func).parameters.values()}
    specs = {}
    for name, default in defaults.items():
        kind = _numeric_kind(default, annotations.get(name))
        if kind is None:
            if name in declared:
                raise RegistrationError(
                    f"{where}: a range for {name}, whose default {default!r} is no number"
                )
            continue
        integer, sequence = kind
        if name in declared:
            specs[name] = Numeric(_as_range(declared[name], where, name), integer, sequence, True)
        else:
            values = default if sequence else (default,)
            finite = all(math.isfinite(value) for value in values)
            specs[name] = Numeric(Range(nonfinite=not finite), integer, sequence)
    return specs


def _numeric_kind(default: Any, annotation: Any) -> tuple[bool, bool] | None:
    """(integer, sequence) for a numeric default, None for any other."""

    def is_number(value: Any) -> bool:
        return isinstance(value, numbers.Real) and not isinstance(value, bool)

    if is_number(default):
        floating = annotation in (float, "float") or not isinstance(default, numbers.Integral)
        return not floating, False
    if isinstance(default, (tuple, list)) and default and all(map(is_number, default)):
        return all(isinstance(value, numbers.Integral) for value in default), True
    return None


def _as_range(spec: Any, where: str, name: str) -> Range:
    """A declared range: a :class:`Range`, or ``(low, high)``."""
    if isinstance(spec, Range):
        return spec
    if not (
        isinstance(spec, tuple)
        and len(spec) == 2
        and all(isinstance(end, numbers.Real) and not isinstance(end, bool) for end in spec)
    ):
        raise RegistrationError(
            f"{where}: the range of {name} must be (low, high) or a Range, got {spec!r}"
        )
    try:
        return Range(*spec)
    except ValueError as exc:
        raise RegistrationError(f"{where}: {name}: {exc}") from None


def check_defaults(plugin: Plugin) -> None:
    """A default or pinned value outside its range is a registration error."""
    for name, spec in plugin.numbers.items():
        try:
            check_number(plugin, name, plugin.fixed.get(name, plugin.defaults[name]), spec)
        except ParameterError as exc:
            raise RegistrationError(
                f"{exc} (the default or pinned value must lie in its range)"
            ) from None


def _coerce_element(element: type, text: str) -> Any:
    if element is bool:
        return _literal(text)
    return element(text)


def _literal(text: str) -> Any:
    """Best-effort scalar from text: int, float, bool, or the string itself."""
    text = text.strip()
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text
