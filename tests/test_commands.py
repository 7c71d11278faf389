"""record → learn → playback from the command line, and one-line errors for bad arguments."""

import copy
import json

import numpy as np
import pytest

from sct_sim import cli
from sct_sim.demos import DemoSet
from sct_sim.sct import SharedControlTemplate
from sct_sim.sim import load_scenario
from sct_sim.sim.recording import playback_states, playback_targets


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "d.npz"
    assert cli.main(["record", "--scripted", "--n", "3", "--seed", "5", "--out", str(path)]) == 0
    return path


def test_record_writes_labelled_demos(demo_file):
    demos = DemoSet.load(demo_file)
    assert len(demos.demos) == 3 and demos.scene == "cup-edge" and demos.source == "scripted"
    for d in demos.demos:
        assert d.phase[0] == 0 and d.phase[-1] == 1 and np.all(np.diff(d.phase) >= 0)
        assert d.object_pose[-1, 2] - d.object_pose[0, 2] > 0.10  # the teacher lifted the cup
        start_z = d.tcp_pos[0, 2]
        assert start_z < 0.72  # the approach starts below the table top (docs/design.md §5.1)


def _inside_fractions(text):
    rows = [line.split() for line in text.splitlines() if line.endswith("%")]
    return {row[0]: float(row[-1].rstrip("%")) for row in rows}


def test_learn_writes_a_loadable_sct(demo_file, tmp_path, capsys):
    out = tmp_path / "pick.json"
    assert cli.main(["learn", str(demo_file), "--out", str(out)]) == 0
    sct = SharedControlTemplate.load(out)
    assert [s.name for s in sct.states] == ["approach", "lift"]
    inside = _inside_fractions(capsys.readouterr().out)
    # three demos here; the >= 95 % acceptance on five is in test_sct.py
    assert set(inside) == {"approach", "lift"} and min(inside.values()) >= 85.0


@pytest.mark.slow
def test_learn_regularisers_set_sigma_at_the_grasp(demo_file, tmp_path, capsys):
    """--cov-floor and --reg-covar reach the reference covariance: at the grasp, where the demos
    agree to a fraction of a millimetre, the defaults let the sd fall below 0.5 mm, and 1e-6
    (scikit-learn's own reg_covar) holds every sd at 1 mm or more; mid-path, where the demos
    differ by centimetres, Σn hardly moves."""
    sds = {}
    for f in ("1e-6", None):
        out = tmp_path / f"{f}.json"
        flags = [] if f is None else ["--cov-floor", f, "--reg-covar", f]
        assert cli.main(["learn", str(demo_file), "--out", str(out), *flags]) == 0
        sigma = SharedControlTemplate.load(out).states[0].sigma
        sds[f] = np.sqrt(np.diagonal(sigma, axis1=1, axis2=2))
    assert np.all(sds["1e-6"][-1] >= 1e-3)  # (1 mm)² floor
    assert sds[None][-1].min() < 0.5e-3
    mid = len(sds["1e-6"]) // 2
    np.testing.assert_allclose(sds[None][mid].sum(), sds["1e-6"][mid].sum(), rtol=0.5)


@pytest.mark.slow
def test_learn_follows_the_files_state_order(demo_file, tmp_path, capsys):
    assert cli.main(["learn", str(demo_file), "--out", str(tmp_path / "n.json")]) == 0
    normal = _inside_fractions(capsys.readouterr().out)
    demos = DemoSet.load(demo_file)
    for d in demos.demos:  # relabel: phase 0 is now "lift", 1 is "approach"
        d.phase = 1 - d.phase
    demos.state_names = ("lift", "approach")
    # phases must stay contiguous; reversing the labels keeps each a single run
    path = demos.save(tmp_path / "swapped.npz")
    assert cli.main(["learn", str(path), "--out", str(tmp_path / "s.json")]) == 0
    assert _inside_fractions(capsys.readouterr().out) == normal


