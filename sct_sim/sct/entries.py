"""Reading an SCT file's entries: every value checked, every error naming its entry.

Each reader takes the JSON object holding an entry, the entry's key and where that object is in
the file (``states[0].cylinder``), so a message says which value is wrong and why, whatever the
corruption: ``states[0].cylinder.n_std: expected a number in (0, 1000], got 1e+300``. Numbers
are finite and bounded (:mod:`sct_sim.sct.bounds`), tables have their shapes, and a reference
distribution's inputs strictly increase. :mod:`sct_sim.sct.template` builds the states from
what these return; nothing here knows a state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.learning import RBF, Kernel, Matern, NullSpaceAction
from sct_sim.sct.bounds import MAX_ABS, MAX_XI_HAT


def kernel_to_dict(kernel: Kernel) -> dict[str, Any]:
    """A kernel's file form, ``{"type": "matern"|"rbf", ...}`` (read by kernel_from_dict)."""
    if isinstance(kernel, Matern):
        return {"type": "matern", "nu": kernel.nu, "length_scale": kernel.length_scale}
    if isinstance(kernel, RBF):
        return {"type": "rbf", "length_scale": kernel.length_scale}
    raise InvalidInputError(f"kernel: expected Matern or RBF, got {type(kernel).__name__}")


def entry(d: Any, key: str, where: str) -> Any:
    """``d[key]``; ``d`` must be a JSON object holding ``key``."""
    if not isinstance(d, dict):
        raise InvalidInputError(f"{where or 'the file'}: expected an object, got "
                                f"{kind_of(d)}")
    if key not in d:
        raise InvalidInputError(f"missing entry '{join(where, key)}'")
    return d[key]


def join(where: str, key: str | int) -> str:
    """The place of ``key`` in the object at ``where``: ``states[0].cylinder``."""
    if isinstance(key, int):
        return f"{where}[{key}]"
    return f"{where}.{key}" if where else key


def kind_of(v: Any) -> str:
    """What a JSON value is, for a message: "an object", "a list", "a string", ..."""
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
             type(None): "null"}
    return names.get(type(v), "a number")


def number(d: Any, key: str, where: str, lo: float = -MAX_ABS, hi: float = MAX_ABS,
            *, integer: bool = False, lo_open: bool = False) -> float:
    """A finite number (an integer if asked) in [lo, hi] (or (lo, hi])."""
    v, name = entry(d, key, where), join(where, key)
    want = "an integer" if integer else "a number"
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InvalidInputError(f"{name}: expected {want} in {interval}, got {kind_of(v)}")
    if isinstance(v, float) and not math.isfinite(v):
        raise InvalidInputError(f"{name}: expected {want} in {interval}, got {v}")
    if integer and not (isinstance(v, int) or v.is_integer()):
        raise InvalidInputError(f"{name}: expected an integer, got {v!r}")
    too_low = v <= lo if lo_open else v < lo
    if too_low or v > hi:  # compared exactly: a 400-digit integer must not be cast to float
        shown = f"{v:.3g}" if isinstance(v, float) else (str(v) if len(str(v)) < 20 else
                                                          f"an integer of {len(str(v))} digits")
        raise InvalidInputError(f"{name}: expected {want} in {interval}, got {shown}")
    return float(v)


def string(d: Any, key: str, where: str) -> str:
    """A string entry."""
    v = entry(d, key, where)
    if not isinstance(v, str):
        raise InvalidInputError(f"{join(where, key)}: expected a string, got {kind_of(v)}")
    return v


