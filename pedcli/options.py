"""Ranges of every numeric command-line option, checked in one place.

Each option name means the same thing in every command that has it (``--seed`` everywhere is
a NumPy/scikit-learn seed), so the range is declared once per name in :data:`BOUNDS`. The
upper ends are not physics: they stop a typo (``--samples 5000000``, ``--horizon-s 1e9``)
from turning into hours of work or an exhausted memory. :func:`check_option` is a plain
function: the CLI calls it while parsing, and configuration objects can call it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar

from pedcli.errors import ParameterError

N = TypeVar("N", int, float)


@dataclass(frozen=True)
class Bounds:
    """A closed or open interval ``[low, high]`` (``None``: unbounded) and the unit."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    unit: str = ""

    def describe(self) -> str:
        """The interval as text, e.g. ``in (0, 600] s``."""
        lo = "-inf" if self.low is None else _number(self.low)
        hi = "inf" if self.high is None else _number(self.high)
        text = f"in {'(' if self.low_open else '['}{lo}, {hi}{')' if self.high_open else ']'}"
        return f"{text} {self.unit}".rstrip()

    def contains(self, value: float) -> bool:
        """True when the finite ``value`` lies in the interval."""
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return self.high is None or not (value > self.high
                                         or (self.high_open and value == self.high))


BOUNDS: dict[str, Bounds] = {
    "--seed": Bounds(0, 2**32 - 1),  # NumPy / scikit-learn seeds are 32-bit unsigned
    "--workers": Bounds(1, 1024),
    "--jobs": Bounds(1, 1024),  # run: stages at once
    # train
    "--test-size": Bounds(0, 1, low_open=True, high_open=True),
    "--repeats": Bounds(1, 1000),
    "--folds": Bounds(2, 1000),
    # predict
    "--horizon-s": Bounds(0, 600, low_open=True, unit="s"),
    "--dt-s": Bounds(0, 10, low_open=True, unit="s"),
    "--stride-s": Bounds(0, 3600, low_open=True, unit="s"),
    "--history-s": Bounds(0, 3600, unit="s"),
    "--samples": Bounds(0, 1000),
    # compare
    "--bootstrap": Bounds(0, 100_000),
    "--bin-width": Bounds(0, 60, low_open=True, unit="s"),
    "--max-gap": Bounds(0, 3600, low_open=True, unit="s"),
    # simulate
    "--participants": Bounds(1, 10_000),
    "--crossings": Bounds(1, 1000),
    "--tracker-rate-hz": Bounds(1, 1000, unit="Hz"),
    "--eye-rate-hz": Bounds(1, 1000, unit="Hz"),
    "--vehicle-rate-hz": Bounds(1, 1000, unit="Hz"),
}


def check_option(name: str, value: N | None) -> N | None:
    """Return ``value`` when it is finite and inside ``BOUNDS[name]`` (None passes).

    Raises :class:`ParameterError` naming the option, the interval and the value found.
    """
    if value is None:
        return None
    bounds = BOUNDS[name]
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"{name} must be a finite number {bounds.describe()}, "
                             f"found {value}")
    if not bounds.contains(value):
        raise ParameterError(f"{name} must be {bounds.describe()}, found {_number(value)}")
    return value


def _number(value: float) -> str:
    """``5``, ``0.2``, ``4294967295`` (integral values without a decimal point)."""
    return str(int(value)) if float(value).is_integer() and abs(value) < 1e16 else f"{value:g}"
