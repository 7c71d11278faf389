"""Drink with the shipped drink SCT: a hybrid template of learned and hand-coded states.

The drink SCT's states come from its file (docs/design.md §4.4): approach, lift and a carry to
the mouth are learned (the carry in a frame at the ``mouth`` site, so it follows the head);
the tilt is hand-coded, one stick axis tipping the cup about its rim. This script runs a
simulated person through it, prints each state's entry and what the stick does there, and
judges the drink as the trials do. Then the same person without an SCT, with the usual mode
button (translation / rotation), for comparison.

    python examples/06_drink.py [--user novice] [--seed 0] [--small]
"""

from __future__ import annotations

import argparse

from sct_sim.resources import DRINK_SCT
from sct_sim.sct import SharedControlTemplate, TiltState
from sct_sim.trials.runner import TrialConfig, TrialRunner
from sct_sim.users import PILOTS

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--user", default="novice", choices=PILOTS.names())
parser.add_argument("--seed", type=int, default=0, help="jitter of the start, cup and head")
parser.add_argument("--small", action="store_true", help="the SCT only (a quick run)")
args = parser.parse_args()

sct = SharedControlTemplate.load(DRINK_SCT)
for state in sct.states:
    if isinstance(state, TiltState):
        axis = "xyz"[state.axis]
        how = (f"hand-coded: stick {'+' if state.direction > 0 else '-'}{axis} tips the cup "
               f"toward the {state.site}, up to {state.max_deg:g} deg")
    else:
        how = f"learned, anchored at {state.anchor!r}, {state.constraint.length:.2f} m long"
    print(f"{state.name:9s} {how}; leaves on {state.transition.to_dict()}")

runs = [("drink SCT", str(DRINK_SCT))] + ([] if args.small else [("mode switching", None)])
for label, path in runs:
    runner = TrialRunner(TrialConfig(scenario="drink", user=args.user, sct=path,
                                     time_limit=90.0))
    r = runner.run(seed=args.seed)
    drunk = "not drunk" if r["drunk_at_s"] is None else f"drunk at {r['drunk_at_s']:.1f} s"
    print(f"{label}: {r['reason']} at {r['time_s']:.1f} s ({drunk}; the rim came within "
          f"{100 * (r['closest_rim_to_mouth_m'] or float('nan')):.1f} cm of the mouth; "
          f"{r['max_face_force_n']:.1f} N on the face at most; {r['mode_switches']} mode "
          "switches)")
