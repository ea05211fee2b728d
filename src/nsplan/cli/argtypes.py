"""Argument types that refuse out-of-range numbers while the command line is parsed.

A number argparse accepts must be one the rest of nsplan can use: ``inf`` or ``1e10`` seconds
overflow the time arithmetic of ``select`` and Fast Downward's driver, and an unbounded size
makes a generator grow memory until the machine gives up. Refusing them here gives the usual
one-line usage error (exit 2) that names the bound, before any work starts.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

#: The longest time limit any command accepts: a week, far beyond any planner run we make.
MAX_SECONDS = 7 * 24 * 3600.0


def seconds(text: str) -> float:
    """Parse a time limit: a finite number of seconds in (0, MAX_SECONDS]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not math.isfinite(value) or value <= 0 or value > MAX_SECONDS:
        raise argparse.ArgumentTypeError(
            f"must be a number of seconds in (0, {MAX_SECONDS:g}], got {text!r}"
        )
    return value


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """Return an argparse type for an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be between {low} and {high}, got {text}")
        return value

    parse.__name__ = f"integer in [{low}, {high}]"  # argparse names the type in some errors
    return parse


def bounded_float(low: float, high: float) -> Callable[[str], float]:
    """Return an argparse type for a finite number in [low, high] (never nan or inf)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"must be between {low:g} and {high:g}, got {text}")
        return value

    parse.__name__ = f"number in [{low:g}, {high:g}]"
    return parse


def positive_float(high: float) -> Callable[[str], float]:
    """Return an argparse type for a finite number in (0, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and 0 < value <= high):
            raise argparse.ArgumentTypeError(f"must be a number in (0, {high:g}], got {text}")
        return value

    parse.__name__ = f"number in (0, {high:g}]"
    return parse
