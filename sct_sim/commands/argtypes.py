"""``type=`` functions for command-line flags: argparse puts the flag's name in front.

A range error from one of these reads ``argument --n-points: expected an integer in [2, 1000],
got 1``, so the user sees the flag they typed, not a library parameter's name.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An integer flag in [lo, hi] (no upper bound if hi is None)."""
    span = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer {span}, got {text!r}") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"expected an integer in {span}, got {value}")
        return value

    return parse


def float_in(lo: float, hi: float, *, lo_open: bool = True) -> Callable[[str], float]:
    """A finite number flag in (lo, hi] (or [lo, hi] with ``lo_open=False``)."""
    span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {span}, got {text!r}") from None
        low_ok = value > lo if lo_open else value >= lo
        if not (math.isfinite(value) and low_ok and value <= hi):
            raise argparse.ArgumentTypeError(f"expected a number in {span}, got {text}")
        return value

    return parse
