"""What every section of docs/results.md uses: the measurement files (:class:`Docs`), the
scenarios and pilots the trials cover, and the Markdown it is written in."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from typing import Any

SCENARIOS = ("cup-edge", "cup-center", "thermos")
USERS = ("expert", "novice", "low-bandwidth")


class Docs:
    """The measurement files, each read once; ``used`` records which ones the output shows."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.used: set[str] = set()

    def load(self, name: str) -> Any:
        self.used.add(name)
        return json.loads((self.root / name).read_text())

    def exists(self, name: str) -> bool:
        return (self.root / name).is_file()


def wrap(text: str, width: int = 100) -> str:
    """Prose lines wrapped at ``width`` columns; code blocks, tables, headings, images and
    comments are left as they are."""
    out, fenced = [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fenced = not fenced
        keep = fenced or line.startswith(("|", "#", "![", "<!--", " ", "```"))
        if keep or len(line) <= width:
            out.append(line)
        else:
            out += textwrap.wrap(line, width=width, break_long_words=False,
                                 break_on_hyphens=False)
    return "\n".join(out)


def table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def num(x: float | None, digits: int = 2) -> str:
    if x is None:
        return "–"
    return f"{x:.{digits}f}"


def sig(x: float, digits: int = 3) -> str:
    """``x`` with ``digits`` significant digits, without an exponent for ordinary sizes."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    places = max(0, digits - 1 - math.floor(math.log10(abs(x))))
    return f"{x:.{places}f}"


def ci(pair: list[float]) -> str:
    return f"{pair[0]:.2f}–{pair[1]:.2f}"


def failures(summary: dict[str, Any]) -> str:
    got = [f"{k} {v}" for k, v in summary["failures"].items() if v]
    return ", ".join(got) if got else "–"


def code(cmd: str) -> str:
    return f"```bash\n{cmd}\n```"


def frac(summary: dict[str, Any]) -> str:
    """``successes/n`` of a trials summary."""
    return f"{summary['successes']}/{summary['n']}"


def machine(m: dict[str, str] | None) -> str:
    if not m:
        return ""
    return "Machine: " + ", ".join(f"{k} {v}" for k, v in m.items()) + "."
