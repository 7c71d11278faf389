"""One rule for which SCT may run on which scenario (sct_sim.pairing), the same words from every
command, before any work or output (issue 31 item 6)."""

import json
from pathlib import Path

import pytest

from sct_sim.cli import main
from sct_sim.errors import InvalidInputError
from sct_sim.pairing import check_pairing
from sct_sim.resources import OBJECT_ONLY_SCT, SHIPPED_SCT_DIR
from sct_sim.sct import SharedControlTemplate
from sct_sim.trials.sweep import SweepSpec

DRINK_ON_PICK = ("assets/sct/drink_cup.json: an SCT for the 'drink' skill cannot run the 'pick' "
                 "task of scenario 'cup-edge' (its shipped SCT: assets/sct/pick_cup.json)")


@pytest.mark.parametrize("argv", [
    ["trials", "--n", "1"],
    ["sweep", "--x", "0.6", "0.6", "--y", "-0.6", "-0.6", "--step", "0.05", "--user", "expert",
      "--n", "1", "--out", "{tmp}/sweep"],
    ["adapt", "--out", "{tmp}/a.json", "--report", "{tmp}/r.json"],
    ["teleop", "--port", "0"],
], ids=lambda a: a[0])
def test_every_command_refuses_another_skill_in_the_same_words(argv, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main([*argv, "--scenario", "cup-edge", "--sct", "drink_cup"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and DRINK_ON_PICK in err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_an_sct_adapted_to_another_object_runs_there():
    """The shipped thermos SCT was learned on the cup and adapted on the thermos: it keeps the
    cup as its object, and a sweep on the thermos takes it (one was refused for that)."""
    path = str(SHIPPED_SCT_DIR / "pick_thermos.json")
    sct = SharedControlTemplate.load(path)
    assert sct.object_kind == "cup" and sct.scene == "thermos"
    check_pairing(sct, path, "thermos")
    SweepSpec("thermos", (path,), True, ("expert",), (0.6,), (-0.6,), 1, 0).validate()


def test_a_site_the_scene_lacks_is_named(tmp_path):
    data = json.loads(Path(OBJECT_ONLY_SCT).read_text())
    data["states"][1]["anchor"] = "site:mouth"
    path = tmp_path / "mouth.json"
    path.write_text(json.dumps(data))
    sct = SharedControlTemplate.load(path)
    with pytest.raises(InvalidInputError, match=r"site\(s\) \['mouth'\], which scenario "
                                                 r"'cup-edge' does not have"):
        check_pairing(sct, path, "cup-edge")
    assert main(["adapt", "--scenario", "cup-edge", "--sct", str(path), "--out",
                 str(tmp_path / "a.json")]) == 2
    assert not (tmp_path / "a.json").exists()


@pytest.mark.parametrize("xy", [("5", "5"), ("1.3", "-0.9"), ("1.2", "-0.2")])
def test_adapt_refuses_a_placement_no_trial_could_start_from(xy, tmp_path, capsys):
    out = tmp_path / "a.json"
    assert main(["adapt", "--scenario", "cup-edge", "--sct", "pick_cup", "--out", str(out),
                 "--object-pos", *xy]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--object-pos: object position" in err
    assert not out.exists()
    assert main(["trials", "--scenario", "cup-edge", "--object-pos", *xy, "--n", "1"]) == 2
    assert err.split("--object-pos:")[1] == capsys.readouterr().err.split("--object-pos:")[1]
