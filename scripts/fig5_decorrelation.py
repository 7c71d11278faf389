"""Reproduce the paper's Fig. 5: a one-axis null-space action, plain (3) against decorrelated (5).

Synthetic approach demos (variance shrinking toward the grasp) are aligned with DTW, turned into a
reference distribution by GMM/GMR and fitted with the paper's KMP. The first column shows the
demos and the KMP mean ± σ per axis; column j + 1 applies one action ξ̂ = a·e_j at ŝ and shows the
change of the mean per axis for the plain projector (dashed black; it leaks into the other axes
through the correlations of the data) and the decorrelated one (solid; it moves axis j only).

Usage: python scripts/fig5_decorrelation.py [--png PATH] [--json PATH]
"""

from __future__ import annotations

import argparse
import io
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sct_sim.benchmarks.kmp import synthetic_approach_demos  # noqa: E402
from sct_sim.fileio import JSON_REPORT, PNG_FILE, atomic_write_many, check_outputs  # noqa: E402
from sct_sim.learning import KMP, NullSpaceAction, align_demos, reference_distribution  # noqa: E402

AXES = "xyz"
S_HAT = 0.3  # early in the approach, where the demos vary: the action has room to act
TARGET_SHIFT = 0.03  # metres: the action's amplitude is set so that the largest own-axis shift
# at ŝ is this. The projector at ŝ equals D[ξ(ŝ)]/α (for λ1 = λ2), about 1e-5 for centimetre
# spreads in metres, so ξ̂ itself is large (hundreds of metres): the gain of eq (4) scales it.


def compute(seed: int = 0) -> dict:
    aligned = align_demos(synthetic_approach_demos(seed=seed), n_samples=200)
    s, mu, sigma = reference_distribution(aligned.s, aligned.positions, n_points=100)
    kmp = KMP().fit(s, mu, sigma)
    mean, cov = kmp.predict(s)
    result = {"aligned": aligned, "s": s, "mean": mean, "std": np.sqrt(np.diagonal(cov, 0, 1, 2))}
    p_diag = np.diag(kmp.projector([S_HAT], S_HAT)[0])
    amplitude = TARGET_SHIFT / p_diag.max()
    result["amplitude"] = float(amplitude)
    result["actions"] = []
    for j in range(3):
        xi = np.zeros(3)
        xi[j] = amplitude
        action = [NullSpaceAction(S_HAT, xi)]
        plain = kmp.predict_mean(s, action, decorrelate=False)
        decor = kmp.predict_mean(s, action, decorrelate=True)
        others = [a for a in range(3) if a != j]
        result["actions"].append({
            "axis": AXES[j],
            "plain": plain,
            "decorrelated": decor,
            "own_axis_shift_m": float(np.abs(decor[:, j] - mean[:, j]).max()),
            "leak_plain_m": float(np.abs(plain[:, others] - mean[:, others]).max()),
            "leak_decorrelated_m": float(np.abs(decor[:, others] - mean[:, others]).max()),
            "projector_diag_at_s_hat": p_diag.tolist(),
        })
    return result


def figure(result: dict) -> bytes:
    s, mean, std = result["s"], result["mean"], result["std"]
    aligned = result["aligned"]
    fig, axes = plt.subplots(3, 4, figsize=(11, 6.4), sharex=True)
    for i in range(3):
        ax = axes[i, 0]
        for demo in aligned.positions:
            ax.plot(aligned.s, demo[:, i], color="0.6", lw=0.7)
        ax.plot(s, mean[:, i], color="C0", lw=1.5)
        ax.fill_between(s, mean[:, i] - std[:, i], mean[:, i] + std[:, i], color="C0", alpha=0.25)
        ax.set_ylabel(f"{AXES[i]} [m]")
    axes[0, 0].set_title("demos, KMP mean ± σ", fontsize=9)
    for j, act in enumerate(result["actions"]):
        col = axes[:, j + 1]
        col[0].set_title(
            f"action on {act['axis']} at ŝ = {S_HAT}\n"
            f"leak: plain {1e3 * act['leak_plain_m']:.1f} mm, "
            f"decorrelated {act['leak_decorrelated_m']:.0e} m",
            fontsize=8,
        )
        for i in range(3):
            ax = col[i]
            # The change of the mean, in mm: a trajectory plot would hide a 1 cm bump.
            ax.axhline(0.0, color="0.5", lw=0.8)
            ax.plot(s, 1e3 * (act["decorrelated"][:, i] - mean[:, i]), color="C3", lw=1.5,
                    label="decorrelated (5)")
            ax.plot(s, 1e3 * (act["plain"][:, i] - mean[:, i]), "k--", lw=1.0, label="plain (3)")
            ax.axvline(S_HAT, color="C3", lw=0.5, alpha=0.5)
            ax.set_ylabel(f"Δ{AXES[i]} [mm]", fontsize=8)
    axes[0, 1].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("s")
    for ax in axes.ravel():
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=72)
    plt.close(fig)
    return buf.getvalue()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--png", default="docs/fig5_decorrelation.png")
    parser.add_argument("--json", default="docs/fig5_decorrelation.json")
    args = parser.parse_args()
    check_outputs([("--png", args.png, PNG_FILE), ("--json", args.json, JSON_REPORT)])
    result = compute()
    summary = {
        "s_hat": S_HAT,
        "xi_hat_amplitude": result["amplitude"],
        "target_own_axis_shift_m": TARGET_SHIFT,
        "actions": [
            {k: v for k, v in a.items() if k not in ("plain", "decorrelated")}
            for a in result["actions"]
        ],
    }
    atomic_write_many([(args.png, figure(result)),
                       (args.json, (json.dumps(summary, indent=2) + "\n").encode())])
    for a in summary["actions"]:
        print(
            f"action on {a['axis']}: own-axis shift {1e3 * a['own_axis_shift_m']:.2f} mm, "
            f"leak plain {1e3 * a['leak_plain_m']:.3f} mm, "
            f"leak decorrelated {a['leak_decorrelated_m']:.1e} m"
        )
    print(f"wrote {args.png} and {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
