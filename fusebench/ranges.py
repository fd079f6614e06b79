"""Allowed ranges of the numbers a user gives: plugin parameters, timeouts.

A :class:`Range` says which values a number may take: its bounds (each included unless declared
open) and whether NaN and ±inf are allowed (they are not, unless declared). Plugins declare one
per numeric parameter (``ranges={"levels": (1, 16)}``); the registry checks every value against it
before the plugin sees it, whether the value comes from Python, the command line or a suite file.
Integers are checked before anything is computed from them, and text of more than
:data:`MAX_DIGITS` characters is out of every range without being converted (Python refuses to
convert very long digit strings, and a huge ``levels`` would be a ``2**levels`` that never ends).

Examples
--------
>>> Range(1, 16).describe(integer=True)
'an integer from 1 to 16'
>>> Range(0, 1e6, open_low=True).describe(noun="number of seconds")
'a number of seconds > 0 and ≤ 1000000'
>>> Range(0, 1).parse("nan") is None
True
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from .errors import ParameterError

# integers outside int64 fit no array and no C call: the widest range any integer can have
INT64 = (-(2**63), 2**63 - 1)
MAX_DIGITS = 40  # text longer than this is out of range unread
SHOWN_CHARACTERS = 40  # longer values are shortened in messages
SHOWN_BITS = 128  # integers with more bits are shown by their number of digits


@dataclass(frozen=True)
class Range:
    """The values a number may take.

    Attributes
    ----------
    low, high : float
        The bounds (``-inf`` / ``inf``: none on that side). For integers the range never reaches
        past :data:`INT64`.
    open_low, open_high : bool
        Exclude the bound itself (``Range(0, 1, open_low=True)``: 0 < x ≤ 1).
    nonfinite : bool
        NaN and ±inf are allowed as well (inf only if the bounds allow it).
    """

    low: float = -math.inf
    high: float = math.inf
    open_low: bool = False
    open_high: bool = False
    nonfinite: bool = False

    def __post_init__(self) -> None:
        if not self.low <= self.high:  # NaN bounds fail too
            raise ValueError(f"a range needs low ≤ high, got {self.low!r} and {self.high!r}")

    def bounds(self, *, integer: bool = False) -> tuple[float, float]:
        """The bounds in effect: for integers, clipped to :data:`INT64`."""
        if not integer:
            return self.low, self.high
        return max(self.low, INT64[0]), min(self.high, INT64[1])

    def contains(self, value: float, *, integer: bool = False) -> bool:
        """Whether the number ``value`` is allowed (an int of any size is compared exactly)."""
        if not isinstance(value, int):  # float() of a huge int would overflow
            if math.isnan(value):
                return self.nonfinite
            if math.isinf(value) and not self.nonfinite:
                return False
        low, high = self.bounds(integer=integer)
        above = value > low if self.open_low else value >= low
        below = value < high if self.open_high else value <= high
        return above and below

    def parse(self, value: Any, *, integer: bool = False, text: bool = True) -> int | float | None:
        """``value`` as an allowed number, or None when it is not one.

        Integers must be integers (``True`` and ``2.0`` are not); numbers may be integers or
        floats, kept as given. Text is converted (a parameter from the command line) when
        ``text``, else it is no number.
        """
        if isinstance(value, str) and text:
            written = value.strip()
            if len(written) > MAX_DIGITS:
                return None
            try:
                value = int(written) if integer else float(written)
            except ValueError:
                return None
        if isinstance(value, bool) or not isinstance(
            value, numbers.Integral if integer else numbers.Real
        ):
            return None
        # an integer given for a number stays one: suites' result keys are made from the values
        number = int(value) if isinstance(value, numbers.Integral) else float(value)
        return number if self.contains(number, integer=integer) else None

    def describe(self, *, integer: bool = False, noun: str | None = None) -> str:
        """The range in words, such as ``"an integer from 1 to 16"`` or ``"a number > 0"``."""
        noun = noun or ("integer" if integer else "number")
        article = "an" if noun[0] in "aeiou" else "a"
        low, high = self.bounds(integer=integer)
        parts = []
        if low > -math.inf:
            parts.append(f"{'>' if self.open_low else '≥'} {_number(low)}")
        if high < math.inf:
            parts.append(f"{'<' if self.open_high else '≤'} {_number(high)}")
        if len(parts) == 2 and not (self.open_low or self.open_high):
            text = f"{article} {noun} from {_number(low)} to {_number(high)}"
        elif parts:
            text = f"{article} {noun} " + " and ".join(parts)
        else:
            text = f"{article} {noun}" if self.nonfinite else f"a finite {noun}"
        return text + (" (or nan, ±inf)" if self.nonfinite and parts else "")

    def interval(self, *, integer: bool = False) -> str:
        """The range in interval notation, for listings: ``[1, 16]``, ``(0, 1]``, ``[0, inf)``."""
        low, high = self.bounds(integer=integer)
        left = "(" if self.open_low or low == -math.inf else "["
        right = ")" if self.open_high or high == math.inf else "]"
        return f"{left}{_number(low)}, {_number(high)}{right}"

    def check(
        self,
        value: Any,
        name: str,
        *,
        integer: bool = False,
        noun: str | None = None,
        text: bool = True,
    ) -> Any:
        """``value`` converted and checked (see :meth:`parse`); else an error naming ``name``.

        Raises
        ------
        ParameterError
            ``"{name} must be {description}, got {value}"``.
        """
        parsed = self.parse(value, integer=integer, text=text)
        if parsed is None:
            raise ParameterError(
                f"{name} must be {self.describe(integer=integer, noun=noun)}, got {shown(value)}"
            )
        return parsed


def _number(value: float) -> str:
    """A bound as written: integers in full, other values as ``%g``."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, int) or (float(value).is_integer() and abs(value) < 1e16):
        return str(int(value))
    return f"{value:g}"


def shown(value: Any) -> str:
    """``value`` for a message: short, whatever it is (huge integers by their digit count)."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        bits = abs(int(value)).bit_length()
        if bits > SHOWN_BITS:  # str() of a huge integer is slow, and refused past 4300 digits
            return f"an integer of about {int(bits * math.log10(2)) + 1} digits"
        return str(value)
    text = repr(value) if isinstance(value, str) else str(value)
    if len(text) > SHOWN_CHARACTERS:
        text = text[: SHOWN_CHARACTERS - 1] + "…"
    return text


# seeds of random streams: what every numpy generator takes, and no more than a run needs
SEED = Range(0, 2**32 - 1)
POSITIVE = Range(0, math.inf, open_low=True)  # a scale such as a data peak: any finite x > 0

# seconds one task may take: finite, and what the worker pool's wait (poll, in whole
# milliseconds in a C int, about 24 days) and threading accept
TIMEOUT = Range(0, 1e6, open_low=True)
TIMEOUT_NOUN = "number of seconds"


def check_timeout(value: Any, name: str = "timeout", *, text: bool = False) -> float:
    """A timeout in seconds as a float, checked against :data:`TIMEOUT` (text only if ``text``).

    Raises
    ------
    ParameterError
        Not a number, not finite, not positive, or above :data:`TIMEOUT`'s bound.
    """
    return float(TIMEOUT.check(value, name, noun=TIMEOUT_NOUN, text=text))
