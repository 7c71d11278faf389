"""The simulated pilot: its plan, and each imperfection doing what it says (no simulator)."""

import numpy as np
import pytest

from sct_sim.errors import InvalidInputError
from sct_sim.users import PRESETS, Observation, Pilot, PilotParams, get_preset

DT = 0.01
OBJECT = np.array([0.65, -0.65, 0.72])
GRASP_HEIGHT = 0.055
GRASP = OBJECT + [0.0, 0.0, GRASP_HEIGHT]
HORIZONTAL = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])  # points +x (w, x, y, z)
CLEAN = dict(noise_std=0.0, bias=0.0, perception_std=0.0)
STILL = GRASP + [-0.11, 0.025, 0.005]  # near the pre-grasp point: commands well inside (−1, 1)
NO_SETTLING = dict(settle_s=1e6)  # a still gripper would otherwise make the pilot move on


def obs(t, tcp, obj=OBJECT):
    return Observation(t, np.asarray(obj, dtype=float), np.asarray(tcp, dtype=float), HORIZONTAL)


def pilot(seed=0, **params):
    return Pilot(GRASP_HEIGHT, PilotParams(**params), seed=seed)


def closed_loop(p, tcp, seconds, v_max=0.1):
    """A point that moves as commanded (an ideal arm, no constraint); records everything."""
    tcp = np.asarray(tcp, dtype=float)
    log = []
    for k in range(round(seconds / DT)):
        u, press = p(obs(k * DT, tcp))
        log.append((k * DT, tcp.copy(), u, press, p.phase))
        tcp = tcp + v_max * DT * u
    return log


def test_plan_rises_then_pregrasp_then_in_then_trigger_then_up():
    p = pilot(**CLEAN, delay_s=0.0)
    start = GRASP + [-0.20, 0.03, -0.27]  # below the table top, in front of it
    log = closed_loop(p, start, 15.0)
    tcps = np.array([e[1] for e in log])
    below = tcps[:, 2] < OBJECT[2]
    # While below the surface the object stands on, the gripper does not move toward it.
    np.testing.assert_allclose(tcps[below, :2], np.broadcast_to(start[:2], tcps[below, :2].shape))
    pre = GRASP - [PilotParams().standoff, 0.0, 0.0]
    first_in = next(i for i, e in enumerate(log) if e[4] == "in")
    assert np.linalg.norm(tcps[first_in] - pre) < PilotParams().waypoint_tol + 0.002
    presses = [i for i, e in enumerate(log) if e[3]]
    assert len(presses) == 1  # one button press, although the command is held for 10 ticks
    assert np.linalg.norm(tcps[presses[0]] - GRASP) < PilotParams().trigger_tol + 0.002
    last_t, last_tcp, last_u, _, phase = log[-1]
    assert phase == "lift" and last_u.tolist() == [0.0, 0.0, 1.0]
    assert last_tcp[2] > GRASP[2] + 0.3


def test_zero_order_hold_holds():
    p = pilot(rate_hz=10.0, noise_std=0.3, delay_s=0.0)
    tcp = GRASP + [-0.3, 0.0, 0.05]
    out = []
    for k in range(100):  # the observation changes every tick, the command only at 10 Hz
        out.append(p(obs(k * DT, tcp + [0.001 * k, 0.0, 0.0]))[0])
    out = np.array(out).reshape(10, 10, 3)
    assert np.all(out == out[:, :1])  # constant within each 0.1 s
    assert np.all(np.any(out[1:, 0] != out[:-1, 0], axis=-1))  # and new every 0.1 s


def test_delay_delays():
    delay = 0.3
    p = pilot(**CLEAN, rate_hz=100.0, delay_s=delay)
    tcp = GRASP + [-0.3, 0.0, 0.05]
    far_side = OBJECT + [-0.6, 0.0, 0.0]  # at t = 1 s the object jumps behind the gripper
    cmds = np.array(
        [p(obs(k * DT, tcp, OBJECT if k * DT < 1.0 else far_side))[0] for k in range(200)]
    )
    t = np.arange(200) * DT
    assert np.all(cmds[t < delay - 1e-9] == 0.0)  # nothing before the first reaction
    assert cmds[round(delay / DT), 0] > 0.5
    flipped = t[cmds[:, 0] < 0]
    assert flipped[0] == pytest.approx(1.0 + delay)


def test_saturation_saturates():
    p = pilot(saturation=0.6, noise_std=0.5, bias=0.3, delay_s=0.0)
    cmds = np.array([p(obs(k * DT, GRASP + [-0.5, 0.4, 0.3]))[0] for k in range(500)])
    assert np.abs(cmds).max() == pytest.approx(0.6)
    assert np.mean(np.abs(cmds) == 0.6) > 0.5  # far from the goal: pinned at the limit


def test_low_bandwidth_commands_are_quantized_and_slow():
    p = Pilot.from_preset("low-bandwidth", GRASP_HEIGHT, seed=3)
    log = closed_loop(p, GRASP + [-0.20, 0.03, -0.27], 12.0)
    cmds = np.array([e[2] for e in log])
    assert set(np.unique(cmds)) <= {-1.0, 0.0, 1.0}
    assert len(np.unique(cmds)) == 3
    changes = np.flatnonzero(np.any(cmds[1:] != cmds[:-1], axis=1)) + 1
    assert np.all(np.diff(changes) >= round(1.0 / PRESETS["low-bandwidth"].rate_hz / DT))


