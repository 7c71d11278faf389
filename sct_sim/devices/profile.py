"""A person's input profile: how a device's raw deflection becomes the command (docs/design.md §11).

People differ in what they can do with a stick: a tremor wants smoothing and a wide dead zone,
fine positioning wants a soft response near the centre, a switch or EMG interface gives only
"off" or "full" per axis. A :class:`Profile` holds these settings; :func:`apply_profile` applies
them, in this order, to one raw reading ``x`` in [−1, 1]³:

0. *calibration* of each raw axis i: its rest ``centre`` maps to 0 and its measured ``low`` and
   ``high`` to −1 and 1, linearly on each side (a stick that rests off centre, or does not
   reach ±1; :func:`calibrate` measures them);
1. *axis mapping and inversion*: command axis ``j`` reads raw axis ``axes[j]`` (or nothing),
   negated if ``invert[j]``; the result is clipped to [−1, 1];
2. *smoothing*: a first-order low-pass with time constant τ, ``f ← f + (1 − e^(−Δt/τ))(x − f)``
   (none when τ = 0); it comes before the dead zone, so the tail of a release settles into the
   dead zone and ends, instead of creeping on;
3. *dead zone* d, rescaled so that the range stays whole: ``|f| ≤ d`` gives 0, else
   ``sign(f) (|f| − d)/(1 − d)``;
4. *response curve*: ``sign(v) |v|^p`` (p > 1 is gentler near the centre);
5. *gain* g, then *saturation* s: ``clip(g v, −s, s)``;
6. *quantisation* (EMG-like interfaces): ``sign(v)`` where ``|v| ≥ q``, else 0.

Stages 0, 1 and 3–6 are per-axis and stateless; only the smoothing carries a state between
readings, which the caller keeps (:class:`sct_sim.devices.DeviceInput` does). The simulated
people (:mod:`sct_sim.users`) pass their commands through the same function, with a profile
built from their saturation and quantisation.

File format (JSON): every entry is optional; a file starts from ``"preset"`` (``default``
unless given) and changes the entries it names::

    {"format": "sct_sim.profile", "version": 1, "name": "alice", "preset": "fine",
     "dead_zone": 0.1, "gain": 0.5, "exponent": 2.0, "smoothing_s": 0.1,
     "axes": ["x", "y", "z"], "invert": [false, false, false], "saturation": 1.0,
     "quantize": false, "quantize_threshold": 0.5, "dead_man": false,
     "centre": [0, 0, 0], "low": [-1, -1, -1], "high": [1, 1, 1]}

``axes`` entries are ``"x"``, ``"y"``, ``"z"`` or ``null`` (that command axis is off), each raw
axis used at most once. ``dead_man``: no command unless the device's dead-man button is held
(:class:`sct_sim.devices.DeviceInput`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.errors import FileFormatError, InvalidInputError, SctSimError, one_line
from sct_sim.fileio import atomic_write_text, read_json, tagged_json_kind

FORMAT = "sct_sim.profile"
VERSION = 1
#: What a profile output may replace (:func:`sct_sim.fileio.check_outputs`).
PROFILE_FILE = tagged_json_kind("an input profile", FORMAT)
#: A quantising interface gives a full step on an axis once the deflection reaches this.
QUANTIZE_THRESHOLD = 0.5
AXIS_NAMES = ("x", "y", "z")
#: Least travel from the centre, each way, for an axis to be calibrated.
MIN_CALIBRATION_TRAVEL = 0.2

# name -> (low, high, low end open): the range of each number of a profile.
_RANGES: dict[str, tuple[float, float, bool]] = {
    "dead_zone": (0.0, 0.95, False),  # past 0.95 a full deflection gives a twentieth of a step
    "gain": (0.0, 10.0, True),
    "exponent": (0.2, 5.0, False),
    "smoothing_s": (0.0, 2.0, False),  # a longer lag is a different device, not smoothing
    "saturation": (0.0, 1.0, True),
    "quantize_threshold": (0.0, 1.0, False),
}


@dataclass(frozen=True)
class Profile:
    """How one person's device deflection becomes a command (the stages: module docstring).

    Attributes:
        name: Shown on the page and in notices.
        dead_zone: Deflection that counts as none, in [0, 0.95].
        gain: Factor on the shaped deflection, in (0, 10].
        exponent: Response curve ``|v|^exponent``, in [0.2, 5]; 1 is linear.
        smoothing_s: Time constant of the low-pass, s, in [0, 2]; 0 is none.
        axes: Raw axis (0, 1, 2) each command axis reads, or None (the axis is off).
        invert: Whether each command axis is negated.
        saturation: Largest command magnitude per axis, in (0, 1].
        quantize: Commands become {−1, 0, 1} per axis (EMG-like interfaces).
        quantize_threshold: With ``quantize``, magnitudes below this give 0, in [0, 1].
        dead_man: No command unless the dead-man button is held.
        centre, low, high: Per raw axis, its value at rest and at its two limits
            (−1 ≤ low < centre < high ≤ 1).
    """

    name: str = "default"
    dead_zone: float = 0.05
    gain: float = 1.0
    exponent: float = 1.0
    smoothing_s: float = 0.0
    axes: tuple[int | None, int | None, int | None] = (0, 1, 2)
    invert: tuple[bool, bool, bool] = (False, False, False)
    saturation: float = 1.0
    quantize: bool = False
    quantize_threshold: float = QUANTIZE_THRESHOLD
    dead_man: bool = False
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    low: tuple[float, float, float] = (-1.0, -1.0, -1.0)
    high: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        for key, (lo, hi, lo_open) in _RANGES.items():
            value = getattr(self, key)
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and (lo < value if lo_open else lo <= value)
                    and value <= hi):
                span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
                raise InvalidInputError(f"profile {key}: expected a number in {span}, "
                                        f"got {value!r:.40}")
        if len(self.axes) != 3 or any(a not in (None, 0, 1, 2) for a in self.axes):
            raise InvalidInputError(f"profile axes: expected three of x, y, z or null, "
                                    f"got {self.axes!r:.60}")
        used = [a for a in self.axes if a is not None]
        if len(set(used)) != len(used):
            raise InvalidInputError(f"profile axes: a raw axis is used twice in {self.axes}")
        if len(self.invert) != 3 or not all(isinstance(b, bool) for b in self.invert):
            raise InvalidInputError(f"profile invert: expected three booleans, "
                                    f"got {self.invert!r:.60}")
        for key in ("quantize", "dead_man"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidInputError(f"profile {key}: expected true or false, "
                                        f"got {getattr(self, key)!r:.40}")
        for key in ("centre", "low", "high"):
            v = getattr(self, key)
            if not (isinstance(v, tuple) and len(v) == 3 and all(
                    isinstance(x, int | float) and not isinstance(x, bool) and -1 <= x <= 1
                    for x in v)):
                raise InvalidInputError(f"profile {key}: expected three numbers in [-1, 1], "
                                        f"got {v!r:.60}")
        for i in range(3):
            if not self.low[i] < self.centre[i] < self.high[i]:
                raise InvalidInputError(
                    f"profile low, centre, high: raw axis {AXIS_NAMES[i]} needs low < centre < "
                    f"high, got "
                    f"{self.low[i]:g}, {self.centre[i]:g}, {self.high[i]:g}")
        if self.quantize and self.quantize_threshold > self.saturation:
            raise InvalidInputError(
                f"profile quantize_threshold: {self.quantize_threshold:g} is above the "
                f"saturation {self.saturation:g}, so every command would be zero"
            )

    def to_dict(self) -> dict[str, Any]:
        """The profile as its file writes it."""
        d = asdict(self)
        d["axes"] = [None if a is None else AXIS_NAMES[a] for a in self.axes]
        d["invert"] = list(self.invert)
        for key in ("centre", "low", "high"):
            d[key] = list(getattr(self, key))
        return {"format": FORMAT, "version": VERSION, **d}


#: Named profiles. ``default``: linear, a small dead zone. ``fine``: half speed, a quadratic
#: response (a tenth of full speed at half deflection) and a light smoothing, for positioning
#: to a millimetre. ``low-bandwidth``: an EMG-like or switch interface, three
#: commands per axis (−1, 0, +1).
PRESETS: dict[str, Profile] = {
    "default": Profile(),
    "fine": Profile(name="fine", dead_zone=0.1, gain=0.5, exponent=2.0, smoothing_s=0.1),
    "low-bandwidth": Profile(name="low-bandwidth", dead_zone=0.0, quantize=True),
}


# ---------------------------------------------------------------------- the stages
def calibrated(profile: Profile, x: np.ndarray) -> np.ndarray:
    """Stage 0: each raw axis from its measured centre and limits to [−1, 1]."""
    c, lo, hi = (np.asarray(getattr(profile, k), dtype=float) for k in ("centre", "low", "high"))
    return np.where(x >= c, (x - c) / (hi - c), (x - c) / (c - lo))


def map_axes(profile: Profile, raw: Any) -> np.ndarray:
    """Stages 0 and 1: the command axes read from calibrated ``raw`` (3,), inverted where
    asked, in [−1, 1]."""
    x = np.asarray(raw, dtype=float)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise InvalidInputError(f"raw command: expected three finite numbers, got {raw!r:.60}")
    x = calibrated(profile, np.clip(x, -1.0, 1.0))
    picked = np.array([0.0 if a is None else x[a] for a in profile.axes])
    return np.clip(np.where(profile.invert, -picked, picked), -1.0, 1.0)


def smooth(x: np.ndarray, filtered: np.ndarray | None, dt: float, tau: float) -> np.ndarray:
    """Stage 2: one step of the first-order low-pass from ``filtered`` (None: at rest) toward
    ``x`` over ``dt`` seconds; ``x`` itself when ``tau`` is 0."""
    if tau <= 0.0:
        return x
    previous = np.zeros(3) if filtered is None else np.asarray(filtered, dtype=float)
    alpha = -math.expm1(-max(dt, 0.0) / tau)  # 1 − e^(−Δt/τ), exact for small Δt/τ
    return previous + alpha * (x - previous)


def dead_zone(v: np.ndarray, d: float) -> np.ndarray:
    """Stage 3: 0 within ``d`` of the centre, the rest of [0, 1] stretched over [0, 1]."""
    a = np.abs(v)
    return np.where(a <= d, 0.0, np.sign(v) * ((a - d) / (1.0 - d)))


def curve(v: np.ndarray, exponent: float) -> np.ndarray:
    """Stage 4: ``sign(v) |v|^exponent``."""
    return np.sign(v) * np.abs(v) ** exponent


def saturate(u: np.ndarray, limit: float) -> np.ndarray:
    """Stage 5's limit: every component within ±``limit``."""
    return np.clip(u, -limit, limit)


