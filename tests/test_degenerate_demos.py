"""Degenerate demonstrations are refused or warned about, with the threshold in the message."""

import copy
import re
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from sct_sim import cli
from sct_sim.demos import Demo, DemoSet
from sct_sim.errors import DemoWarning, InvalidInputError
from sct_sim.sct import learn_sct
from sct_sim.sct.learn import MAX_LENGTH_RATIO, MIN_STATE_SAMPLES, check_demonstrations

DEMO_FILE = Path(__file__).resolve().parents[1] / "assets" / "demos" / "pick_cup.npz"


@pytest.fixture()
def demo_set():
    return DemoSet.load(DEMO_FILE)


def _select(demo: Demo, mask: np.ndarray) -> Demo:
    return Demo(**{f.name: getattr(demo, f.name)[mask] for f in fields(demo)})


def _shorten_approach(demo: Demo, keep: int) -> Demo:
    """The demo with its approach cut to its last ``keep`` samples (the lift is kept)."""
    idx = np.flatnonzero(demo.phase == 0)
    mask = np.ones(len(demo), bool)
    mask[idx[: len(idx) - keep]] = False
    return _select(demo, mask)


@pytest.mark.filterwarnings("ignore:demos .* are identical")
def test_identical_demos_are_refused(demo_set):
    copies = DemoSet([copy.deepcopy(demo_set.demos[0]) for _ in range(5)], demo_set.scene)
    with pytest.raises(InvalidInputError, match=r"copies of one another .* below 1 mm"):
        learn_sct(copies)


def test_nearly_identical_demos_are_refused_but_real_spread_is_not(demo_set):
    """Copies with 0.1 mm of noise are still copies; the shipped demos learn silently."""
    rng = np.random.default_rng(0)
    noisy = []
    for _ in range(4):
        d = copy.deepcopy(demo_set.demos[0])
        d.tcp_pos = d.tcp_pos + rng.normal(0.0, 1e-4, d.tcp_pos.shape)
        noisy.append(d)
    with pytest.raises(InvalidInputError, match="copies of one another"):
        learn_sct(DemoSet(noisy, demo_set.scene))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_demonstrations(demo_set)  # no warning for real demonstrations


@pytest.mark.parametrize("keep", [4, MIN_STATE_SAMPLES - 1])
def test_too_few_samples_are_refused_with_the_threshold(demo_set, keep):
    demos = [_shorten_approach(demo_set.demos[1], keep), *demo_set.demos[1:]]
    with pytest.raises(InvalidInputError,
                       match=rf"demo 0: state 'approach' has {keep} samples, fewer than "
                             rf"{MIN_STATE_SAMPLES}"):
        learn_sct(DemoSet(demos, demo_set.scene))
    # exactly at the threshold it is accepted by the check
    ok = [_shorten_approach(demo_set.demos[1], MIN_STATE_SAMPLES), *demo_set.demos[1:]]
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        check_demonstrations(DemoSet(ok, demo_set.scene))


def test_a_demo_20x_shorter_draws_a_warning_naming_it(demo_set):
    i = max(range(len(demo_set.demos)), key=lambda k: len(demo_set.demos[k]))
    d = demo_set.demos[i]  # the longest: every 20th sample keeps 10 lift samples
    short = _select(d, np.arange(len(d)) % 20 == 0)
    demos = DemoSet([*demo_set.demos[:i], short, *demo_set.demos[i + 1 :]], demo_set.scene)
    with pytest.warns(DemoWarning) as caught:  # every state of the demo is shorter: one each
        check_demonstrations(demos)
    named = [str(w.message) for w in caught if str(w.message).startswith(f"demo {i}: state ")]
    assert len(named) == len(caught) >= 1, [str(w.message) for w in caught]
    assert any(re.match(rf"demo {i}: state 'approach' .* fewer than the median .*above "
                        rf"{MAX_LENGTH_RATIO:g}x", m) for m in named), named


def test_duplicate_demos_draw_a_warning(demo_set):
    demos = DemoSet([*demo_set.demos, copy.deepcopy(demo_set.demos[2])], demo_set.scene)
    with pytest.warns(DemoWarning, match="demos 2 and 5 are identical"):
        check_demonstrations(demos)


def test_learn_prints_warnings_as_one_line_each(demo_set, tmp_path, capsys):
    d = max(demo_set.demos, key=len)
    short = _select(d, np.arange(len(d)) % 20 == 0)
    rest = [x for x in demo_set.demos if x is not d]
    path = DemoSet([short, *rest], demo_set.scene).save(tmp_path / "d.npz")
    assert cli.main(["learn", str(path), "--out", str(tmp_path / "s.json")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2  # one per state
    assert all(line.startswith(f"sct-sim learn: warning: {path}: demo 0: state ") for line in err)


@pytest.mark.filterwarnings("ignore:demos .* are identical")
def test_learn_refuses_identical_demos_in_one_line(demo_set, tmp_path, capsys):
    path = DemoSet([copy.deepcopy(demo_set.demos[0]) for _ in range(3)],
                   demo_set.scene).save(tmp_path / "same.npz")
    out = tmp_path / "s.json"
    assert cli.main(["learn", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "copies of one another" in err[0]
    assert not out.exists()
