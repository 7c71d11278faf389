"""The ``sct-sim`` command.

Each subcommand lives in its own module that defines ``add_arguments(parser)`` and
``run(args) -> int``; it is listed in :data:`COMMANDS` (or :data:`BENCHMARKS` for
``sct-sim bench NAME``) once the feature behind it exists. Modules are imported only when
their command is parsed, so ``sct-sim --help`` stays fast and a broken optional feature cannot
stop the others.

Errors derived from :class:`sct_sim.errors.SctSimError` are printed as one line, prefixed by
the command (``sct-sim trials: error: ...``, as argparse's own), and give exit code 2; nothing
the user typed should end in a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from sct_sim.errors import SctSimError, did_you_mean

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {}
COMMANDS["render"] = ("sct_sim.commands.render", "render a scenario headless to a PNG file")
COMMANDS["record"] = ("sct_sim.commands.record", "record scripted demonstrations to a file")
COMMANDS["learn"] = ("sct_sim.commands.learn", "learn an SCT file from demonstrations")
COMMANDS["playback"] = ("sct_sim.commands.playback", "replay recorded demonstrations headless")
COMMANDS["export"] = (
    "sct_sim.commands.export",
    "demonstrations or recorded trials as a robomimic HDF5 dataset",
)
COMMANDS["adapt"] = ("sct_sim.commands.adapt", "adapt an SCT to a scene with a simulated corrector")
COMMANDS["trials"] = ("sct_sim.commands.trials", "headless pick trials with simulated users")
COMMANDS["sweep"] = (
    "sct_sim.commands.sweep",
    "success maps: trials over placements x users x SCTs",
)
COMMANDS["devices"] = (
    "sct_sim.commands.devices",
    "list the input devices attached (SpaceMice, gamepads)",
)
COMMANDS["teleop"] = ("sct_sim.ui.cli", "browser teleop page: joystick, SCT, correction mode")

# name -> (module, one-line help), run as ``sct-sim bench NAME``
BENCHMARKS: dict[str, tuple[str, str]] = {}
BENCHMARKS["gc"] = ("sct_sim.benchmarks.gc", "generalized cylinder: projection and rebuild times")
BENCHMARKS["kmp"] = ("sct_sim.benchmarks.kmp", "KMP null-space actions vs via-point refits")
BENCHMARKS["sim"] = ("sct_sim.benchmarks.sim", "real-time factor: physics vs physics + mink IK")
BENCHMARKS["trials"] = ("sct_sim.benchmarks.trials", "pick trials/min; trial RTF over bare physics")
BENCHMARKS["datasets"] = (
    "sct_sim.benchmarks.datasets",
    "robomimic export and trial videos against their targets",
)
BENCHMARKS["sweep"] = (
    "sct_sim.benchmarks.sweep",
    "sweep trials/min: process pool vs Ray, 1-2 workers",
)
BENCHMARKS["startup"] = ("sct_sim.benchmarks.startup", "CLI start: trials --help vs its imports")
BENCHMARKS["all"] = ("sct_sim.benchmarks.all", "every benchmark, every ratio in one JSON file")


BENCH_HELP = "run a benchmark script and print its table"


class _OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line (``sct-sim trials: error: ...``), no usage block:
    ``--help`` shows the usage."""

    def error(self, message: str) -> NoReturn:
        line = message.splitlines()[0]
        choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)$", line)
        if choice:  # argparse lists the choices; say which one was probably meant
            line += did_you_mean(choice[1], re.findall(r"'([^']*)'", choice[2]))
        self.exit(2, f"{self.prog}: error: {line} (see --help)\n")


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` ends each flag's text with its default, unless it has none to show (None,
    an off switch) or the text already says it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        nothing = action.default in (None, False, argparse.SUPPRESS) or (
            isinstance(action.default, list | tuple) and not action.default)  # append: []
        if nothing or "default" in text:
            return text
        return super()._get_help_string(action)


def _add_module_command(subparsers, name: str, module: str, help_text: str) -> None:
    parser = subparsers.add_parser(
        name, help=help_text, description=help_text,
        formatter_class=_DefaultsFormatter,
    )
    mod = importlib.import_module(module)
    mod.add_arguments(parser)
    parser.set_defaults(_run=mod.run, _parser=parser)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """Build the parser; only the module of the chosen command is imported."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _OneLineParser(
        prog="sct-sim",
        description="Learn, adapt and use Shared Control Templates in a MuJoCo simulation.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in COMMANDS.items():
        if name == chosen:
            _add_module_command(subparsers, name, module, help_text)
        else:
            subparsers.add_parser(name, help=help_text)
    if BENCHMARKS:
        bench = subparsers.add_parser(
            "bench", help=BENCH_HELP,
            description=f"{BENCH_HELP[0].upper()}{BENCH_HELP[1:]}: sct-sim bench NAME [flags]; "
                        "sct-sim bench NAME --help shows a benchmark's flags. The tables and "
                        "the commands that made them are in docs/results.md.",
        )
        bench_sub = bench.add_subparsers(dest="benchmark", metavar="BENCHMARK", required=True)
        rest = argv[argv.index("bench") + 1 :] if chosen == "bench" else []
        chosen_bench = next((a for a in rest if not a.startswith("-")), None)
        for name, (module, help_text) in BENCHMARKS.items():
            if name == chosen_bench:
                _add_module_command(bench_sub, name, module, help_text)
            else:
                bench_sub.add_parser(name, help=help_text)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sct-sim`` console script."""
    parser = build_parser(argv)
    args, extra = parser.parse_known_args(argv)
    run = getattr(args, "_run", None)
    if run is None:
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        parser.print_help()
        return 0 if args.command is None else 2
    command: argparse.ArgumentParser = args._parser
    if extra:  # said by the command, like its other errors
        command.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return int(run(args) or 0)
    except SctSimError as exc:
        print(f"{command.prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output path that is a folder or is not writable
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{command.prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command.prog}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