def quantize(u: np.ndarray, threshold: float) -> np.ndarray:
    """Stage 6: ``sign(u)`` per axis where ``|u| ≥ threshold``, else 0 (an EMG-like or switch
    interface: off or full, nothing in between)."""
    return np.where(np.abs(u) >= threshold, np.sign(u), 0.0)


def shape(profile: Profile, f: np.ndarray) -> np.ndarray:
    """Stages 3–6 on a (mapped, smoothed) deflection ``f``: the command."""
    v = curve(dead_zone(np.clip(f, -1.0, 1.0), profile.dead_zone), profile.exponent)
    u = saturate(profile.gain * v, profile.saturation)
    return quantize(u, profile.quantize_threshold) if profile.quantize else u


def apply_profile(
    profile: Profile, raw: Any, filtered: np.ndarray | None = None, dt: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """A raw reading (3,) in [−1, 1] through the whole profile.

    Args:
        profile: The person's settings.
        raw: The device's deflection (3,); values beyond ±1 are clipped after mapping.
        filtered: The smoothing filter's state returned by the previous call (None: at rest).
        dt: Time since the previous call, s.

    Returns:
        ``(command, filtered)``: the command (3,) in [−saturation, saturation] (in {−1, 0, 1}
        with ``quantize``), and the filter state to pass to the next call.
    """
    f = smooth(map_axes(profile, raw), filtered, dt, profile.smoothing_s)
    return shape(profile, f), f


def _three(v: list[float]) -> tuple[float, float, float]:
    return (v[0], v[1], v[2])


def calibrate(profile: Profile, rest: Any, limits: Any, margin: float = 1.5) -> Profile:
    """``profile`` calibrated to one device from raw readings (3,) in [−1, 1]: ``rest`` taken
    with the stick let go, ``limits`` while it is moved to its limits every way.

    Per raw axis the centre is the median at rest and the limits are the extremes seen; an
    axis that moved less than :data:`MIN_CALIBRATION_TRAVEL` either way keeps its calibration
    (a device without it, or not moved). The dead zone becomes ``margin`` times the largest
    calibrated deflection seen at rest, so a hand-off stick gives no command.

    Raises:
        InvalidInputError: No readings, readings that are not (N, 3) in [−1, 1], or no axis
            moved.
    """
    r, m = (np.asarray(a, dtype=float).reshape(-1, 3) if np.size(a) else np.zeros((0, 3))
            for a in (rest, limits))
    if not len(r) or not len(m):
        raise InvalidInputError("calibration: needs readings at rest and at the limits")
    if not (np.all(np.abs(r) <= 1.0) and np.all(np.abs(m) <= 1.0)):  # NaN fails it too
        raise InvalidInputError("calibration: readings must be numbers in [-1, 1]")
    centre, low, high = list(profile.centre), list(profile.low), list(profile.high)
    c = np.median(r, axis=0)
    lo, hi = np.minimum(m.min(axis=0), r.min(axis=0)), np.maximum(m.max(axis=0), r.max(axis=0))
    moved = [i for i in range(3)
             if hi[i] - c[i] >= MIN_CALIBRATION_TRAVEL and c[i] - lo[i] >= MIN_CALIBRATION_TRAVEL]
    if not moved:
        raise InvalidInputError("calibration: no axis moved to its limits both ways")
    for i in moved:
        centre[i], low[i], high[i] = float(c[i]), float(lo[i]), float(hi[i])
    fitted = replace(profile, centre=_three(centre), low=_three(low), high=_three(high))
    noise = np.abs(np.stack([calibrated(fitted, x) for x in r])[:, moved]).max()
    return replace(fitted, dead_zone=float(min(_RANGES["dead_zone"][1], margin * noise)))


# ---------------------------------------------------------------------- the file
def get_profile(name: str) -> Profile:
    """A named preset.

    Raises:
        InvalidInputError: Unknown name; the message lists the presets.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise InvalidInputError(
            f"unknown input profile {name!r}; presets: {', '.join(PRESETS)} (or a JSON file)"
        ) from None


def _axis(v: Any, where: str) -> int | None:
    if v is None:
        return None
    if isinstance(v, str) and v in AXIS_NAMES:
        return AXIS_NAMES.index(v)
    raise InvalidInputError(f"{where}: expected 'x', 'y', 'z' or null, got {v!r:.40}")


def _triple(d: dict, key: str) -> list:
    v = d[key]
    if not isinstance(v, list) or len(v) != 3:
        raise InvalidInputError(f"{key}: expected a list of three entries, got {v!r:.60}")
    return v


def profile_from_dict(d: Any, name: str = "profile") -> Profile:
    """A profile from its file form (module docstring): ``preset`` and the entries it changes.

    Raises:
        InvalidInputError: One line naming the entry and what it should be.
    """
    if not isinstance(d, dict):
        raise InvalidInputError(f"expected a JSON object, got {type(d).__name__}")
    if d.get("format", FORMAT) != FORMAT:
        raise InvalidInputError(f"format: expected {FORMAT!r}, got {d['format']!r:.40}")
    if d.get("version", VERSION) != VERSION:
        raise InvalidInputError(f"version {d['version']!r:.20} is not supported "
                                f"(this sct_sim reads version {VERSION})")
    known = {f.name for f in fields(Profile)} | {"format", "version", "preset"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise InvalidInputError(f"unknown entry {unknown[0]!r:.40} (entries: "
                                f"{', '.join(sorted(known))})")
    preset = d.get("preset", "default")
    if not isinstance(preset, str):
        raise InvalidInputError(f"preset: expected a name, got {preset!r:.40}")
    changes: dict[str, Any] = {"name": d.get("name", name)}
    if not isinstance(changes["name"], str):
        raise InvalidInputError(f"name: expected a string, got {changes['name']!r:.40}")
    for key in _RANGES:
        if key in d:
            changes[key] = d[key]  # the Profile checks the range and names the entry
    for key in ("quantize", "dead_man"):
        if key in d:
            changes[key] = d[key]
    if "axes" in d:
        changes["axes"] = tuple(_axis(v, f"axes[{i}]") for i, v in enumerate(_triple(d, "axes")))
    if "invert" in d:
        changes["invert"] = tuple(_triple(d, "invert"))
    for key in ("centre", "low", "high"):
        if key in d:
            changes[key] = tuple(_triple(d, key))
    try:
        return replace(get_profile(preset), **changes)
    except InvalidInputError as exc:
        raise InvalidInputError(one_line(exc).removeprefix("profile ")) from None


def load_profile(path: str | Path) -> Profile:
    """Read and validate a profile file (its name defaults to the file's stem).

    Raises:
        FileFormatError: One line naming the file and the problem (missing, not JSON, an
            unknown entry, a value out of range, naming the entry).
    """
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{path}: no such input profile (presets, by name: "
                              f"{', '.join(PRESETS)})")
    data = read_json(path, "an input profile")
    try:
        return profile_from_dict(data, name=path.stem)
    except SctSimError as exc:
        raise FileFormatError(f"{path}: {one_line(exc)}") from exc


def resolve_profile(spec: str | Path) -> Profile:
    """A preset by name, or a profile file by path (what ``--profile`` takes)."""
    if isinstance(spec, str) and spec in PRESETS:
        return PRESETS[spec]
    return load_profile(spec)


def save_profile(profile: Profile, path: str | Path) -> Path:
    """Write ``profile`` as JSON, atomically; :func:`load_profile` reads it back equal."""
    return atomic_write_text(path, json.dumps(profile.to_dict(), indent=1) + "\n")
