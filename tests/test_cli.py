"""The command line turns sct_sim errors into one line and an exit code."""

import argparse
import sys
import types

import pytest

from sct_sim import cli
from sct_sim.errors import FileFormatError


@pytest.fixture
def fake_command(monkeypatch):
    mod = types.ModuleType("fake_cmd")

    def add_arguments(parser):
        parser.add_argument("--fail", action="store_true")

    def run(args):
        if args.fail:
            raise FileFormatError("demo.npz: missing array 'tcp_pos'")
        print("ran")
        return 0

    mod.add_arguments, mod.run = add_arguments, run
    monkeypatch.setitem(sys.modules, "fake_cmd", mod)
    monkeypatch.setitem(cli.COMMANDS, "fake", ("fake_cmd", "a fake command"))
    monkeypatch.setitem(cli.BENCHMARKS, "fakebench", ("fake_cmd", "a fake benchmark"))


def test_command_runs(fake_command, capsys):
    assert cli.main(["fake"]) == 0
    assert capsys.readouterr().out.strip() == "ran"


def test_error_is_one_line_exit_2(fake_command, capsys):
    assert cli.main(["fake", "--fail"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sct-sim fake: error: demo.npz: missing array 'tcp_pos'"]


def test_bench_subcommand(fake_command, capsys):
    assert cli.main(["bench", "fakebench"]) == 0
    assert capsys.readouterr().out.strip() == "ran"


def test_no_command_prints_help(capsys):
    assert cli.main([]) == 0
    assert "usage: sct-sim" in capsys.readouterr().out


def _every_parser():
    from sct_sim.cli import BENCHMARKS, COMMANDS, build_parser

    for name in COMMANDS:
        parser = build_parser([name])
        yield name, parser._subparsers._group_actions[0].choices[name]
    for name in BENCHMARKS:
        parser = build_parser(["bench", name])
        bench = parser._subparsers._group_actions[0].choices["bench"]
        yield f"bench {name}", bench._subparsers._group_actions[0].choices[name]


def test_every_flag_and_argument_of_every_command_has_help_text():
    missing = [
        f"{name} {action.option_strings or action.dest}"
        for name, parser in _every_parser()
        for action in parser._actions
        if not isinstance(action, argparse._HelpAction) and not (action.help or "").strip()
    ]
    assert not missing, f"no help text: {missing}"


def test_help_shows_the_defaults():
    parsers = dict(_every_parser())
    text = parsers["trials"].format_help()
    assert "(default: 50)" in text and "(default: None)" not in text


@pytest.mark.parametrize("argv", [
    ["trials", "--n", "x"],
    ["trials", "--time-limit", "1e308"],
    ["sweep", "--user", "expert", "--x", "0.6", "0.7", "--y", "-0.6", "-0.6", "--step", "0.1",
     "--n", "1", "--out", "o", "--time-limit", "1e308"],
    ["adapt", "--max-time", "1e308", "--out", "x.json"],
    ["playback", "a.npz", "--timestep", "1e-12"],
    ["record", "--scripted", "--n", "100000000", "--out", "a.npz"],
    ["record", "--scripted", "--placements", "0.6", "--out", "a.npz"],
    ["nosuch"],
    ["bench", "nosuch"],
])
def test_argument_errors_are_one_line_and_bound_every_duration(argv, capsys):
    # Durations and counts have upper bounds (nothing runs forever), and argparse's own errors
    # are one line like every other (no usage block).
    with pytest.raises(SystemExit) as exit_:
        cli.main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ": error: " in err[0], err


@pytest.mark.parametrize(("argv", "prefix"), [
    (["trials", "--scenario", "nope", "--n", "1"], "sct-sim trials"),
    (["sweep", "--user", "expert", "--user", "expert", "--x", "0.6", "0.7", "--y", "-0.6",
      "-0.5", "--step", "0.05", "--n", "1", "--out", "{tmp}/s"], "sct-sim sweep"),
    (["adapt", "--scenario", "thermos", "--sct", "pick_cup", "--out", "{tmp}/a.json", "--user",
      "robot"], "sct-sim adapt"),
    (["learn", "{tmp}/none.npz", "--out", "{tmp}/a.json"], "sct-sim learn"),
    (["record", "--n", "2", "--out", "{tmp}/d.npz"], "sct-sim record"),
    (["render", "--camera", "nope", "--out", "{tmp}/r.png"], "sct-sim render"),
    (["playback", "{tmp}/none.npz"], "sct-sim playback"),
    (["teleop", "--scenario", "nope", "--port", "0"], "sct-sim teleop"),
    (["trials", "--n", "1", "--bogus"], "sct-sim trials"),
    (["bench", "gc", "--bogus"], "sct-sim bench gc"),
])
def test_every_error_is_prefixed_by_its_command(argv, prefix, tmp_path, capsys):
    """One prefix for every error of a command, argparse's and the command's own alike."""
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's errors exit from inside parse_args
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prefix}: error: "), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("argv", "meant"), [
    (["trials", "--scenario", "cup_edge", "--n", "1"], "cup-edge"),
    (["trials", "--scenario", "thermo", "--n", "1"], "thermos"),
    (["trials", "--user", "expret", "--n", "1"], "expert"),
    (["trials", "--sct", "pick_cupp", "--n", "1"], "pick_cup"),
    (["trials", "--sct", "pick_thermo", "--n", "1"], "pick_thermos"),
    (["adapt", "--scenario", "thermos", "--sct", "pick_cup", "--out", "{tmp}/a.json", "--user",
      "novise"], "novice"),
    (["learn", "pick_cup_placement", "--out", "{tmp}/a.json"], "pick_cup_placements"),
    (["trails", "--n", "1"], "trials"),
    (["render", "--at", "hom", "--out", "{tmp}/r.png"], "home"),
])
def test_a_mistyped_name_gets_a_did_you_mean(argv, meant, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"(did you mean {meant!r}?)" in err[0], err


def test_no_did_you_mean_for_a_name_like_none():
    from sct_sim.errors import did_you_mean

    assert did_you_mean("zzzz", ["cup-edge", "thermos"]) == ""
    assert did_you_mean("Thermos", ["cup-edge", "thermos"]) == " (did you mean 'thermos'?)"


def test_record_without_scripted_says_where_else_demonstrations_come_from(tmp_path, capsys):
    assert cli.main(["record", "--n", "2", "--out", str(tmp_path / "d.npz")]) == 2
    err = capsys.readouterr().err
    assert "pass --scripted" in err and "Record demo on the teleop page" in err
    assert "sct-sim learn" in err and not (tmp_path / "d.npz").exists()


def test_help_shows_no_empty_default_and_every_command_is_described():
    for name, parser in _every_parser():
        text = parser.format_help()
        assert "(default: [])" not in text and "(default: ())" not in text, name
        assert parser.description, f"{name} has no description"
    bench = cli.build_parser(["bench"])._subparsers._group_actions[0].choices["bench"]
    assert "benchmark" in bench.format_help().split("positional arguments")[0].lower()
    assert "docs/results.md" in bench.description


def test_bench_all_keeps_every_ratio_and_says_them_on_one_line():
    """The headline ratios are read from each benchmark's own result (shapes as they write
    them); a benchmark that did not run is left out of the line."""
    from sct_sim.benchmarks.all import ratios, summary_line

    results = {
        "sim": {"ratio": 0.4},
        "trials": {"modes": {"sct": {"ratio": 0.3}, "no-sct": {"ratio": 0.35}}},
        "gc": {"one_point_over_mj_step": {"project_inside": 0.2, "project_outside": 0.45}},
        "kmp": {"rows": [{"N": 50, "P": 1, "replace_over_null": 9.0},
                         {"N": 100, "P": 1, "replace_over_null": 30.0},
                         {"N": 100, "P": 10, "replace_over_null": 99.0}]},
        "startup": {"ratio": 1.2},
        "datasets": {"video_over_trial": 1.4},
    }  # fmt: skip
    table = ratios(results)
    assert table == {
        "sim": 0.4, "trials_sct": 0.3, "trials_no_sct": 0.35, "project_inside": 0.2,
        "project_outside": 0.45, "kmp_replace_over_null": 30.0, "startup": 1.2,
        "video_over_trial": 1.4, "sweep_ray_overhead": None,
    }  # fmt: skip
    line = summary_line(table)
    assert line.startswith("bench all: sim 0.40, trials_sct 0.30,") and "sweep" not in line
    assert "\n" not in line
