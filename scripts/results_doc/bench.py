"""docs/results.md's benchmark section: the `sct-sim bench` scripts' JSON reports."""

from __future__ import annotations

from typing import Any

from results_doc.common import Docs, code, machine, num, sig, table


def bench_section(docs: Docs) -> str:
    out = ["## 6. Benchmarks", "",
           "Benchmarks print ratios measured in one run; the absolute times depend on the "
           "machine and its load at the time (see [notes.md](notes.md#benchmarks) for when and "
           "under what load each was taken).", ""]

    kmp = docs.load("bench_kmp.json")
    rows = [[str(r["N"]), str(r["P"]), sig(r["null_space_ms"]), sig(r["via_add_ms"]),
             sig(r["via_replace_ms"]), f"{r['replace_over_null']:.0f}×",
             f"{r['add_over_null']:.0f}×", f"{r['via_mismatch_m']:.0e}"] for r in kmp["rows"]]
    out += ["### 6.1 KMP: null-space update against via-point refits (paper Fig. 6)", "",
            "Time to update the modulated mean at all N inputs with P actions, and to refit "
            "with via-points to the same effect (added to the reference distribution, or "
            "replacing its nearest points); *mismatch* is the largest distance between the two "
            "results.", "",
            table(["N", "P", "null-space ms", "via-point add ms", "via-point replace ms",
                   "replace / null-space", "add / null-space", "mismatch m"], rows), "",
            f"A correction tick (N = 100, P = 20: the modulated mean) took "
            f"{kmp['correction_tick_ms_N100_P20']:.2f} ms. BLAS threads: "
            f"{kmp['blas_threads']}. {machine(kmp.get('machine'))}", "",
            code("sct-sim bench kmp --json docs/bench_kmp.json --png docs/bench_kmp.png"), "",
            "![Fig. 6: null-space update against via-point refits](bench_kmp.png)", ""]

    gc = docs.load("bench_gc.json")
    names = {"project_inside": "`project`, point inside",
             "project_outside": "`project`, point outside",
             "closest_inside": "`closest`, point inside",
             "closest_outside": "`closest`, point outside",
             "orientation": "`orientation` at a point"}
    rows = [[names.get(k, k), f"{v:.1f} µs", f"{100 * gc['one_point_tick_fraction'][k]:.1f} %"]
            for k, v in gc["one_point_us"].items()]
    b = gc["batch"]
    rows.append([f"batch `project`, {b['K']} points", f"{b['ms']:.1f} ms "
                 f"({b['points_per_s']:.2g} points/s)", ""])
    builds = {"from_distribution": "build from a distribution",
              "from_kmp": "build from a KMP (mean and covariance at N inputs)",
              "modulated_mean_only": "modulated mean only (eq 7)",
              "correction_rebuild": "rebuild after a correction (modulated mean + sections)"}
    rows += [[builds.get(k, k), f"{v:.2f} ms", f"{100 * gc['build_tick_fraction'][k]:.0f} %"]
             for k, v in gc["build_ms"].items()]
    out += ["### 6.2 Generalized cylinder", "",
            f"Medians of {gc['repeats']} repeats, N = {gc['N']}; the last column is the share "
            "of a 1 kHz control tick.", "",
            table(["query", "median", "share of a 1 kHz tick"], rows), "",
            machine(gc.get("machine")), "", code("sct-sim bench gc --json docs/bench_gc.json"), ""]

    sim = docs.load("bench_sim.json")
    out += ["### 6.3 Simulation", "",
            f"Real-time factor on `{sim['scenario']}` ({sim['rounds']} rounds of "
            f"{sim['ticks_per_round']} control ticks).", "",
            table(["", "value"], [
                [f"bare physics, {sim['physics_hz']:g} Hz", f"{sim['bare_rtf']:.1f}× real time"],
                [f"physics + mink IK at {sim['control_hz']:g} Hz",
                 f"{sim['controlled_rtf']:.1f}× real time"],
                ["controlled / bare", f"{sim['ratio']:.2f}"],
                ["one control tick", f"{sim['tick_ms']:.2f} ms"],
            ]), "", machine(sim.get("machine")), "",
            code("sct-sim bench sim --json docs/bench_sim.json"), ""]

    tb = docs.load("trials_bench.json")
    labels = {"sct": "with SCT", "no-sct": "without SCT"}
    rows = [[labels.get(k, k), f"{m['trials_per_min']:.1f}", f"{m['rtf']:.1f}",
             f"{m['ratio']:.2f}"] for k, m in tb["modes"].items()]
    out += ["### 6.4 Trials", "",
            f"`{tb['scenario']}`, `{tb['user']}` pilot, {tb['rounds']} rounds of "
            f"{tb['trials_per_round']} trials; bare physics ran at {tb['bare_rtf']:.1f}× real "
            "time in the same run (*RTF / bare* is what carries over between machines).", "",
            table(["", "trials / min / worker", "RTF", "RTF / bare"], rows), "",
            code("sct-sim bench trials --json docs/trials_bench.json"), ""]

    sw = docs.load("bench_sweep.json")
    rows = []
    for r in sw["rows"]:
        over = "–" if r["executor"] == "pool" else f"{100 * r['overhead_vs_pool']:+.1f} %"
        rows.append([r["executor"], str(r["workers"]), f"{r['trials_per_min']:.1f}",
                     f"{r['per_core']:.1f}", over, f"{r['startup_s']:.1f} s"])
    out += ["### 6.5 Sweeps: process pool against Ray", "",
            f"`{sw['scenario']}`, `{sw['user']}` pilot, shipped SCT, the same {sw['trials']} "
            f"trials per phase, phases in alternating order over {sw['rounds']} rounds "
            f"(medians); {sw['cpus']} CPUs, 1-minute load average {sw['load_before']:.1f} before "
            f"and {sw['load_after']:.1f} after. *Startup* is the executor's start plus one "
            "warm-up trial per worker; *overhead* is pool rate / this rate − 1 at the same "
            "worker count.", "",
            table(["executor", "workers", "trials / min", "per core", "overhead", "startup"],
                  rows), "",
            code(f"sct-sim bench sweep --trials {sw['trials']} --rounds {sw['rounds']} "
                 "--json docs/bench_sweep.json"), ""]
    if docs.exists("bench_datasets.json"):
        out += datasets_rows(docs.load("bench_datasets.json"))
    return "\n".join(out + bench_all_section(docs))


