"""``sct-sim playback``: replay recorded demonstrations headless and report the replay error."""

from __future__ import annotations

import argparse
import json

from sct_sim.demos import DemoSet
from sct_sim.errors import InvalidInputError
from sct_sim.fileio import atomic_write_text
from sct_sim.sim import SCENARIOS, load_scenario
from sct_sim.sim.recording import playback_states, playback_targets


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("demos", help="demonstration .npz file")
    parser.add_argument("--demo", type=int, default=None, help="index of one demo (default: all)")
    parser.add_argument(
        "--mode",
        choices=("states", "targets"),
        default="targets",
        help="states: restore the recorded MuJoCo states (exact); targets: re-execute the "
        "recorded TCP targets through the controller and physics",
    )
    parser.add_argument("--plot", help="PNG of the TCP deviation over time")
    parser.add_argument("--json", help="write the deviations as JSON")


def run(args: argparse.Namespace) -> int:
    demo_set = DemoSet.load(args.demos)
    if demo_set.scene not in SCENARIOS:
        raise InvalidInputError(
            f"{args.demos}: recorded on unknown scene {demo_set.scene!r}; "
            f"valid: {', '.join(SCENARIOS)}"
        )
    n = len(demo_set.demos)
    if args.demo is not None and not 0 <= args.demo < n:
        raise InvalidInputError(f"--demo must be in [0, {n - 1}], got {args.demo}")
    indices = range(n) if args.demo is None else [args.demo]
    sim = load_scenario(demo_set.scene)
    replay = playback_states if args.mode == "states" else playback_targets
    reports = {i: replay(sim, demo_set.demos[i]) for i in indices}
    print(f"{args.mode} playback of {args.demos} on {demo_set.scene}")
    print(f"{'demo':>4} {'duration s':>10} {'max TCP deviation mm':>21}")
    for i, rep in reports.items():
        print(f"{i:>4} {rep.time[-1]:10.2f} {1e3 * rep.max_deviation:21.4f}")
    if args.json:
        atomic_write_text(
            args.json,
            json.dumps(
                {
                    "mode": args.mode,
                    "file": str(args.demos),
                    "max_deviation_m": {str(i): r.max_deviation for i, r in reports.items()},
                },
                indent=1,
            ),
        )
    if args.plot:
        _plot(reports, args.mode, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _plot(reports, mode: str, path: str) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sct_sim.fileio import atomic_write_bytes

    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    for i, rep in reports.items():
        ax.plot(rep.time, 1e3 * rep.deviation, label=f"demo {i}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("TCP deviation (mm)")
    ax.set_title(f"replay error, {mode} playback")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
