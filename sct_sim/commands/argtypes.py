"""``type=`` functions for command-line flags: argparse puts the flag's name in front.

A range error from one of these reads ``argument --n-points: expected an integer in [2, 1000],
got 1``, so the user sees the flag they typed, not a library parameter's name.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence
from typing import Any

from sct_sim.errors import InvalidInputError
from sct_sim.registry import Registry

# Upper bounds of durations and counts, so that no flag can ask for a run without end.
#: A trial's time limit, s: a pick takes 5-15 s; ten minutes is more than any trial needs.
MAX_TIME_LIMIT_S = 600.0
#: Time a simulated corrector may spend in correction mode, s (the paper's people: 30-87 s).
MAX_CORRECTION_S = 3600.0
#: Finest physics timestep of a replay, s: 20 times finer than the scenes' 0.002 s (a 10 s
#: demonstration is then 100 000 physics steps).
MIN_TIMESTEP_S = 1e-4
#: Demonstrations one ``record`` makes (each ~0.4 MB): learning needs a handful.
MAX_DEMOS = 200


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An integer flag in [lo, hi] (no upper bound if hi is None)."""
    span = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer {span}, got {text!r}"
            ) from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"expected an integer {span}, got {value}")
        return value

    return parse


def float_in(
    lo: float, hi: float = math.inf, *, lo_open: bool = True
) -> Callable[[str], float]:
    """A finite number flag in (lo, hi] (or [lo, hi] with ``lo_open=False``); no upper bound
    by default."""
    left = "(" if lo_open else "["
    if math.isfinite(hi):
        span = f"a number in {left}{lo:g}, {hi:g}]"
    else:
        span = f"a finite number {'>' if lo_open else '>='} {lo:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {span}, got {text!r}") from None
        low_ok = value > lo if lo_open else value >= lo
        if not (math.isfinite(value) and low_ok and value <= hi):
            raise argparse.ArgumentTypeError(f"expected {span}, got {text}")
        return value

    return parse


def finite_float(text: str) -> float:
    """Any finite number (a coordinate)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return value



def xy_pair(text: str) -> tuple[float, float]:
    """A position on the table written ``X,Y`` (metres), both finite."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers and a comma), got {text!r}")
    try:
        x, y = (finite_float(p.strip()) for p in parts)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected X,Y of two finite numbers, got {text!r}") \
            from None
    return x, y


def name_arg(text: str) -> str:
    """A name written into a file (an object kind): letters, digits, ``-`` and ``_``."""
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", text):
        raise argparse.ArgumentTypeError(
            f"expected a name of 1-64 letters, digits, '-' or '_', got {text!r:.70}")
    return text


def _shipped_or_path(text: str, kind: str) -> str:
    from sct_sim.resources import find_shipped

    if not text.strip():  # "" is the current folder to pathlib, and falsy to a default
        raise argparse.ArgumentTypeError("expected a file or a shipped name, got an empty path")
    return find_shipped(text, kind)


def sct_file(text: str) -> str:
    """An SCT file: a path, or a shipped SCT by name (``pick_cup``, ``pick_thermos``)."""
    return _shipped_or_path(text, "sct")


def demo_file(text: str) -> str:
    """A demonstration file: a path, or shipped demonstrations by name (``pick_cup``)."""
    return _shipped_or_path(text, "demos")


def check_object_pos(scenario: str, xy: Sequence[float] | None) -> None:
    """``--object-pos``, once the scenario is known: a one-line error naming the flag unless a
    trial can start with the object there (:mod:`sct_sim.sim.placement`)."""
    if xy is None:
        return
    from sct_sim.sim.placement import PlacementError, placement_checker

    try:
        placement_checker(scenario).check((float(xy[0]), float(xy[1])))
    except PlacementError as exc:
        raise InvalidInputError(f"--object-pos: {exc}") from None


def registered(registry: Registry[Any]) -> Callable[[str], str]:
    """A name registered in ``registry`` (``--user expert``); an unknown one is refused with
    the registered names and the closest one."""

    def parse(text: str) -> str:
        try:
            registry[text]
        except InvalidInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    return parse
