"""docs/results.md §1 and §2: the pick trials with the shipped SCT against no SCT, and with the
SCTs the simulated corrector adapted."""

from __future__ import annotations

from typing import Any

from results_doc.common import SCENARIOS, USERS, Docs, ci, code, failures, frac, num, table


def trials_name(scenario: str, user: str, kind: str) -> str:
    return f"trials_{scenario}_{user}_{kind}.json"


def trials_command(cfg: dict[str, Any], name: str, docs: Docs) -> str:
    sct = "--no-sct" if cfg["sct"] == "none" else f"--sct {cfg['sct']}"
    cmd = (f"sct-sim trials --scenario {cfg['scenario']} --user {cfg['user']} {sct} "
           f"--n {cfg['n']} --seed {cfg['seed']} --workers 2 --out docs/{name}")
    if cfg.get("time_limit_s", 30.0) != 30.0:
        cmd += f" --time-limit {cfg['time_limit_s']:g}"
    if cfg.get("object_xy"):
        cmd += " --object-pos {:g} {:g}".format(*cfg["object_xy"])
    png = name[: -len(".json")] + ".png"
    if docs.exists(png):
        cmd += f" --plot docs/{png}"
    return cmd


def trials_section(docs: Docs) -> str:
    rows, cmds = [], []
    for scenario in SCENARIOS:
        for user in USERS:
            cells = []
            for kind in ("sct", "nosct"):
                name = trials_name(scenario, user, kind)
                res = docs.load(name)
                cmds.append(trials_command(res["config"], name, docs))
                cells.append(res)
            sct, base = (r["summary"] for r in cells)
            rows.append([
                scenario, user, frac(sct), ci(sct["ci95"]),
                num(sct["median_time_s"]), failures(sct),
                frac(base), ci(base["ci95"]),
                num(base["median_time_s"]), failures(base),
            ])
    out = ["## 1. Pick trials: the shipped SCT against no SCT", ""]
    out.append(
        "The shipped SCT (`assets/sct/pick_cup.json`: the approach learned in start and object "
        "frames from demonstrations at six placements, design §3.12) on each scenario, and the "
        "same simulated pilots driving the TCP directly (`--no-sct`). Median s is the median "
        "time of the successful trials."
    )
    out += ["", table(
        ["scenario", "pilot", "shipped SCT", "CI 95 %", "median s", "failures",
         "no SCT", "CI 95 %", "median s", "failures"], rows), ""]
    out += ["Each cell's file is written by one command, e.g. the first row's:", "",
            code("\n".join(cmds[:2])), "",
            "and likewise for every scenario and pilot (the files are "
            "`docs/trials_<scenario>_<pilot>_{sct,nosct}.json`).", ""]
    plots = [trials_name(s, u, k)[: -len(".json")] + ".png"
             for s in SCENARIOS for u in USERS for k in ("sct", "nosct")]
    plots = [p for p in plots if docs.exists(p)]
    if plots:
        out.append("Plots (`--plot`): " + ", ".join(f"[{p[len('trials_'):-4]}]({p})"
                                                    for p in plots) + ".")
        out.append("")
    return "\n".join(out)


def adapted_section(docs: Docs) -> str:
    rows, cmds = [], []
    for scenario in SCENARIOS:
        for user in USERS:
            name = trials_name(scenario, user, "adapted")
            if not docs.exists(name):
                continue
            res = docs.load(name)
            unadapted = trials_name(scenario, user, "object")
            if docs.exists(unadapted):
                cmds.append(trials_command(docs.load(unadapted)["config"], unadapted, docs))
            before = docs.load(unadapted if docs.exists(unadapted)
                               else trials_name(scenario, user, "sct"))["summary"]
            shipped = docs.load(trials_name(scenario, user, "sct"))["summary"]
            base = docs.load(trials_name(scenario, user, "nosct"))["summary"]
            s = res["summary"]
            cmds.append(trials_command(res["config"], name, docs))
            rows.append([
                scenario, user, f"`{res['config']['sct']}`",
                frac(before), frac(s),
                ci(s["ci95"]), num(s["median_time_s"]), failures(s),
                frac(shipped), frac(base),
            ])
    out = ["## 2. Pick trials with the adapted SCTs (the paper's §V-B)", ""]
    out.append(
        "The SCTs shipped in `assets/sct/` that the simulated expert corrector adapted to "
        "`cup-center` and `thermos` (section 4 below) from the paper's object-only SCT "
        "(`assets/sct/pick_cup_object.json`); beside them that SCT unadapted, the shipped "
        "start-and-object SCT and no SCT (section 1)."
    )
    out += ["", table(
        ["scenario", "pilot", "adapted SCT", "object-only, unadapted", "adapted", "CI 95 %",
         "median s", "failures", "shipped SCT", "no SCT"], rows), ""]
    out += ["The first row's files:", "", code("\n".join(cmds[:2])), "",
            "and likewise (`docs/trials_<scenario>_<pilot>_{adapted,object}.json`).", ""]
    return "\n".join(out)
