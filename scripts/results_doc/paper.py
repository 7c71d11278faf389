"""docs/results.md's sections on the paper's own figures: Table I (corrections) and Fig. 5
(plain and decorrelated null-space actions)."""

from __future__ import annotations

from results_doc.common import Docs, code, num, table


def table1_section(docs: Docs) -> str:
    rows = []
    for r in docs.load("table1_corrections.json"):
        rows.append([
            r["scenario"], r["user"], "yes" if r["satisfied"] else "no",
            f"({r['object_xy'][0]:.3f}, {r['object_xy'][1]:.3f})",
            num(r["modulation_time_s"], 1), num(r["mode_time_s"], 1), str(r["n_strokes"]),
            str(r["n_refused"]), str(r["n_actions"]), num(r["deformation_pct"], 1),
            num(r["null_space_std_ratio"], 3), num(r["via_point_std_ratio"], 3),
        ])
    out = ["## 4. Simulated Table I: correctors adapt the object-only SCT", ""]
    out.append(
        "The simulated corrector of each preset adapts `assets/sct/pick_cup_object.json` to a "
        "scenario "
        "in correction mode (seed 0, 300 s limit). *Modulation* is the time with the stick "
        "deflected, *in mode* the whole time in correction mode; *deformation* is the bent "
        "directrix length over the learned one, minus 1 (paper §V-D). The last two columns are "
        "the predicted standard deviation after the correction over its value before, for the "
        "null-space route and for the same bend made with via-points (the bent mean at every "
        "10th input, Σ̄ = 10⁻⁶ I)."
    )
    out += ["", table(
        ["scenario", "corrector", "finished", "object (x, y)", "modulation s", "in mode s",
         "strokes", "refused", "actions", "deformation %", "sd ratio, null-space",
         "sd ratio, via-points"], rows), "",
        code("python scripts/table1_corrections.py --out docs/table1_corrections.json"), ""]
    return "\n".join(out)


def fig5_section(docs: Docs) -> str:
    f5 = docs.load("fig5_decorrelation.json")
    rows = [[a["axis"], f"{1e3 * a['own_axis_shift_m']:.1f}", f"{1e3 * a['leak_plain_m']:.1f}",
             f"{1e3 * a['leak_decorrelated_m']:.1f}"] for a in f5["actions"]]
    diag = ", ".join(f"{v:.2e}" for v in f5["actions"][0]["projector_diag_at_s_hat"])
    return "\n".join([
        "## 3. Decorrelation (paper Fig. 5)", "",
        f"One null-space action on one axis at ŝ = {f5['s_hat']:g} (ξ̂ = "
        f"{f5['xi_hat_amplitude']:.0f} along the axis, sized so that the largest own-axis "
        f"shift would be {1e3 * f5['target_own_axis_shift_m']:.0f} mm), on a KMP fitted to "
        "synthetic approach demonstrations. *Leak* is the largest change of the mean on the two "
        "other axes: with the plain projector (eq 3) and with the decorrelated one (eq 5).", "",
        table(["action on", "own-axis shift mm", "leak, plain (3) mm",
               "leak, decorrelated (5) mm"], rows), "",
        f"The projector's diagonal at ŝ: ({diag}).", "",
        code("python scripts/fig5_decorrelation.py --json docs/fig5_decorrelation.json "
             "--png docs/fig5_decorrelation.png"), "",
        "![Fig. 5: plain and decorrelated null-space actions](fig5_decorrelation.png)", "",
    ])
