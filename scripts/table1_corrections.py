"""Paper Table I, simulated: simulated correctors of different skill adapt the learned SCT.

For each scenario (cup-center, thermos) and corrector preset, runs ``sct-sim adapt``'s
correction on the shipped cup-edge SCT and reports the modulation time (sim seconds with the
stick deflected: sliding or bending; the pauses between strokes are not counted), the time in
correction mode, the strokes and the deformation (deformed directrix length / original − 1,
in percent). Beside it,
the same deformation made with via-points (the bent mean at every 10th input, replacing the
nearest reference points, Σ̄ = 1e-6 I): the predicted covariance shrinks there, while the
null-space route leaves it unchanged (eq 3).

    python scripts/table1_corrections.py [--out docs/table1_corrections.json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from tqdm import tqdm

from sct_sim.fileio import JSON_REPORT, atomic_write_text, check_outputs
from sct_sim.resources import OBJECT_ONLY_SCT
from sct_sim.users import CORRECTORS
from sct_sim.users.adapt import adapt

SCT = OBJECT_ONLY_SCT


def covariance_change(sct) -> dict[str, float]:
    """Mean std-dev ratio after/before at the via inputs, null-space vs via-point route."""
    state = sct.states[0]
    s = state.inputs
    kmp = state.fitted_kmp
    bent = state.constraint.centers
    idx = np.arange(5, len(s), 10)
    via = kmp.with_via_point(s[idx], bent[idx], np.repeat(1e-6 * np.eye(3)[None], len(idx), 0),
                             mode="replace")
    base = kmp.predict(s[idx])[1]
    null = kmp.predict(s[idx], actions=state.actions)[1]
    after = via.predict(s[idx])[1]

    def ratio(c):
        return float(np.mean(np.sqrt(np.trace(c, axis1=1, axis2=2) / np.trace(base, axis1=1,
                                                                                  axis2=2))))

    return {"null_space_std_ratio": ratio(null), "via_point_std_ratio": ratio(after)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/table1_corrections.json")
    parser.add_argument("--max-time", type=float, default=300.0)
    args = parser.parse_args()
    check_outputs([("--out", args.out, JSON_REPORT)], [("the shipped SCT", SCT)])
    rows = []
    jobs = [(sc, u) for sc in ("cup-center", "thermos") for u in CORRECTORS]
    for scenario, user in tqdm(jobs, desc="correctors"):
        sct, report = adapt(scenario, str(SCT), user, seed=0, max_time_s=args.max_time)
        rows.append({**report, **covariance_change(sct)})
    print(f"{'scenario':<11} {'corrector':<14} {'done':<5} {'mod. s':>7} {'mode s':>7} "
          f"{'strokes':>7} {'deform %':>9} {'std ratio null':>15} {'std ratio via':>14}")
    for r in rows:
        print(f"{r['scenario']:<11} {r['user']:<14} {str(r['satisfied']):<5} "
              f"{r['modulation_time_s']:7.1f} {r['mode_time_s']:7.1f} {r['n_strokes']:7d} "
              f"{r['deformation_pct']:9.1f} "
              f"{r['null_space_std_ratio']:15.3f} {r['via_point_std_ratio']:14.3f}")
    atomic_write_text(args.out, json.dumps(rows, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
