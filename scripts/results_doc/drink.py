"""docs/results.md's drinking section, and the rows of it the README quotes."""

from __future__ import annotations

import statistics

from results_doc.common import USERS, Docs, ci, code, failures, frac, num, table
from results_doc.trials import trials_command, trials_name


def drink_section(docs: Docs) -> str:
    """Drinking trials: the shipped drink SCT against mode switching, and with the head 5 cm
    forward (docs/trials_drink*_<pilot>_{sct,nosct}.json)."""
    rows, cmds = [], []
    for user in USERS:
        sct_name, base_name = (trials_name("drink", user, k) for k in ("sct", "nosct"))
        fwd_name = trials_name("drink-head-forward", user, "sct")
        sct, base, fwd = (docs.load(n) for n in (sct_name, base_name, fwd_name))
        for name, res in ((sct_name, sct), (base_name, base), (fwd_name, fwd)):
            cmds.append(trials_command(res["config"], name, docs))
        switches = [t["mode_switches"] for t in base["trials"] if t["success"]]
        s, b, f = sct["summary"], base["summary"], fwd["summary"]
        rows.append([
            user, frac(s), ci(s["ci95"]), num(s["median_time_s"]), failures(s),
            frac(b), ci(b["ci95"]), num(b["median_time_s"]),
            num(statistics.median(switches), 0) if switches else "–", failures(b),
            frac(f), ci(f["ci95"]),
        ])
    out = ["## 7. Drinking trials: the drink SCT against mode switching", ""]
    out.append(
        "The shipped drink SCT (`assets/sct/drink_cup.json`: approach, lift, a carry learned "
        "between the lift's end and the mouth, the hand-coded tilt, return; design §4.4) and, "
        "without it, the usual assistive-arm interface with a mode button (design §5.4), on "
        "`drink` (the cup at the cup-edge place, the head jittered 1 cm), and the unadapted SCT "
        "with the person's head 5 cm forward (`drink-head-forward`). A success is a sip (rim "
        "within 3 cm of the mouth, tipped ≥ 30° for 1 s) and the cup brought back (design §6.6). "
        "Median s over the successes; switches: the baseline's median mode switches."
    )
    out += ["", table(
        ["pilot", "drink SCT", "CI 95 %", "median s", "failures", "mode switching",
         "CI 95 %", "median s", "switches", "failures", "head 5 cm fwd", "CI 95 %"], rows), ""]
    out += ["The first row's files:", "", code("\n".join(cmds[:3])), "",
            "and likewise for the other pilots.", ""]
    return "\n".join(out)


def readme_drink_rows(docs: Docs) -> list[str]:
    """The README's drinking table rows (tests/test_results_doc.py keeps them the data's)."""
    rows = []
    for user in USERS:
        s, b = (docs.load(trials_name("drink", user, k)) for k in ("sct", "nosct"))
        switches = [t["mode_switches"] for t in b["trials"] if t["success"]]
        rows.append(
            f"| `{user}` | {frac(s['summary'])} | {num(s['summary']['median_time_s'], 1)} | "
            f"{frac(b['summary'])} | {num(b['summary']['median_time_s'], 1)} | "
            f"{num(statistics.median(switches), 0) if switches else '–'} |"
        )
    return rows
