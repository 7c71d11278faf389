"""``sct-sim bench datasets``: how long exporting and filming take, against the issue's
targets (shipped demonstrations exported in ≤ 2 s; a 10-s trial's video ≤ 1 MB at 640 x 480,
rendered in ≤ 1.5x the trial's own wall time).

Measured in one run, in interleaved rounds so that every figure sees the same machine load:

* the export of the shipped demonstrations (``pick_cup_placements``): load the ``.npz``, build
  the robomimic HDF5 in memory, write it (the command minus Python's start-up and the
  scene load that reads its rates);
* one 10-s trial (a pick lasts 5-8 s, so the first 10 s of a drink with the expert pilot,
  the first seed whose trial runs to the limit), run plain and with ``--video`` (same seed:
  the same trial), and the MP4's size; the first video of a worker also makes its OpenGL
  context (about 1 s, once);
* one frame's offscreen rendering and its H.264 encoding, alone.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

# The videos render offscreen: MuJoCo takes its OpenGL backend when first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

# ruff: noqa: E402
from sct_sim.benchmarks.report import add_json_flag, measure_and_report
from sct_sim.commands.argtypes import int_in
from sct_sim.resources import DRINK_SCT, SHIPPED_DEMOS

if TYPE_CHECKING:
    from sct_sim.trials import TrialConfig, TrialRunner


def filmed_config() -> TrialConfig:
    """The filmed trial: the first 10 s of a drink (the target names a 10-s trial)."""
    from sct_sim.trials import TrialConfig

    return TrialConfig("drink", "expert", sct=str(DRINK_SCT), time_limit=10.0)


def _export_s(folder: Path) -> tuple[float, int]:
    from sct_sim.datasets import robomimic_bytes
    from sct_sim.demos import DemoSet
    from sct_sim.fileio import atomic_write_bytes

    t0 = time.perf_counter()
    demos = DemoSet.load(SHIPPED_DEMOS)
    data = robomimic_bytes(demos, {"env_name": demos.scene})
    atomic_write_bytes(folder / "demos.hdf5", data)
    return time.perf_counter() - t0, len(data)


def _frame_ms(runner: TrialRunner, frames: int = 25) -> tuple[float, float]:
    """Median render and encode time of one frame, ms."""
    from sct_sim.sim.video import VideoRecorder

    video = VideoRecorder(runner.sim)
    render, encode = [], []
    for _ in range(frames):
        t0 = time.perf_counter()
        image = video.render()
        t1 = time.perf_counter()
        video.encode(image)
        render.append(t1 - t0)
        encode.append(time.perf_counter() - t1)
    video.close()
    return 1e3 * statistics.median(render), 1e3 * statistics.median(encode)


def _ten_second_seed(runner: TrialRunner, tries: int = 30) -> int:
    """The first seed whose trial lasts the whole time limit (else the longest of them)."""
    times = {}
    for seed in range(tries):
        times[seed] = runner.run(seed)["time_s"]
        if times[seed] >= runner.config.time_limit - 1e-6:
            return seed
    return max(times, key=lambda s: times[s])


def run_benchmark(rounds: int = 3, progress: bool = True) -> dict:
    # Imported here: ``sct-sim bench datasets --help`` imports none of what it measures.
    from tqdm import tqdm

    from sct_sim.trials import TrialRunner
    from sct_sim.trials.episodes import EpisodeOutputs, EpisodeWriter, trial_meta

    config = filmed_config()
    runner = TrialRunner(config)
    seed = _ten_second_seed(runner)
    export, plain, filmed, sizes, render, encode = [], [], [], [], [], []
    record: dict = {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for r in tqdm(range(rounds), desc="bench datasets", disable=not progress):
            s, hdf5_bytes = _export_s(folder)
            export.append(s)
            t0 = time.perf_counter()
            record = runner.run(seed)
            plain.append(time.perf_counter() - t0)
            videos = folder / f"videos{r}"
            writer = EpisodeWriter(EpisodeOutputs(video_dir=str(videos)), trial_meta(config))
            t0 = time.perf_counter()
            filmed_record = runner.run(seed, observer=writer)
            filmed.append(time.perf_counter() - t0)
            assert filmed_record == record  # filming does not change the trial
            sizes.append(next(videos.iterdir()).stat().st_size)
            ms = _frame_ms(runner)
            render.append(ms[0])
            encode.append(ms[1])
    wall, wall_video = statistics.median(plain), statistics.median(filmed)
    return {
        "rounds": rounds,
        "export_s": statistics.median(export),
        "export_hdf5_mb": hdf5_bytes / 1e6,
        "export_demos": SHIPPED_DEMOS.stem,
        "trial": {"scenario": config.scenario, "user": config.user, "seed": seed,
                  "sim_s": record["time_s"], "reason": record["reason"]},
        "trial_wall_s": wall,
        "trial_with_video_wall_s": wall_video,
        "video_over_trial": wall_video / wall,
        "video_mb": statistics.median(sizes) / 1e6,
        "video_size": "640x480",
        "render_ms_per_frame": statistics.median(render),
        "encode_ms_per_frame": statistics.median(encode),
        "load_before": load_before,
        "load_after": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "gl": os.environ.get("MUJOCO_GL", ""),
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
    }


def format_table(r: dict) -> str:
    t = r["trial"]
    return "\n".join([
        f"export of {r['export_demos']}: {r['export_s']:.2f} s ({r['export_hdf5_mb']:.1f} MB "
        "HDF5; target <= 2 s)",
        f"trial {t['scenario']}/{t['user']} seed {t['seed']} ({t['sim_s']:.1f} s simulated, "
        f"{t['reason']}): {r['trial_wall_s']:.2f} s plain, {r['trial_with_video_wall_s']:.2f} s "
        f"with video = {r['video_over_trial']:.2f}x (target <= 1.5x)",
        f"video {r['video_size']}: {r['video_mb']:.2f} MB (target <= 1 MB); a frame: render "
        f"{r['render_ms_per_frame']:.1f} ms, encode {r['encode_ms_per_frame']:.1f} ms "
        f"(MUJOCO_GL={r['gl']})",
        f"(median of {r['rounds']} rounds; load average {r['load_before']:.1f} before, "
        f"{r['load_after']:.1f} after, {r['cpus']} CPUs)",
    ])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser)
    parser.add_argument("--rounds", type=int_in(1, 50), default=3, help="interleaved rounds")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(args, lambda: run_benchmark(rounds=args.rounds), format_table)
