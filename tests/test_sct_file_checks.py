"""An SCT file is held to what learning and correction mode guarantee (issue 31 item 6): its
reference inputs strictly increase, and its corrections do not fold the path; the error names
the entry."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from sct_sim.errors import FileFormatError
from sct_sim.learning import NullSpaceAction
from sct_sim.resources import OBJECT_ONLY_SCT, SHIPPED_SCT_DIR
from sct_sim.sct import SharedControlTemplate

DATA = json.loads(Path(OBJECT_ONLY_SCT).read_text())
TP_DATA = json.loads((SHIPPED_SCT_DIR / "pick_cup.json").read_text())  # task-parameterised


def _load_error(tmp_path, data) -> str:
    path = tmp_path / "case.json"
    path.write_text(json.dumps(data))
    with pytest.raises(FileFormatError) as info:
        SharedControlTemplate.load(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def _swapped(s):
    s = list(s)
    s[10], s[11] = s[11], s[10]
    return s


@pytest.mark.parametrize("edit", [_swapped, lambda s: s[::-1], lambda s: [0.5] * len(s),
                                  lambda s: [*s[:5], s[4], *s[6:]]],
                         ids=["swapped", "reversed", "constant", "repeated"])
def test_reference_inputs_must_strictly_increase(tmp_path, edit):
    data = json.loads(json.dumps(DATA))
    ref = data["states"][1]["reference"]
    ref["s"] = edit(ref["s"])
    msg = _load_error(tmp_path, data)
    assert "states[1].reference.s: expected strictly increasing" in msg
    tp = json.loads(json.dumps(TP_DATA))
    frame = tp["states"][0]["frames"][1]["reference"]
    frame["s"] = edit(frame["s"])
    assert "states[0].frames[1].reference.s: expected strictly increasing" in _load_error(
        tmp_path, tp)


def _with_correction(data, state: int, actions: list[NullSpaceAction]):
    data = json.loads(json.dumps(data))
    data["states"][state]["corrections"].append(
        [{"s_hat": a.s_hat, "xi_hat": a.xi_hat.tolist()} for a in actions])
    return data


def _displacing(state, s_hat: float, by: list[float]) -> NullSpaceAction:
    """One action at ``s_hat`` that moves the mean there by ``by`` metres (eq 5)."""
    p = np.diagonal(state.fitted_kmp.projector(np.array([s_hat]), s_hat)[0])
    return NullSpaceAction(s_hat, np.asarray(by) / p)


def test_a_correction_that_folds_the_path_is_refused(tmp_path):
    """One large action in mid-path: a spike 30 cm long whose sides turn back."""
    sct = SharedControlTemplate.from_dict(DATA)
    approach = sct.states[0]
    s_hat = float(approach.inputs[50])
    spike = _displacing(approach, s_hat, [-0.3, 0.0, 0.0])
    bent = approach.fitted_kmp.predict_mean(approach.inputs, [spike])
    assert np.abs(bent - approach.constraint.centers).max() > 0.25  # what loaded before
    data = _with_correction(DATA, 0, [NullSpaceAction(0.3, np.array([0.0, 0.0, 1e3]))])
    data = _with_correction(data, 0, [spike])
    msg = _load_error(tmp_path, data)
    assert re.search(r"states\[0\]\.corrections\[1\]: folds the path back at s = 0\.[45]", msg)
    assert "refuses such a bend" in msg


def test_a_correction_that_moves_the_grasp_pose_loads(tmp_path):
    """Moving the end of the path moves the goal: the stretches that reach it are not judged
    (sct_sim.sct.folds), so a file holding such a correction loads, with its bend."""
    sct = SharedControlTemplate.from_dict(DATA)
    for i, by in ((0, [-0.04, 0.0, 0.06]), (1, [0.05, 0.0, 0.0])):
        state = sct.states[i]
        data = _with_correction(DATA, i, [_displacing(state, 1.0, by)])
        path = tmp_path / f"moved{i}.json"
        path.write_text(json.dumps(data))
        loaded = SharedControlTemplate.load(path).states[i]
        np.testing.assert_allclose(loaded.constraint.centers[-1] - state.constraint.centers[-1],
                                   by, atol=1e-5)
