"""Bad input a new user types (issue 31 item 5): about 90 command lines were tried across the
commands; each now ends in one line naming the problem, within seconds, before any work. These
are the ones that did not: an empty path ran trials with the default SCT or was reported as
the folder ".", an empty object name was written into the SCT, and a tiny grid step printed a
270-digit count."""

import pytest

from sct_sim.cli import main


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize(("argv", "message"), [
    (["trials", "--n", "1", "--sct", ""], "argument --sct: expected a file or a shipped name, "
                                         "got an empty path"),
    (["teleop", "--port", "0", "--sct", " "], "argument --sct: expected a file or a shipped"),
    (["learn", "", "--out", "{tmp}/a.json"], "argument demos: expected a file or a shipped"),
    (["learn", "pick_cup", "--out", "{tmp}/a.json", "--object", ""],
     "argument --object: expected a name of 1-64 letters"),
    (["learn", "pick_cup", "--out", "{tmp}/a.json", "--object", "a cup\n"],
     "argument --object: expected a name"),
])
def test_refused_by_the_flag(argv, message, tmp_path, flag_error):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert message in flag_error(main, argv)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["render", "--out", ""],
    ["learn", "pick_cup", "--out", ""],
    ["record", "--scripted", "--n", "2", "--out", " "],
    ["adapt", "--scenario", "thermos", "--sct", "pick_cup", "--out", "x.json", "--report", ""],
    ["trials", "--n", "1", "--csv", ""],
])
def test_an_empty_output_path_is_said_to_be_empty(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert ": the path is empty" in _one_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_tiny_grid_step_gives_a_readable_count(tmp_path, capsys):
    argv = ["sweep", "--user", "expert", "--x", "0.6", "0.7", "--y", "-0.6", "-0.5", "--step",
            "1e-300", "--n", "1", "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    err = _one_line(capsys)
    assert "grid 0.6..0.7 by 1e-300 has 1e+299 points per axis; at most 201" in err
    assert len(err) < 200 and not (tmp_path / "s").exists()
