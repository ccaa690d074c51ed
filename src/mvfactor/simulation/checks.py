"""Argument checks shared by the simulators: one clear :class:`~mvfactor.errors.InputError` each.

Every check takes the value and the argument's name (as the caller spells it, for the
message) and returns the value as a plain Python number, or raises ``InputError``
with a one-line message naming the argument and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral, Real

from mvfactor.errors import InputError

__all__ = [
    "check_choice",
    "check_count",
    "check_finite",
    "check_fraction",
    "check_image_size",
    "check_non_negative",
    "check_outlier_px",
    "check_positive",
    "check_seed",
]


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(repr(name) for name in names)


def check_choice(value: str, name: str, choices: Sequence[str]) -> None:
    """Raise unless ``value`` is one of ``choices`` (the message lists them)."""
    if value not in choices:
        raise InputError(f"Expected `{name}` to be one of {_quoted(choices)}, got {value!r}.")


def check_finite(value: float, name: str) -> float:
    """Return ``value`` as float if it is a finite real number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise InputError(f"Expected `{name}` to be a finite number, got {value!r}.")
    return float(value)


def check_positive(value: float, name: str) -> float:
    """Return ``value`` as float if it is a finite real number above 0 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, Real) or not value > 0:
        raise InputError(f"Expected `{name}` to be a positive number, got {value!r}.")
    if not math.isfinite(value):
        raise InputError(f"Expected `{name}` to be finite, got {value!r}.")
    return float(value)


def check_count(value: int, name: str, low: int, high: int) -> int:
    """Return ``value`` as int if it is an integer (not a bool) from ``low`` to ``high``."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise InputError(f"Expected `{name}` to be an integer, got {value!r}.")
    if value < low:
        raise InputError(f"Expected `{name}` to be at least {low}, got {value}.")
    if value > high:
        raise InputError(f"Expected `{name}` to be at most {high}, got {value}.")
    return int(value)


def check_seed(seed: int) -> int:
    """Return ``seed`` as int if it is a non-negative integer (``np.random.default_rng``'s)."""
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise InputError(f"Expected `seed` to be a non-negative integer, got {seed!r}.")
    return int(seed)


def check_image_size(image_size: tuple[int, int]) -> tuple[int, int]:
    """Return ``(width, height)`` in pixels if ``image_size`` is two positive integers."""
    try:
        width, height = image_size
    except (TypeError, ValueError):
        raise InputError(
            f"Expected `image_size` to be (width, height) in pixels, got {image_size!r}."
        ) from None
    for value in (width, height):
        if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
            raise InputError(
                "Expected `image_size` to be two positive integers (width, height), "
                f"got {image_size!r}."
            )
    return int(width), int(height)


def check_non_negative(value: float, name: str) -> float:
    """Return ``value`` as float if it is a finite real number, 0 or more."""
    value = check_finite(value, name)
    if value < 0:
        raise InputError(f"Expected `{name}` to be non-negative, got {value}.")
    return value


def check_fraction(value: float, name: str) -> float:
    """Return ``value`` as float if it is a finite real number in [0, 1)."""
    value = check_finite(value, name)
    if not 0.0 <= value < 1.0:
        raise InputError(f"Expected `{name}` to lie in [0, 1), got {value}.")
    return value


def check_outlier_px(outlier_px: tuple[float, float]) -> tuple[float, float]:
    """Return ``(low, high)`` pixels of a gross error if finite with ``0 <= low <= high``."""
    try:
        low, high = outlier_px
    except (TypeError, ValueError):
        raise InputError(
            f"Expected `outlier_px` to be (low, high) in pixels, got {outlier_px!r}."
        ) from None
    low = check_non_negative(low, "outlier_px")
    high = check_non_negative(high, "outlier_px")
    if low > high:
        raise InputError(f"Expected `outlier_px` to have low <= high, got {outlier_px!r}.")
    return low, high