#: The ratios of `sct-sim bench all`: what each one is, and the bound the project aims at.
BENCH_ALL = {
    "sim": ("control tick: controlled / bare real-time factor (`bench sim`)", "≥ 0.35"),
    "trials_sct": ("a trial's RTF / bare, with the SCT (`bench trials`)", "≥ 0.25"),
    "trials_no_sct": ("a trial's RTF / bare, without it", "≥ 0.25"),
    "project_inside": ("one-point `project`, point inside, / one `mj_step` (`bench gc`)",
                       "≤ 0.5"),
    "project_outside": ("one-point `project`, point outside, / one `mj_step`", "≤ 0.5"),
    "kmp_replace_over_null": ("via-point replace / null-space update, largest N, P = 1 "
                              "(`bench kmp`)", "≥ 1"),
    "startup": ("`sct-sim trials --help` / `import numpy, mujoco, mink` (`bench startup`)",
                "≤ 1.5"),
    "video_over_trial": ("a trial with `--video` / without, wall time (`bench datasets`)",
                         "≤ 1.5"),
    "sweep_ray_overhead": ("Ray's 2-worker trials / min overhead over the pool "
                           "(`bench sweep`)", "≤ 0.15"),
}


def bench_all_section(docs: Docs) -> list[str]:
    ba = docs.load("bench_all.json")
    rows = [[BENCH_ALL[k][0], num(v) if abs(v) < 10 else f"{v:.0f}", BENCH_ALL[k][1]]
            for k, v in ba["ratios"].items() if v is not None]
    return ["### 6.7 Every ratio in one run", "",
            f"`sct-sim bench all` runs the benchmarks above one after the other and keeps their "
            f"headline ratios; {ba['cpus']} CPUs, 1-minute load average "
            f"{ba['load_before']:.1f} before and {ba['load_after']:.1f} after (a shared "
            "machine: each ratio is measured within its own benchmark's run, the absolute "
            "figures in the file are not comparable between days).", "",
            table(["ratio", "value", "aim"], rows), "",
            code("sct-sim bench all --json docs/bench_all.json"), ""]


def datasets_rows(d: dict[str, Any]) -> list[str]:
    """§6.6: the export and the trial videos against the targets of issue 28."""
    t = d["trial"]

    def met(ok: bool) -> str:
        return "met" if ok else "**not met**"

    rows = [
        [f"export `{d['export_demos']}` to robomimic HDF5", f"{d['export_s']:.2f} s "
         f"({d['export_hdf5_mb']:.1f} MB)", "≤ 2 s", met(d["export_s"] <= 2.0)],
        [f"video of a {t['sim_s']:.0f}-s trial, {d['video_size']}", f"{d['video_mb']:.2f} MB",
         "≤ 1 MB", met(d["video_mb"] <= 1.0)],
        ["trial with video / plain trial, wall time",
         f"{d['trial_with_video_wall_s']:.1f} s / {d['trial_wall_s']:.1f} s = "
         f"{d['video_over_trial']:.1f}×", "≤ 1.5×", met(d["video_over_trial"] <= 1.5)],
        ["one frame: render, encode", f"{d['render_ms_per_frame']:.0f} ms, "
         f"{d['encode_ms_per_frame']:.0f} ms", "", ""],
    ]
    slower = "rendering" if d["render_ms_per_frame"] > d["encode_ms_per_frame"] else "encoding"
    why = "" if d["video_over_trial"] <= 1.5 else (
        f" The time target is missed by a frame's {slower}, at 25 frames per simulated second.")
    return ["### 6.6 Datasets and videos", "",
            f"The shipped demonstrations exported (load, build, atomic write; no start-up), and "
            f"trial {t['seed']} of `{t['scenario']}` with the `{t['user']}` pilot and a 10 s "
            f"limit ({t['reason']} at {t['sim_s']:.1f} s) run plain and with `--video`, "
            f"interleaved, medians of {d['rounds']} rounds; {d['cpus']} CPUs, 1-minute load "
            f"average {d['load_before']:.1f} before and {d['load_after']:.1f} after, "
            f"`MUJOCO_GL={d['gl']}`.{why}", "",
            table(["", "measured", "target", ""], rows), "",
            code(f"sct-sim bench datasets --rounds {d['rounds']} --json docs/bench_datasets.json"),
            ""]
