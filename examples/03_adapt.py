"""Adapt the paper's object-only SCT to a new scene with the simulated corrector, then compare.

On ``cup-center`` the cup stands 25 cm further onto the table than in the demonstrations. The
object-only SCT's approach moves with the cup, so it now starts inside the table top and the
fingers hit it (the shipped SCT, learned in start and object frames, needs no correction there;
on ``thermos`` both do). A simulated expert corrector enters correction mode and lifts the start
of the path (docs/design.md §4.3, §5.3); then the same simulated pilot picks with the unadapted
SCT, the adapted one and no SCT (direct teleoperation), on the same seeds (the paper's §V-B).

    python examples/03_adapt.py [--scenario cup-center] [--n 10] [--out out/adapted.json] [--small]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sct_sim.resources import OBJECT_ONLY_SCT
from sct_sim.trials import TrialConfig, run_trials
from sct_sim.users.adapt import adapt

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default="cup-center", choices=["cup-center", "thermos"])
parser.add_argument("--user", default="novice", help="the pilot of the comparison trials")
parser.add_argument("--n", type=int, default=10, help="trials per SCT")
parser.add_argument("--out", default="out/adapted.json", help="where the adapted SCT goes")
parser.add_argument("--small", action="store_true", help="2 trials each (a quick run)")
args = parser.parse_args()
n = 2 if args.small else args.n

# The corrector bends the approach until it sees no problem; the report is what Table I shows.
sct, report = adapt(args.scenario, str(OBJECT_ONLY_SCT), user="expert", seed=0)
print(f"corrected in {report['n_strokes']} strokes, {report['modulation_time_s']:.1f} s of "
      f"modulation, {report['deformation_pct']:.1f} % deformation "
      f"(finished: {report['satisfied']})")
out = Path(args.out)
out.parent.mkdir(parents=True, exist_ok=True)
sct.save(out)  # an SCT file like assets/sct/pick_cup_center.json, with its corrections
print(f"wrote {out}")

# Trials: same scenario, pilot and seeds for each; sct=None is the no-SCT baseline.
for label, path in (("unadapted SCT", str(OBJECT_ONLY_SCT)), ("adapted SCT", str(out)),
                    ("no SCT", None)):
    res = run_trials(TrialConfig(args.scenario, args.user, path), n=n, seed=0, progress=False)
    s = res["summary"]
    lo, hi = s["ci95"]
    fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items() if v) or "none"
    print(f"{label:14s} {s['successes']}/{s['n']} picked (Wilson 95 % {lo:.2f}-{hi:.2f}); "
          f"failures: {fails}")
