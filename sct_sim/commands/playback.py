"""``sct-sim playback``: replay recorded demonstrations headless and report the replay error."""

from __future__ import annotations

import argparse
import json
import os
from typing import TYPE_CHECKING

# --video renders offscreen: MuJoCo takes its OpenGL backend when first imported (as render).
os.environ.setdefault("MUJOCO_GL", "egl")

# ruff: noqa: E402
from sct_sim.commands.argtypes import MIN_TIMESTEP_S, demo_file, float_in
from sct_sim.errors import InvalidInputError, SctSimError
from sct_sim.sim.scenarios import SCENARIOS

if TYPE_CHECKING:
    from sct_sim.trials.episodes import Episode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "demos", type=demo_file, help="demonstration .npz file, or shipped ones by name"
    )
    parser.add_argument("--demo", type=int, default=None, help="index of one demo (default: all)")
    parser.add_argument(
        "--mode",
        choices=("states", "targets"),
        default="targets",
        help="states: restore the recorded MuJoCo states (exact); targets: re-execute the "
        "recorded TCP targets through the controller and physics",
    )
    parser.add_argument(
        "--timestep",
        type=float_in(MIN_TIMESTEP_S, 0.01, lo_open=False),
        default=None,
        help="targets mode: physics timestep in s instead of the scene's 0.002 (a divisor of "
        "the 0.01 s control period), to see how much the recording depends on it",
    )
    parser.add_argument("--plot", help="PNG of the TCP deviation over time")
    parser.add_argument("--json", help="write the deviations as JSON")
    parser.add_argument("--video", metavar="MP4", help="write the replay as an MP4 video "
                        "(offscreen rendering: MUJOCO_GL=egl)")


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no MuJoCo.
    from sct_sim.demos import DemoSet
    from sct_sim.fileio import JSON_REPORT, PNG_FILE, atomic_write_many, check_outputs
    from sct_sim.sim import load_scenario
    from sct_sim.sim.recording import playback_states, playback_targets
    from sct_sim.sim.render import check_offscreen_gl
    from sct_sim.sim.video import MP4_FILE, VideoRecorder
    from sct_sim.trials.episodes import Episode

    check_outputs(
        [("--json", args.json, JSON_REPORT), ("--plot", args.plot, PNG_FILE),
         ("--video", args.video, MP4_FILE)],
        [("demos", args.demos)],
    )
    if args.video:
        try:
            check_offscreen_gl()
        except SctSimError as exc:
            raise SctSimError(f"--video: {exc}") from None
    demo_set = DemoSet.load(args.demos)
    episode = Episode.load(args.demos) if demo_set.episode is not None else None  # a trial
    if demo_set.scene not in SCENARIOS:
        raise InvalidInputError(
            f"{args.demos}: recorded on unknown scene {demo_set.scene!r}; "
            f"valid: {', '.join(SCENARIOS)}"
        )
    n = len(demo_set.demos)
    if args.demo is not None and not 0 <= args.demo < n:
        raise InvalidInputError(f"--demo must be in [0, {n - 1}], got {args.demo}")
    indices = range(n) if args.demo is None else [args.demo]
    if args.timestep is not None and args.mode != "targets":
        raise InvalidInputError("--timestep applies to --mode targets only (states are restored)")
    try:
        sim = load_scenario(demo_set.scene, control_dt=0.01, timestep=args.timestep)
    except InvalidInputError:
        raise InvalidInputError(
            f"--timestep {args.timestep} must divide the 0.01 s control period"
        ) from None
    replay = playback_states if args.mode == "states" else playback_targets
    video = VideoRecorder(sim) if args.video else None
    on_step = None if video is None else (lambda k: video.tick())
    reports = {i: replay(sim, demo_set.demos[i], on_step) for i in indices}
    physics = f", physics timestep {sim.model.opt.timestep:g} s" if args.mode == "targets" else ""
    print(f"{args.mode} playback of {args.demos} on {demo_set.scene}{physics}")
    print(f"{'demo':>4} {'duration s':>10} {'max drift mm':>12} {'final drift mm':>14} "
          f"{'lift rec/replay m':>18}")
    for i, rep in reports.items():
        lift = f"{rep.lift_recorded:.3f}/{rep.lift_replayed:.3f}"
        print(f"{i:>4} {rep.time[-1]:10.2f} {1e3 * rep.max_deviation:12.4f} "
              f"{1e3 * rep.final_deviation:14.4f} {lift:>18}")
    if all(rep.max_deviation == 0.0 for rep in reports.values()):
        print("the replay is bit-exact: the same targets on the same physics give the same "
              "states (deterministic MuJoCo and controller)")
    if episode is not None and args.mode == "targets":
        _print_outcome(episode, sim)
    files = []
    if video is not None:
        files.append((args.video, video.finish()))
    if args.json:
        doc = {
            "mode": args.mode,
            "file": str(args.demos),
            "timestep_s": sim.model.opt.timestep,
            "max_deviation_m": {str(i): r.max_deviation for i, r in reports.items()},
            "final_deviation_m": {str(i): r.final_deviation for i, r in reports.items()},
            "lift_recorded_m": {str(i): r.lift_recorded for i, r in reports.items()},
            "lift_replayed_m": {str(i): r.lift_replayed for i, r in reports.items()},
        }
        files.append((args.json, json.dumps(doc, indent=1).encode()))
    if args.plot:
        files.append((args.plot, _plot(reports, f"{args.mode} playback{physics}")))
    for path in atomic_write_many(files):  # all or none
        print(f"wrote {path}")
    return 0


def _print_outcome(episode: Episode, sim) -> None:
    """A recorded trial: the outcome its judge gave and the one the replay reaches."""
    from sct_sim.trials.episodes import replay_outcome

    record = episode.info["record"]
    replayed = replay_outcome(sim, episode)
    print(f"trial outcome: recorded {record['reason']} at {record['time_s']:.2f} s, replayed "
          f"{replayed.reason} at {replayed.time:.2f} s")


def _plot(reports, title: str) -> bytes:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    for i, rep in reports.items():
        ax.plot(rep.time, 1e3 * rep.deviation, label=f"demo {i}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("TCP drift from the recording (mm)")
    exact = all(rep.max_deviation == 0.0 for rep in reports.values())
    ax.set_title(f"{title}" + (": bit-exact (0 at every sample)" if exact else ""), fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