def test_output_path_errors_are_one_line(demo_file, tmp_path, capsys):
    folder = tmp_path / "a_folder"
    folder.mkdir()
    assert cli.main(["learn", str(demo_file), "--out", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a_folder" in err[0]
    assert list(folder.iterdir()) == []


def test_states_playback_is_exact(demo_file):
    demo = DemoSet.load(demo_file).demos[1]
    sim = load_scenario("cup-edge")
    assert playback_states(sim, demo).max_deviation == 0.0


@pytest.mark.slow
def test_targets_playback_of_a_fresh_recording_is_bit_exact(demo_file, tmp_path, capsys):
    """Same targets, same physics: deterministic MuJoCo and IK give the same states."""
    demo = DemoSet.load(demo_file).demos[0]
    report = playback_targets(load_scenario("cup-edge"), demo)
    assert report.max_deviation == 0.0
    assert report.lift_replayed == pytest.approx(report.lift_recorded, abs=1e-12)
    out = tmp_path / "r.json"
    plot = tmp_path / "r.png"
    assert cli.main(["playback", str(demo_file), "--demo", "0", "--json", str(out),
                     "--plot", str(plot)]) == 0
    assert "bit-exact" in capsys.readouterr().out
    assert json.loads(out.read_text())["mode"] == "targets"
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_targets_playback_drifts_by_a_perturbation_of_the_targets(demo_file):
    """Targets raised 5 mm from sample 100 on: the replayed TCP follows them, the recorded one
    did not, so the drift settles near 5 mm (an independent expectation, not 0)."""
    demo = copy.deepcopy(DemoSet.load(demo_file).demos[1])
    demo.target_pos[100:, 2] += 0.005
    report = playback_targets(load_scenario("cup-edge"), demo)
    assert report.deviation[:100].max() == 0.0  # untouched targets: no drift yet
    settled = report.deviation[150:300]  # before the grasp, in free space
    assert 0.004 < np.median(settled) < 0.006
    assert report.max_deviation > 0.004


def test_targets_playback_with_another_timestep_drifts_a_little(demo_file, capsys):
    demo = DemoSet.load(demo_file).demos[2]
    report = playback_targets(load_scenario("cup-edge", timestep=0.001), demo)
    assert 0.0 < report.max_deviation < 1e-3  # sub-millimetre: the recording is robust
    assert report.lift_replayed > 0.10  # and the cup is still lifted
    assert cli.main(["playback", str(demo_file), "--demo", "2", "--timestep", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "physics timestep 0.001 s" in out and "bit-exact" not in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--timestep", "0.003"], "--timestep 0.003 must divide the 0.01 s control period"),
        (["--mode", "states", "--timestep", "0.001"], "--timestep applies to --mode targets"),
    ],
)
def test_playback_timestep_errors_are_one_line(demo_file, capsys, extra, message):
    assert cli.main(["playback", str(demo_file), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["record", "--n", "3", "--out", "x.npz"], "pass --scripted"),
        (["record", "--scripted", "--scenario", "moon", "--out", "x.npz"], "cup-edge"),
        (["learn", "missing.npz", "--out", "x.json"], "no such demonstration file"),
        (["playback", "missing.npz"], "no such demonstration file"),
    ],
)
def test_bad_arguments_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not list(tmp_path.iterdir())  # nothing half-written


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["record", "--scripted", "--n", "1", "--out", "x.npz"],
         "argument --n: expected an integer in [2, 200], got 1"),
        (["record", "--scripted", "--seed", "-1", "--out", "x.npz"],
         "argument --seed: expected an integer >= 0, got -1"),
        (["trials", "--seed", "-3", "--n", "1"], "argument --seed: expected an integer >= 0"),
        (["render", "--seed", "-3", "--out", "x.png"], "argument --seed: expected an integer >= 0"),
        (["adapt", "--scenario", "cup-edge", "--sct", "x.json", "--out", "y.json",
          "--max-time", "0"], "argument --max-time: expected a number in (0, 3600], got 0"),
    ],
)
def test_flags_out_of_range_are_named(argv, message, flag_error, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert message in flag_error(cli.main, argv)
    assert not list(tmp_path.iterdir())


def test_playback_demo_index_checked(demo_file, capsys):
    assert cli.main(["playback", str(demo_file), "--demo", "7"]) == 2
    assert "--demo must be in [0, 2]" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--n-std", "1e300", "argument --n-std: expected a number in (0, 1000], got 1e300"),
        ("--n-std", "nan", "argument --n-std: expected a number in (0, 1000], got nan"),
        ("--n-points", "1", "argument --n-points: expected an integer in [2, 1000], got 1"),
        ("--components", "0", "argument --components: expected an integer in [1, 1000]"),
        ("--v-max", "inf", "argument --v-max"),
        ("--reg-covar", "0", "argument --reg-covar: expected a number in (0, 1], got 0"),
        ("--cov-floor", "nan", "argument --cov-floor: expected a number in [0, 1], got nan"),
    ],
)
def test_learn_flags_are_named_in_their_errors(flag, value, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        cli.main(["learn", "x.npz", "--out", str(tmp_path / "x.json"), flag, value])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and "Traceback" not in "".join(err)


def test_learn_components_beyond_the_samples_names_the_flags(demo_file, tmp_path, capsys):
    argv = ["learn", str(demo_file), "--out", str(tmp_path / "x.json"), "--components", "301"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--components 301 exceeds the 300 aligned samples" in err[0]
    assert "--n-points 100" in err[0] and "n_components" not in err[0]


def test_write_errors_name_the_users_path_not_the_temporary_file(demo_file, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    out = blocker / "sct.json"  # its folder is a file: mkdir fails
    assert cli.main(["learn", str(demo_file), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{out}: cannot write" in err[0] and ".tmp" not in err[0]
    folder = tmp_path / "a_folder"
    folder.mkdir()
    assert cli.main(["learn", str(demo_file), "--out", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"sct-sim learn: error: --out {folder}: is a directory"


def test_a_directory_given_as_demos_is_said_to_be_one(tmp_path, capsys):
    assert cli.main(["learn", str(tmp_path), "--out", str(tmp_path / "x.json")]) == 2
    assert "is a directory" in capsys.readouterr().err


@pytest.mark.slow
def test_learn_picks_the_frames_the_demonstrations_have(demo_file, tmp_path, capsys):
    from sct_sim.resources import SHIPPED_DEMOS

    one = tmp_path / "one.json"
    assert cli.main(["learn", str(demo_file), "--out", str(one)]) == 0
    assert "recorded at one placement: learned in the object frame only" in \
        capsys.readouterr().out
    assert not SharedControlTemplate.load(one).states[0].frames
    assert cli.main(["learn", str(demo_file), "--out", str(tmp_path / "x.json"),
                     "--frames", "start,object"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a start frame has nothing to learn" in err[0]
    many = tmp_path / "many.json"
    assert cli.main(["learn", str(SHIPPED_DEMOS), "--out", str(many)]) == 0
    assert [f.kind for f in SharedControlTemplate.load(many).states[0].frames] == [
        "object", "start"]


@pytest.mark.slow
def test_shipped_files_are_found_by_name_from_any_folder(tmp_path, monkeypatch, capsys):
    import json

    monkeypatch.chdir(tmp_path)  # outside the checkout: no assets/ here
    out = tmp_path / "t.json"
    assert cli.main(["trials", "--sct", "pick_cup_object", "--n", "1", "--time-limit", "2",
                     "--out", str(out)]) == 0
    assert json.loads(out.read_text())["config"]["sct"] == "assets/sct/pick_cup_object.json"
    assert cli.main(["trials", "--sct", "assets/sct/pick_thermos.json", "--scenario",
                     "thermos", "--n", "1", "--time-limit", "2"]) == 0
    capsys.readouterr()
    assert cli.main(["trials", "--sct", "pick_cupp", "--n", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert ("no such SCT file (did you mean 'pick_cup'?) (shipped SCTs, by name: drink_cup, "
            "pick_cup,") in err[0]
    sct = tmp_path / "pick_cup.json"
    assert cli.main(["learn", "pick_cup", "--out", str(sct)]) == 0  # the shipped demos
    assert not SharedControlTemplate.load(sct).states[0].frames  # (the cup-edge ones)
    # A file of one's own wins over a shipped name.
    assert cli.main(["trials", "--sct", "pick_cup.json", "--n", "1", "--time-limit", "2",
                     "--out", str(out)]) == 0
    assert json.loads(out.read_text())["config"]["sct"] == "pick_cup.json"
