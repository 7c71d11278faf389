"""Input profiles (docs/design.md §11): each stage against an independent per-axis formula,
limit cases, monotonicity, symmetry, idempotent quantisation, the filter's exact step response,
the file's one-line errors, and the simulated people's commands unchanged by going through it."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sct_sim.devices import PRESETS, Profile, apply_profile, load_profile, save_profile
from sct_sim.devices.profile import calibrate, quantize, resolve_profile, smooth
from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.users import CorrectorParams, PilotParams

unit = st.floats(-1.0, 1.0, allow_nan=False)
vectors = st.tuples(unit, unit, unit).map(np.array)
profiles = st.builds(
    Profile,
    dead_zone=st.floats(0.0, 0.95),
    gain=st.floats(0.05, 10.0),
    exponent=st.floats(0.2, 5.0),
    saturation=st.floats(0.05, 1.0),
)


def expected_axis(p: Profile, x: float) -> float:
    """One axis of a stateless profile, written from the stages' definitions (module
    docstring of sct_sim.devices.profile), in plain scalar arithmetic."""
    x = max(-1.0, min(1.0, x))
    a = abs(x)
    v = 0.0 if a <= p.dead_zone else math.copysign((a - p.dead_zone) / (1 - p.dead_zone), x)
    v = math.copysign(abs(v) ** p.exponent, v) if v else 0.0
    v = max(-p.saturation, min(p.saturation, p.gain * v))
    if p.quantize:
        v = math.copysign(1.0, v) if abs(v) >= p.quantize_threshold and v else 0.0
    return v


@settings(max_examples=300, deadline=None)
@given(profiles, vectors, st.booleans())
def test_each_axis_is_the_stages_formula(p, x, quantized):
    if quantized and p.saturation >= 0.5:
        p = Profile(**{**p.__dict__, "quantize": True})
    u, _ = apply_profile(p, x)
    assert u == pytest.approx([expected_axis(p, xi) for xi in x], abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(profiles, unit, unit)
def test_monotone_and_odd(p, a, b):
    lo, hi = sorted((a, b))
    u_lo, u_hi = apply_profile(p, [lo, 0, 0])[0][0], apply_profile(p, [hi, 0, 0])[0][0]
    assert u_lo <= u_hi + 1e-15
    assert apply_profile(p, [-a, 0, 0])[0][0] == pytest.approx(-apply_profile(p, [a, 0, 0])[0][0])
    assert abs(u_hi) <= p.saturation


def test_limit_cases_of_the_presets():
    for p in PRESETS.values():
        assert np.array_equal(apply_profile(p, np.zeros(3))[0], np.zeros(3))
    default = PRESETS["default"]
    # Full deflection stays full despite the dead zone; the dead zone's edge gives nothing.
    assert apply_profile(default, [1.0, -1.0, 1.0])[0] == pytest.approx([1.0, -1.0, 1.0])
    assert np.array_equal(apply_profile(default, [0.05, -0.05, 0.0])[0], np.zeros(3))
    fine = PRESETS["fine"]
    # Half speed at full deflection; at half deflection (0.5-0.1)/0.9 squared, halved.
    steady, _ = apply_profile(fine, [1.0, 0.5, 0.0], np.array([1.0, 0.5, 0.0]), 0.0)
    assert steady == pytest.approx([0.5, 0.5 * (0.4 / 0.9) ** 2, 0.0])


@given(vectors, st.floats(0.0, 1.0))
def test_quantisation_gives_three_values_and_is_idempotent(u, q):
    once = quantize(u, q)
    assert set(np.unique(once)) <= {-1.0, 0.0, 1.0}
    assert np.array_equal(quantize(once, q), once)
    low = PRESETS["low-bandwidth"]
    out = apply_profile(low, u)[0]
    assert set(np.unique(out)) <= {-1.0, 0.0, 1.0}
    assert np.array_equal(apply_profile(low, out)[0], out)
    assert np.array_equal(out, np.where(np.abs(u) >= 0.5, np.sign(u), 0.0))


def test_smoothing_is_the_exact_first_order_step_response():
    tau = 0.2
    p = Profile(dead_zone=0.0, smoothing_s=tau)
    f, t = None, 0.0
    for dt in [0.013, 0.02, 0.001, 0.05, 0.016] * 4:  # uneven ticks
        u, f = apply_profile(p, [1.0, -0.5, 0.0], f, dt)
        t += dt
    assert u == pytest.approx([1 - math.exp(-t / tau), -0.5 * (1 - math.exp(-t / tau)), 0.0])
    # One long step equals the many short ones (the filter is exact, not Euler).
    one = smooth(np.array([1.0, -0.5, 0.0]), np.zeros(3), t, tau)
    assert one == pytest.approx(f, rel=1e-12)
    assert np.array_equal(smooth(np.ones(3), np.zeros(3), 0.1, 0.0), np.ones(3))


def test_a_smoothed_release_ends_in_the_dead_zone():
    tau, d = 0.1, 0.1
    p = Profile(dead_zone=d, smoothing_s=tau)
    f = np.array([1.0, 0.0, 0.0])
    out, dt = [], 0.01
    for _ in range(100):
        u, f = apply_profile(p, np.zeros(3), f, dt)
        out.append(u[0])
    ends = tau * math.log(1 / d)  # e^(−t/τ) = d: the filter leaves the dead zone's edge
    k = int(np.argmax(np.array(out) == 0.0))
    assert abs((k + 1) * dt - ends) <= dt
    assert all(v == 0.0 for v in out[k:])


def test_axis_mapping_and_inversion():
    p = Profile(dead_zone=0.0, axes=(1, None, 0), invert=(True, False, False))
    assert np.array_equal(apply_profile(p, [0.3, -0.7, 0.9])[0], [0.7, 0.0, 0.3])


def test_profile_file_round_trip_and_presets(tmp_path):
    p = Profile(name="alice", dead_zone=0.12, gain=0.7, exponent=1.5, smoothing_s=0.05,
                axes=(2, 0, None), invert=(False, True, False), saturation=0.8, dead_man=True,
                centre=(0.1, 0.0, -0.05), low=(-0.8, -1.0, -1.0), high=(0.9, 1.0, 0.7))
    path = save_profile(p, tmp_path / "alice.json")
    assert load_profile(path) == p
    (tmp_path / "bob.json").write_text(json.dumps({"preset": "fine", "gain": 0.3}))
    bob = load_profile(tmp_path / "bob.json")
    assert (bob.name, bob.gain, bob.exponent) == ("bob", 0.3, PRESETS["fine"].exponent)
    assert resolve_profile("low-bandwidth").quantize
    assert resolve_profile(str(path)) == p


@pytest.mark.parametrize("entries, field", [
    ({"gain": 0}, "gain"),
    ({"dead_zone": "wide"}, "dead_zone"),
    ({"dead_zone": 1.0}, "dead_zone"),
    ({"exponent": float("nan")}, "exponent"),
    ({"smoothing_s": -1}, "smoothing_s"),
    ({"axes": ["x", "x", "z"]}, "axes"),
    ({"axes": ["x", "w", "z"]}, "axes[1]"),
    ({"axes": ["x", "y"]}, "axes"),
    ({"invert": [1, 0, 0]}, "invert"),
    ({"quantize": "yes"}, "quantize"),
    ({"gian": 1.0}, "gian"),
    ({"preset": "turbo"}, "turbo"),
    ({"quantize": True, "saturation": 0.4}, "quantize_threshold"),
    ({"version": 7}, "version"),
    ({"centre": [0, 0, 2]}, "centre"),
    ({"low": [0.5, -1, -1]}, "low, centre, high: raw axis x"),
    ({"format": "sct_sim.sct"}, "format"),
])
def test_a_malformed_profile_is_one_line_naming_the_field(tmp_path, entries, field):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(entries))
    with pytest.raises(FileFormatError) as info:
        load_profile(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and field in message


@pytest.mark.parametrize("text, words", [
    ("{", "not valid JSON"), ("[1, 2]", "JSON object"), (None, "no such input profile"),
])
def test_an_unreadable_profile_is_one_line(tmp_path, text, words):
    path = tmp_path / "p.json"
    if text is not None:
        path.write_text(text)
    with pytest.raises(FileFormatError, match=words):
        load_profile(path)
    with pytest.raises(FileFormatError, match="is a folder"):
        load_profile(tmp_path)


def test_profile_checks_its_own_values():
    with pytest.raises(InvalidInputError, match="saturation"):
        Profile(saturation=0.0)
    with pytest.raises(InvalidInputError, match="raw command"):
        apply_profile(PRESETS["default"], [np.nan, 0, 0])


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(-5, 5) | st.sampled_from([-0.0, 0.5, -1.0])] * 3).map(np.array),
       st.floats(0.05, 1.0), st.booleans(), st.floats(0.0, 1.0))
def test_the_pilots_commands_are_what_they_were(u, saturation, quantized, deadband):
    """Bit for bit the pilot's former clip-then-quantise and the corrector's quantise-then-clip
    (written out here), now through the profile; only an input of exactly −0.0 now gives +0.0
    (``+ 0.0`` below makes the two zeros one)."""
    if quantized and deadband > saturation:  # every command would be zero: refused
        with pytest.raises(InvalidInputError, match="pilot deadband"):
            PilotParams(saturation=saturation, quantize=quantized, deadband=deadband)
        return
    params = PilotParams(saturation=saturation, quantize=quantized, deadband=deadband)
    old = np.clip(u, -saturation, saturation)
    if quantized:
        old = np.where(np.abs(old) >= deadband, np.sign(old), 0.0)
    new = apply_profile(params.profile(), u)[0]
    assert (new + 0.0).tobytes() == (old + 0.0).tobytes()
    corrector = CorrectorParams(quantize=quantized)
    old = np.where(np.abs(u) >= 0.5, np.sign(u), 0.0) if quantized else u
    new = apply_profile(Profile(dead_zone=0.0, quantize=corrector.quantize), u)[0]
    assert (new + 0.0).tobytes() == (np.clip(old, -1.0, 1.0) + 0.0).tobytes()


def test_calibration_of_a_stick_that_rests_off_centre_and_falls_short():
    rng = np.random.default_rng(3)
    # Raw x rests at 0.1 with a jitter of ±0.02 and reaches −0.8 and 0.9; raw y is a good axis;
    # raw z is never moved (a two-axis stick).
    rest = np.column_stack([0.1 + rng.uniform(-0.02, 0.02, 200), rng.uniform(-0.01, 0.01, 200),
                            np.zeros(200)])
    sweep = np.column_stack([np.linspace(-0.8, 0.9, 300), np.linspace(1.0, -1.0, 300),
                             np.zeros(300)])
    p = calibrate(Profile(dead_zone=0.0), rest, sweep)
    assert p.centre[:2] == pytest.approx([0.1, 0.0], abs=0.005)
    assert (p.low[0], p.high[0]) == (-0.8, 0.9) and (p.low[2], p.centre[2], p.high[2]) == (-1, 0, 1)
    # Each side's jitter over its span, times the margin 1.5: the rest gives no command.
    assert p.dead_zone == pytest.approx(1.5 * 0.02 / 0.8, rel=0.1)
    assert all(not apply_profile(p, x)[0].any() for x in rest)
    assert apply_profile(p, [0.9, -1.0, 0.0])[0] == pytest.approx([1.0, -1.0, 0.0])
    assert apply_profile(p, [-0.8, 1.0, 0.0])[0] == pytest.approx([-1.0, 1.0, 0.0])
    xs = np.linspace(-1, 1, 101)
    out = [apply_profile(p, [x, 0, 0])[0][0] for x in xs]
    assert np.all(np.diff(out) >= 0)  # still monotone, and beyond the limits it saturates
    with pytest.raises(InvalidInputError, match="no axis moved"):
        calibrate(Profile(), rest, rest)
    with pytest.raises(InvalidInputError, match="readings at rest"):
        calibrate(Profile(), [], sweep)
