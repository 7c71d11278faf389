"""docs/results.md's sweep section: the published sweep's success maps and totals."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from results_doc.common import Docs, ci, code, frac, table


def sweep_command(cfg: dict[str, Any]) -> str:
    xs, ys = cfg["xs"], cfg["ys"]
    steps = [b - a for a, b in zip(xs, xs[1:], strict=False)]
    steps += [b - a for a, b in zip(ys, ys[1:], strict=False)]
    step = max(steps) if steps else 0.1
    parts = ["sct-sim sweep"] + [f"--sct {p}" for p in cfg["scts"]]
    if not cfg["baseline"]:
        parts.append("--no-sct-baseline")
    parts += [f"--user {u}" for u in cfg["users"]]
    parts += [f"--x {xs[0]:g} {xs[-1]:g}", f"--y {ys[0]:g} {ys[-1]:g}", f"--step {step:.3g}",
              f"--n {cfg['n']}", f"--seed {cfg['seed']}"]
    if cfg["scenario"] != "cup-edge":
        parts.append(f"--scenario {cfg['scenario']}")
    if cfg["time_limit"] != 30.0:
        parts.append(f"--time-limit {cfg['time_limit']:g}")
    parts += ["--workers 2", "--out out/maps"]
    lines, line = [], ""
    for p in parts:
        if len(line) + len(p) > 88:
            lines.append(line.rstrip() + " \\")
            line = "  "
        line += p + " "
    lines.append(line.rstrip())
    return "\n".join(lines)


def sweep_section(docs: Docs) -> str:
    summary = docs.load("sweep/summary.json")
    cfg = summary["config"]
    arms: list[str | None] = ([None] if cfg["baseline"] else []) + list(cfg["scts"])
    label = {None: "no SCT"}
    for p in cfg["scts"]:
        xy = cfg["training_xy"].get(p)
        where = f" (trained at {xy[0]:.2f}, {xy[1]:.2f})" if xy else ""
        label[p] = f"`{p}`{where}"
    totals = {(t["sct"], t["user"]): t for t in summary["totals"]}
    by_cell = {(c["sct"], c["user"], c["x"], c["y"]): c for c in summary["cells"]}
    n_places = len({(c["x"], c["y"]) for c in summary["cells"]})
    n_trials = sum(t["n"] for t in summary["totals"])

    out = ["## 5. Success maps: the cup SCTs against no SCT", ""]
    out.append(
        f"`sct-sim sweep` on `{cfg['scenario']}`: {n_places} object placements × "
        f"{len(cfg['users'])} pilots × {len(arms)} ({', '.join(label[a] for a in arms)}) × "
        f"{cfg['n']} trials = {n_trials} trials, every cell with the same seeds. Written with"
    )
    out += ["", code(sweep_command(cfg)), "",
            "and copied to `docs/sweep/` (`summary.json` and the baseline and difference "
            "maps).", ""]
    rows = []
    for arm in arms:
        for user in cfg["users"]:
            t = totals.get((arm, user))
            if t is None:
                continue
            better = worse = "–"
            if arm is not None:
                b = w = 0
                for (s, u, x, y), c in by_cell.items():
                    base = by_cell.get((None, u, x, y))
                    if s == arm and u == user and base is not None:
                        b += c["ci95"][0] > base["ci95"][1]
                        w += c["ci95"][1] < base["ci95"][0]
                better, worse = str(b), str(w)
            rows.append([label[arm], user, str(t["cells"]), frac(t),
                         ci(t["ci95"]), better, worse])
    out += ["Pooled over the placements (*better* / *worse*: cells where the SCT's interval lies "
            "wholly above / below the baseline's):", "",
            table(["SCT", "pilot", "cells", "successes", "CI 95 %", "better", "worse"], rows), ""]

    out += ["Per placement, successes of the "
            f"{cfg['n']} trials and the failures of the others "
            "(`table`: finger_table_contact, `knocked`: knocked_over):", ""]
    short = {"finger_table_contact": "table", "knocked_over": "knocked", "dropped": "dropped",
             "timeout": "timeout", "sim_unstable": "unstable"}
    places = sorted({(c["x"], c["y"]) for c in summary["cells"]})
    for user in cfg["users"]:
        rows = []
        for x, y in places:
            row = [f"({x:.2f}, {y:.2f})"]
            for arm in arms:
                c = by_cell.get((arm, user, x, y))
                if c is None:
                    row.append("–")
                    continue
                fails = ", ".join(f"{short.get(k, k)} {v}" for k, v in c["failures"].items() if v)
                row.append(frac(c) + (f" ({fails})" if fails else ""))
            rows.append(row)
        out += [f"Pilot `{user}`:", "",
                table(["placement (x, y)"] + [label[a] for a in arms], rows), ""]
    if summary["skipped"]:
        out += [f"Skipped placements: {len(summary['skipped'])} (listed in "
                "`docs/sweep/summary.json`).", ""]

    stem = {p: Path(p).stem for p in cfg["scts"]}
    maps = []
    for user in cfg["users"]:
        row = [f"`{user}`"]
        base = f"sweep/baseline_{user}.png"
        row.append(f"![baseline {user}]({base})" if docs.exists(base) else "–")
        for p in cfg["scts"]:
            diff = f"sweep/{stem[p]}_{user}_diff.png"
            row.append(f"![{stem[p]} − no SCT, {user}]({diff})" if docs.exists(diff) else "–")
        maps.append(row)
    out += ["The maps (table seen from above, chair below the bottom edge; the difference maps "
            "are SCT − no SCT, blue where the SCT helps, red where it hurts):", "",
            table(["pilot", "no SCT"] + [f"`{stem[p]}` − no SCT" for p in cfg["scts"]], maps), ""]
    return "\n".join(out)
