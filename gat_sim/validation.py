"""Argument checks of numbers, one helper per kind of value: the planners' configs, the problem
file's fields and the environments' arguments share them (a bool is never a number here).

Each raises :class:`~gat_sim.errors.InvalidArgumentError` naming the field, the value and the
valid range, and returns the value unchanged (a config keeps what it was given).
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Literal, overload

from gat_sim.errors import InvalidArgumentError

__all__ = ["check_int", "check_real", "check_seed", "is_real"]


def is_real(value: object) -> bool:
    """A real number: a Python or numpy int or float (numbers.Real), not a bool."""
    return isinstance(value, Real) and not isinstance(value, bool)


def _is_int(value: object) -> bool:
    # numbers.Integral covers int and numpy's integers; a bool is no count.
    return isinstance(value, Integral) and not isinstance(value, bool)


@overload
def check_int(
    name: str, value: object, lo: int, hi: int | None = None, *, or_none: Literal[False] = False
) -> int: ...
@overload
def check_int(
    name: str, value: object, lo: int, hi: int | None = None, *, or_none: bool
) -> int | None: ...
def check_int(
    name: str, value: object, lo: int, hi: int | None = None, *, or_none: bool = False
) -> int | None:
    """``value`` as an integer in [lo, hi] (no upper bound when ``hi`` is None); not a bool, not a
    float with an integral value. None passes when ``or_none``."""
    if value is None and or_none:
        return None
    if _is_int(value):
        v = int(value)  # type: ignore[call-overload]  # mypy knows no __int__ of Integral
        if v >= lo and (hi is None or v <= hi):
            return v
    rule = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    raise InvalidArgumentError(
        f"{name} must be an int {rule}{' or None' if or_none else ''}, got {value!r}"
    )


def check_real(
    name: str,
    value: object,
    lo: float,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    or_none: bool = False,
    finite: bool = True,
) -> float | None:
    """``value`` as a number in the interval from ``lo`` to ``hi`` (no upper bound when ``hi`` is
    None), each end open or closed as asked; not a bool, never NaN, and not ±inf unless
    ``finite`` is False. None passes when ``or_none``."""
    if value is None and or_none:
        return None
    if is_real(value):
        v = float(value)  # type: ignore[arg-type]
        above = v > lo if lo_open else v >= lo
        below = hi is None or (v < hi if hi_open else v <= hi)
        if (math.isfinite(v) or not finite) and above and below:  # NaN is neither above nor below
            return v
    if hi is None:
        rule = f"{'>' if lo_open else '>='} {lo:g}"
    else:
        rule = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    kind = "a finite number" if finite else "a number (not NaN)"
    raise InvalidArgumentError(
        f"{name} must be {kind} {rule}{' or None' if or_none else ''}, got {value!r}"
    )


def check_seed(name: str, value: object) -> int:
    """``value`` as a seed of ``numpy.random.default_rng``: an integer >= 0."""
    return check_int(name, value, 0)
