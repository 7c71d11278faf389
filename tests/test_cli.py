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
    assert err == ["sct-sim: error: demo.npz: missing array 'tcp_pos'"]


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