def test_bias_is_a_constant_offset_of_the_given_size():
    a = pilot(seed=5, **(CLEAN | {"bias": 0.2}), **NO_SETTLING, delay_s=0.0)
    b = pilot(seed=5, **CLEAN, **NO_SETTLING, delay_s=0.0)
    diffs = np.array([a(obs(k * DT, STILL))[0] - b(obs(k * DT, STILL))[0] for k in range(300)])
    np.testing.assert_allclose(diffs, np.broadcast_to(diffs[0], diffs.shape), atol=1e-12)
    assert np.linalg.norm(diffs[0]) == pytest.approx(0.2)


def test_noise_has_the_given_spread():
    kw = dict(rate_hz=100.0, delay_s=0.0, **NO_SETTLING)
    noisy = pilot(seed=2, **(CLEAN | {"noise_std": 0.1}), **kw)
    clean = pilot(seed=2, **CLEAN, **kw)
    diff = np.array(
        [noisy(obs(k * DT, STILL))[0] - clean(obs(k * DT, STILL))[0] for k in range(3000)]
    )
    assert diff.std(axis=0) == pytest.approx([0.1, 0.1, 0.1], rel=0.1)
    assert np.abs(diff.mean(axis=0)).max() < 0.01


def test_perception_error_shifts_where_the_pilot_goes():
    p = pilot(seed=4, noise_std=0.0, bias=0.0, perception_std=0.01, delay_s=0.0)
    log = closed_loop(p, GRASP + [-0.10, 0.0, 0.0], 3.0)
    press = next(e for e in log if e[3])
    aimed = GRASP + p.perception_offset
    assert np.linalg.norm(p.perception_offset) > 0.005
    assert np.linalg.norm(press[1] - aimed) < np.linalg.norm(press[1] - GRASP)


def test_pilot_presses_when_the_gripper_goes_no_further():
    """Blocked 2 cm short of the grasp (e.g. by a constraint's end): "I am there"."""
    p = pilot(**CLEAN, delay_s=0.0)
    stop_x = GRASP[0] - 0.02
    tcp = GRASP + [-0.10, 0.0, 0.0]
    pressed_at = None
    for k in range(300):
        u, press = p(obs(k * DT, tcp))
        if press:
            pressed_at = k * DT
            break
        tcp = tcp + 0.1 * DT * u
        tcp[0] = min(tcp[0], stop_x)
    assert pressed_at is not None and np.linalg.norm(tcp - GRASP) > PilotParams().trigger_tol



def test_pilot_does_not_back_away_from_the_object_to_reach_the_pregrasp_point():
    """Already as close to the grasp point as the pre-grasp point is (a constraint led the
    gripper up a ramp below it): the person goes in, toward the object, instead of back."""
    p = pilot(**CLEAN, delay_s=0.0, **NO_SETTLING)
    below_ahead = GRASP + [-0.06, 0.0, -0.04]  # 7.2 cm from the grasp, 6.4 cm from pre-grasp
    u, _ = p(obs(0.0, below_ahead))
    assert p.phase == "in" and u[0] > 0 and u[2] > 0  # forward and up, to the grasp point
    behind = GRASP + [-0.16, 0.0, -0.04]  # farther from the grasp than the pre-grasp point is
    q = pilot(**CLEAN, delay_s=0.0, **NO_SETTLING)
    q(obs(0.0, behind))
    assert q.phase == "approach"

def test_same_seed_same_pilot():
    runs = []
    for seed in (7, 7, 8):
        p = Pilot.from_preset("novice", GRASP_HEIGHT, seed=seed)
        runs.append(np.array([e[2] for e in closed_loop(p, GRASP + [-0.2, 0.03, -0.27], 3.0)]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    p.reset(7)  # reset replays the first run
    np.testing.assert_array_equal(
        np.array([e[2] for e in closed_loop(p, GRASP + [-0.2, 0.03, -0.27], 3.0)]), runs[0]
    )


def test_bad_parameters_and_presets():
    for bad in (
        dict(rate_hz=0.0),
        dict(delay_s=-0.1),
        dict(saturation=1.5),
        dict(noise_std=np.nan),
    ):
        with pytest.raises(InvalidInputError, match="pilot"):
            PilotParams(**bad)
    with pytest.raises(InvalidInputError, match="known: expert, novice, low-band"):
        get_preset("pro")


def test_pilot_presses_when_the_page_says_the_gripper_is_at_the_grasp_pose():
    """Held 2 cm from where the person thinks the grasp is (a millimetre-wide tube end, a
    misjudged object), with a hand too noisy to stand still: the page's "at the grasp pose"
    notice makes the person press; without it they keep pushing. Farther than notice_tol
    the notice alone does not."""
    def presses(at_end, offset, seconds=3.0):
        p = pilot(**CLEAN, delay_s=0.0, **NO_SETTLING)
        for k in range(round(seconds / DT)):
            jiggle = 0.004 * np.sin(k)  # never still for settle_s
            o = Observation(k * DT, OBJECT, GRASP + offset + [jiggle, 0.0, 0.0], HORIZONTAL, at_end)
            if p(o)[1]:
                return True
        return False

    near = np.array([-0.02, 0.0, -0.03])  # 3.6 cm: beyond settle_tol, within notice_tol
    assert not presses(False, near)
    assert presses(True, near)
    assert not presses(True, np.array([-PilotParams().notice_tol - 0.01, 0.0, 0.0]))
