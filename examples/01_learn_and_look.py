"""Learn an SCT from the shipped demonstrations and look at its tube.

Two ways to the same constraint:

1. step by step with the learning core (DTW, GMM/GMR, KMP, generalized cylinder), which is
   what ``sct_sim.sct.learn_state`` does for each state, and one null-space push on the result;
2. in one call, ``learn_sct``, which is what ``sct-sim learn`` runs.

    python examples/01_learn_and_look.py [--plot out/tube.png] [--small]
"""

from __future__ import annotations

import argparse

import numpy as np

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.demos import DemoSet
from sct_sim.learning import KMP, align_demos, reference_distribution, spread_actions
from sct_sim.resources import SHIPPED_DEMOS
from sct_sim.sct import learn_sct
from sct_sim.sct.learn import calibrated_alpha

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--plot", metavar="PNG", help="also draw the demos and the tube (side view)")
parser.add_argument("--small", action="store_true", help="fewer reference points (a quick run)")
args = parser.parse_args()
n_points = 30 if args.small else 100  # N, the paper's 100

# --- The demonstrations: 5 scripted picks on cup-edge, labelled approach (0) and lift (1).
demo_set = DemoSet.load(SHIPPED_DEMOS)
print(f"{len(demo_set.demos)} demonstrations of {demo_set.scene}, states {demo_set.state_names}")

# The approach state of each demo, in the object frame (the cup's position, world axes).
paths = []
for demo in demo_set.demos:
    seg = demo.segment(0)
    paths.append(demo.tcp_pos[seg] - demo.object_pose[seg.start, :3])

# --- Step by step (docs/design.md §3.1–§3.9).
aligned = align_demos(paths, n_samples=n_points)  # DTW onto the median-length demo
s, mu, sigma = reference_distribution(aligned.s, aligned.positions, n_points=n_points,
                                      n_components=8)  # 8 components: docs/design.md §9.2
paper = KMP()  # Matérn 5/2, l = 0.2, λ1 = λ2 = 0.25, α = 0.75: the paper's values
# α calibrated so that the tube's n_std counts the demonstrations' sd (docs/design.md §9.1).
alpha = calibrated_alpha(paper, s, mu, sigma)
kmp = KMP(paper.kernel, paper.lambda1, paper.lambda2, alpha).fit(s, mu, sigma)
tube = GeneralizedCylinder.from_kmp(kmp, n_points=n_points, n_std=5.0)
print(f"calibrated alpha {kmp.alpha:.2f}; directrix {100 * tube.length:.1f} cm long")

print("\n   s   centre (object frame, cm)      semi-axes (cm)")
for i in np.linspace(0, n_points - 1, 6).round().astype(int):
    c, (a, b) = 100 * tube.centers[i], 100 * tube.semi_axes[i]
    print(f"{tube.inputs[i]:5.2f}  ({c[0]:6.1f}, {c[1]:6.1f}, {c[2]:6.1f})   {a:5.2f} x {b:5.2f}")

inside = np.mean([tube.contains(p).mean() for p in paths])
print(f"{100 * inside:.1f} % of the demonstrated approach samples lie inside the tube")

# --- One null-space push (eqs 3, 5, 7): raise the mean around s = 0.3, decorrelated.
# ξ̂ is a displacement over the projector's diagonal (~1e-5 m² here), hence its size.
p_zz = kmp.projector([0.3], 0.3)[0, 2, 2]
push = spread_actions(0.3, [0.0, 0.0, 0.02 / p_zz], n_actions=9, decay=0.3,
                      spacing=1 / (n_points - 1))
bent = GeneralizedCylinder.from_kmp(kmp, n_points=n_points, actions=push)
shift = bent.centers - tube.centers
same_cov = np.array_equal(bent.covariances, tube.covariances)
print(f"push up at s = 0.3: the mean rises by up to {100 * shift[:, 2].max():.1f} cm, "
      f"x and y move by {np.abs(shift[:, :2]).max():.1e} m (decorrelated); the covariance "
      f"the sections are cut from is unchanged: {same_cov}")

# --- In one call: both states, as `sct-sim learn` does (then sct.save("pick.json")).
sct = learn_sct(demo_set, n_points=n_points)
for state in sct.states:
    c = state.constraint
    print(f"state {state.name:8s}: alpha {state.kmp.alpha:.2f}, length {100 * c.length:.1f} cm, "
          f"semi-axes at the start {100 * c.semi_axes[0].max():.1f} cm, "
          f"at the end {100 * c.semi_axes[-1].max():.2f} cm")

if args.plot:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for p in paths:
        ax.plot(p[:, 0], p[:, 2], color="0.6", lw=0.8)
    ax.plot(tube.centers[:, 0], tube.centers[:, 2], "b", label="directrix (KMP mean)")
    ax.plot(bent.centers[:, 0], bent.centers[:, 2], "r--", label="after one push up")
    # The tube's outline in this side view: every section's boundary, projected on x-z.
    t = np.linspace(0, 2 * np.pi, 24)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)  # (24, 2)
    for i in range(n_points):
        pts = tube.centers[i] + (ring * tube.semi_axes[i]) @ tube.axes[i]
        ax.plot(pts[:, 0], pts[:, 2], color="b", alpha=0.08)
    ax.set(xlabel="x, object frame (m)", ylabel="z, object frame (m)", aspect="equal",
           title="approach: demonstrations, learned tube, one correction")
    ax.legend(loc="lower right")
    fig.savefig(args.plot, dpi=120, bbox_inches="tight")
    print(f"wrote {args.plot}")
