"""The command line turns sct_sim errors into one line and an exit code."""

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
