"""What every ``sct-sim bench NAME`` does around its measurement: the ``--json`` flag, the output
checked before any work, the table printed, the file written atomically."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any


def add_json_flag(parser: argparse.ArgumentParser,
                  what: str = "write the measurements as JSON") -> None:
    parser.add_argument("--json", metavar="PATH", help=what)


def write_json(path: str | None, result: dict[str, Any]) -> None:
    """Write ``result`` to ``path`` (if given) and say so."""
    if path:
        from sct_sim.fileio import atomic_write_text

        atomic_write_text(path, json.dumps(result, indent=2) + "\n")
        print(f"wrote {path}")


def measure_and_report(args: argparse.Namespace, measure: Callable[[], dict[str, Any]],
                       format_table: Callable[[dict[str, Any]], str]) -> int:
    """Refuse a bad ``--json`` before measuring, then measure, print and write."""
    from sct_sim.fileio import JSON_REPORT, check_outputs

    check_outputs([("--json", args.json, JSON_REPORT)])
    result = measure()
    print(format_table(result))
    write_json(args.json, result)
    return 0
