"""``sct-sim bench sim``: real-time factors of the physics alone and with the controller.

Measured in one run, in interleaved rounds so that both figures see the same machine load:

* ``bare_rtf``: ``mj_step`` on the ``cup-edge`` scene at the physics rate, the position
  actuators holding the rest pose (no IK);
* ``controlled_rtf``: :meth:`Simulation.step` at the control rate (mink IK tick, then the
  physics substeps), driving the scripted pick (approach, grasp, lift, hold) over and over;
* ``ratio``: controlled over bare, the share of the physics speed that is left with the IK.

Real-time factor = simulated seconds / wall-clock seconds on one core. Each figure is the
median over rounds.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from sct_sim.benchmarks.report import add_json_flag, measure_and_report


def run_benchmark(rounds: int = 7, ticks: int = 400, progress: bool = True) -> dict:
    """Time ``rounds`` × ``ticks`` control periods of bare and controlled stepping."""
    # Imported here: ``sct-sim bench sim --help`` imports none of what it measures.
    import mujoco
    import numpy as np
    from tqdm import tqdm

    from sct_sim.sim import load_scenario
    from sct_sim.sim.scripted import densify, pick_waypoints

    sim = load_scenario("cup-edge")
    m = sim.model

    def pick_path():
        sim.reset(seed=0)
        start = sim.tcp_pose()
        wps = pick_waypoints(sim.object_pose()[0], sim.scenario.grasp_height)
        return densify(wps, sim.control_dt, *start)

    bare, controlled, ratios = [], [], []
    bare_data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, bare_data, sim.rest_key)
    n_steps = ticks * sim.n_substeps
    pos, quat, closed = pick_path()
    k = 0
    for _ in tqdm(range(rounds), desc="bench sim", disable=not progress):
        t0 = time.perf_counter()
        for _ in range(n_steps):
            mujoco.mj_step(m, bare_data)
        rtf_bare = n_steps * m.opt.timestep / (time.perf_counter() - t0)

        wall = 0.0
        for _ in range(ticks):
            if k == len(pos):  # path done: start the pick again (reset not timed)
                pos, quat, closed = pick_path()
                k = 0
            t0 = time.perf_counter()
            sim.step(pos[k], quat[k], bool(closed[k]))
            wall += time.perf_counter() - t0
            k += 1
        rtf_ctl = ticks * sim.control_dt / wall
        bare.append(rtf_bare)
        controlled.append(rtf_ctl)
        ratios.append(rtf_ctl / rtf_bare)
    return {
        "bare_rtf": statistics.median(bare),
        "controlled_rtf": statistics.median(controlled),
        "ratio": statistics.median(ratios),
        "physics_hz": 1.0 / m.opt.timestep,
        "control_hz": 1.0 / sim.control_dt,
        "tick_ms": 1e3 * sim.control_dt / statistics.median(controlled),
        "rounds": rounds,
        "ticks_per_round": ticks,
        "scenario": "cup-edge",
        "machine": {
            "python": platform.python_version(),
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
        },
    }


def format_table(result: dict) -> str:
    r = result
    return "\n".join(
        [
            f"{'':<34} {'real-time factor':>16}",
            f"{'bare physics (' + str(int(r['physics_hz'])) + ' Hz)':<34} {r['bare_rtf']:>16.1f}",
            f"{'physics + mink IK (' + str(int(r['control_hz'])) + ' Hz)':<34} "
            f"{r['controlled_rtf']:>16.1f}",
            f"{'controlled / bare':<34} {r['ratio']:>16.2f}",
            f"one control tick: {r['tick_ms']:.3f} ms wall "
            f"(median of {r['rounds']} rounds x {r['ticks_per_round']} ticks)",
        ]
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser)
    parser.add_argument("--quick", action="store_true", help="few short rounds (a smoke run)")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(
        args, lambda: run_benchmark(rounds=3, ticks=100) if args.quick else run_benchmark(),
        format_table)
