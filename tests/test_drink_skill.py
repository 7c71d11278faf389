"""The drinking skill end to end: demonstrations → learned SCT (a site-anchored carry, the
hand-coded tilt) → the runtime and the drinking pilot in the physics → the judge; the shipped
drink SCT; bad input."""

import json

import numpy as np
import pytest

from sct_sim.cli import main
from sct_sim.demos import DemoSet
from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.resources import DRINK_SCT, default_sct
from sct_sim.sct import Runtime, SctState, SharedControlTemplate, TiltState, learn_sct
from sct_sim.sim import load_scenario
from sct_sim.sim.recording import record_scripted_demos
from sct_sim.trials.runner import TrialConfig, TrialRunner

PLACES = [(0.65, -0.65), (0.85, -0.65), (0.75, -0.45)]


@pytest.fixture(scope="module")
def drink_demos():
    return record_scripted_demos(load_scenario("drink"), n=6, seed=0, placements=PLACES)


@pytest.fixture(scope="module")
def drink_sct(drink_demos):
    return learn_sct(drink_demos, n_points=60)


@pytest.mark.slow
def test_the_demonstrations_name_the_drink_and_record_the_mouth(drink_demos, tmp_path):
    assert drink_demos.state_names == ("approach", "lift", "carry", "tilt", "return")
    path = drink_demos.save(tmp_path / "d.npz")
    loaded = DemoSet.load(path)
    assert loaded.site_names == ("mouth",)
    demo = loaded.demos[0]
    mouth = demo.site(loaded.site_names, "mouth")
    # The head is a mocap body jittered per reset, still during a demo: one place per demo.
    assert np.ptp(mouth, axis=0).max() == 0.0
    sim = load_scenario("drink")
    sim.reset(seed=0, object_xy=PLACES[0])
    np.testing.assert_allclose(mouth[0], sim.site_pos("mouth"))


@pytest.mark.slow
def test_the_learned_drink_has_its_states_anchors_and_frames(drink_sct, tmp_path):
    names = [s.name for s in drink_sct.states]
    assert drink_sct.name == "drink" and names == ["approach", "lift", "carry", "tilt", "return"]
    carry = drink_sct.state("carry")
    assert isinstance(carry, SctState) and carry.anchor == "site:mouth"
    assert sorted(f.kind for f in carry.frames) == ["object", "start"]
    assert isinstance(drink_sct.state("tilt"), TiltState)
    path = drink_sct.save(tmp_path / "drink.json")
    again = SharedControlTemplate.load(path)
    assert again.to_dict() == drink_sct.to_dict()


@pytest.mark.slow
def test_the_carry_ends_at_the_mouth_wherever_the_head_is(drink_sct):
    """Anchored at the mouth: the carry's end follows the head (here 5 cm forward)."""
    ends = []
    for scenario in ("drink", "drink-head-forward"):
        sim = load_scenario(scenario)
        sim.reset(seed=1)
        rt = Runtime(sim, drink_sct)
        rt.state_index = 2  # place the carry as if entered from the lift's end
        rt._enter_state(2, rt.target + [0.0, 0.0, 0.1], rt.target_quat)
        ends.append(rt.constraint.centers[-1] - sim.site_pos("mouth"))
    np.testing.assert_allclose(ends[0], ends[1], atol=0.01)
    assert np.linalg.norm(ends[0]) < 0.08  # the TCP just in front of the lips


@pytest.mark.slow
def test_an_expert_drinks_with_the_learned_sct(drink_sct, tmp_path):
    path = drink_sct.save(tmp_path / "drink.json")
    runner = TrialRunner(TrialConfig(scenario="drink", user="expert", sct=str(path),
                                     time_limit=90.0))
    record = runner.run(seed=3)
    assert record["success"], record
    assert record["drunk_at_s"] < record["time_s"]
    assert record["max_face_force_n"] <= 5.0 and record["closest_rim_to_mouth_m"] <= 0.03


@pytest.mark.slow
def test_the_mode_switching_baseline_switches_modes(tmp_path):
    runner = TrialRunner(TrialConfig(scenario="drink", user="expert", sct=None,
                                     time_limit=90.0))
    record = runner.run(seed=3)
    # Turning the cup three times and tipping it in steps takes many switches, whatever the
    # outcome; the SCT takes none.
    assert record["mode_switches"] >= 8, record


@pytest.mark.slow
def test_correction_bends_the_carry_and_refuses_the_tilt(drink_sct):
    sim = load_scenario("drink")
    sim.reset(seed=2)
    rt = Runtime(sim, drink_sct)
    rt._enter_state(2, rt.target + [0.0, 0.0, 0.1], rt.target_quat)
    before = rt.constraint.centers.copy()
    rt.enter_correction()
    for _ in range(100):
        rt.tick([0.0, 0.0, 1.0])
    record = rt.leave_correction()
    assert record is not None and record["state"] == "carry"
    assert np.abs(rt.constraint.centers - before).max() > 0.005
    rt._enter_state(3, rt.target, rt.target_quat)
    with pytest.raises(InvalidInputError, match="hand-coded: it has no learned constraint"):
        rt.enter_correction()
    assert rt.correction is None


def test_the_shipped_drink_sct_is_the_default_of_the_drink_scenarios():
    assert default_sct("drink") == DRINK_SCT
    sct = SharedControlTemplate.load(DRINK_SCT)
    assert sct.name == "drink" and sct.scene == "drink"
    assert sct.state("tilt").max_deg <= 45.0  # the cup turns in the fingers beyond


def test_an_sct_of_another_skill_is_refused_in_one_line(capsys, tmp_path):
    assert main(["trials", "--scenario", "drink", "--sct", "pick_cup", "--n", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "the 'pick' skill cannot run the 'drink' task" in err and "\n" not in err
    out = tmp_path / "a.json"
    assert main(["adapt", "--scenario", "cup-edge", "--sct", "drink_cup", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "the 'drink' skill cannot run the 'pick' task" in err and "\n" not in err
    assert not out.exists()


@pytest.mark.slow
def test_demonstrations_of_no_skill_are_refused_in_one_line(drink_demos, tmp_path, capsys):
    odd = DemoSet(drink_demos.demos, drink_demos.scene, state_names=(
        "approach", "lift", "carry", "sip", "return"), site_names=drink_demos.site_names)
    path = odd.save(tmp_path / "odd.npz")
    out = tmp_path / "odd.json"
    assert main(["learn", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "are no skill's states" in err and "\n" not in err
    assert not out.exists()


def test_a_file_with_an_unknown_state_kind_is_refused(tmp_path):
    d = json.loads(DRINK_SCT.read_text())
    d["states"][3]["kind"] = "pour"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(FileFormatError, match=r"states\[3\]\.kind: must be"):
        SharedControlTemplate.load(path)


def test_an_sct_naming_a_site_the_scene_lacks_is_refused_before_any_trial(tmp_path, capsys):
    d = json.loads(DRINK_SCT.read_text())
    d["states"][2]["anchor"] = "site:nose"
    d["states"][3]["site"] = "chin"
    path = tmp_path / "nose.json"
    path.write_text(json.dumps(d))
    assert main(["trials", "--scenario", "drink", "--sct", str(path), "--n", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "use the site(s) ['chin', 'nose'], which scenario 'drink' does not have" in err
    assert "\n" not in err