def array(d: Any, key: str, where: str, shape: tuple[int | None, ...],
           bound: float = MAX_ABS) -> np.ndarray:
    """A nested list of numbers with ``shape`` (None: any length), every |x| ≤ ``bound``."""
    v, name = entry(d, key, where), join(where, key)
    want = "(" + ", ".join("N" if n is None else str(n) for n in shape) + ")"
    try:
        arr = np.array(v, dtype=float)
    except (ValueError, TypeError, OverflowError, RecursionError):
        raise InvalidInputError(
            f"{name}: expected a {want} table of numbers, got ragged or non-numeric data"
        ) from None
    if isinstance(v, list) and not _all_numbers(v, len(shape)):
        # np.array turns "1.5" or True into numbers; a file holding them is corrupt.
        raise InvalidInputError(f"{name}: expected a {want} table of numbers, got other values")
    if arr.ndim != len(shape) or any(n is not None and n != w for n, w in zip(shape, arr.shape)):
        raise InvalidInputError(f"{name}: expected shape {want}, got shape {arr.shape}")
    if np.isnan(arr).any():
        raise InvalidInputError(f"{name}: contains NaN")
    if not np.all(np.abs(arr) <= bound):
        raise InvalidInputError(f"{name}: contains a value beyond ±{bound:g} (or infinite)")
    return arr


def _all_numbers(v: list, depth: int) -> bool:
    if depth == 1:
        return all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    return all(isinstance(x, list) and _all_numbers(x, depth - 1) for x in v)


def list_entry(d: Any, key: str, where: str) -> list:
    """A list entry (its items unchecked)."""
    v = entry(d, key, where)
    if not isinstance(v, list):
        raise InvalidInputError(f"{join(where, key)}: expected a list, got {kind_of(v)}")
    return v


def kernel_from_dict(d: Any, where: str) -> Matern | RBF:
    """The kernel at ``where``: Matérn (ν, l) or RBF (l), l > 0."""
    kind = entry(d, "type", where)
    length_scale = number(d, "length_scale", where, 0.0, MAX_ABS, lo_open=True)
    if kind == "matern":
        return Matern(nu=number(d, "nu", where), length_scale=length_scale)
    if kind == "rbf":
        return RBF(length_scale=length_scale)
    raise InvalidInputError(f"{where}.type: must be 'matern' or 'rbf', got {kind!r}")


def choice(d: Any, key: str, where: str, choices: tuple[str, ...]) -> str:
    """A string entry that is one of ``choices``."""
    v = string(d, key, where)
    if v not in choices:
        raise InvalidInputError(f"{join(where, key)}: must be one of {choices}, got {v!r}")
    return v


def reference_to_dict(s: np.ndarray, mu: np.ndarray, sigma: np.ndarray) -> dict[str, Any]:
    """A reference distribution's file form (read by reference_from_dict)."""
    return {"s": s.tolist(), "mu": mu.tolist(), "sigma": sigma.tolist()}


def reference_from_dict(d: Any, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``reference`` entry of ``d``: s (N,), mu (N, 3), sigma (N, 3, 3)."""
    ref, rw = entry(d, "reference", where), f"{where}.reference"
    s = array(ref, "s", rw, (None,))
    # The KMP's inputs are the phase of the motion: repeated or reordered ones make its Gram
    # matrix singular or the path run backwards (a constant s once made adapt loop forever).
    back = np.flatnonzero(np.diff(s) <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        raise InvalidInputError(
            f"{rw}.s: expected strictly increasing inputs, got s[{i}] = {s[i]:g} after "
            f"s[{i - 1}] = {s[i - 1]:g}"
        )
    return s, array(ref, "mu", rw, (len(s), 3)), array(ref, "sigma", rw, (len(s), 3, 3))


def corrections_from_list(d: Any, where: str) -> list[tuple[NullSpaceAction, ...]]:
    """The ``corrections`` entry of ``d``: one list of null-space actions (ŝ ∈ [0, 1], ξ̂ (3,)
    within ±:data:`MAX_XI_HAT`) per committed correction."""
    corrections = []
    for i, c in enumerate(list_entry(d, "corrections", where)):
        cw = f"{where}.corrections[{i}]"
        if not isinstance(c, list):
            raise InvalidInputError(f"{cw}: expected a list of actions, got {kind_of(c)}")
        corrections.append(tuple(
            NullSpaceAction(number(a, "s_hat", f"{cw}[{j}]", 0.0, 1.0),
                            array(a, "xi_hat", f"{cw}[{j}]", (3,), MAX_XI_HAT))
            for j, a in enumerate(c)
        ))
    return corrections
