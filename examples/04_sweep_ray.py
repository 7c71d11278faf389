"""A tiny success-map sweep run as Ray tasks.

A sweep runs the same trials over a grid of object placements x pilots x SCTs, with the no-SCT
baseline in every cell on the same seeds (docs/design.md §6.3). The executor decides where the
trials run: here a local Ray with ``--workers`` CPUs, or an existing cluster with
``--address HEAD_IP:6379`` (after ``ray start --head`` there). The records are bit for bit
those of the process pool (``--executor pool``), so maps from a laptop and a cluster agree.
Rerunning with the same ``--out`` resumes: the trials already in ``results.jsonl`` are kept.

    pip install 'sct_sim[ray]'
    python examples/04_sweep_ray.py [--out out/sweep_example] [--workers 2] [--small]
"""

from __future__ import annotations

import argparse

from sct_sim.resources import DEFAULT_SCT
from sct_sim.trials.executors import make_executor
from sct_sim.trials.sweep import SweepSpec, format_summary, grid_points, run_sweep

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default="out/sweep_example", help="the sweep's folder")
parser.add_argument("--executor", default="ray", choices=["ray", "pool"])
parser.add_argument("--address", help="an existing Ray cluster (default: start a local one)")
parser.add_argument("--workers", type=int, default=2, help="CPUs of the local Ray / pool")
parser.add_argument("--small", action="store_true", help="2 placements, 1 trial, 10 s limit")
args = parser.parse_args()

if args.small:  # two placements along the near row, one short trial per cell
    xs, ys, n, limit = grid_points(0.62, 0.68, 0.06), [-0.6], 1, 10.0
else:  # a 3 x 3 patch around the training placement (0.65, -0.65), 2 trials per cell
    xs, ys, n, limit = grid_points(0.6, 0.8, 0.1), grid_points(-0.75, -0.55, 0.1), 2, 30.0
spec = SweepSpec(
    scenario="cup-edge",
    scts=(str(DEFAULT_SCT),),
    baseline=True,  # the no-SCT baseline beside the SCT in every cell
    users=("novice",),
    xs=tuple(xs),
    ys=tuple(ys),
    n=n,
    seed=0,
    time_limit=limit,
)
spec.validate()  # one-line errors before Ray starts

executor = make_executor(args.executor, args.workers, args.address)
try:
    summary = run_sweep(spec, args.out, executor, progress=not args.small)
finally:
    executor.close()  # stops the local Ray this script started
print(format_summary(summary))
for cell in summary["cells"]:
    who = cell["sct"] or "no SCT"
    print(f"({cell['x']:.2f}, {cell['y']:.2f}) {who}: {cell['successes']}/{cell['n']}")
