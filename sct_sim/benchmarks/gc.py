"""``sct-sim bench gc``: generalized-cylinder projection and rebuild times (docs/design.md §6.4).

The cylinder comes from a KMP (N = 100, paper hyper-parameters) fitted on the synthetic
approach demonstrations of ``sct-sim bench kmp``. Measured in one run:

* one-point ``project`` (the SCT control loop's hot path) for inside and outside targets, plus
  ``closest`` and the orientation lookup, as µs and as a fraction of a 1 kHz control tick; the
  targets are spread over this cylinder and the shipped SCT's (``_targets``);
* one-point ``project`` over one ``mj_step`` of the ``cup-edge`` scene (holding its rest pose),
  timed in alternation, the median of the per-repeat ratios;
* batch ``project`` throughput for K = 10⁴ points, and its per-point cost over the one-point
  call;
* construction: ``from_distribution`` alone, a correction-mode rebuild (modulated mean, eq 7,
  plus ``from_distribution`` with the unchanged covariances — null-space actions never change
  the covariance) and a full ``from_kmp`` (mean and covariance (2) at 100 inputs, then build).

Each figure is the median of repeated timings (``time.perf_counter``); every repeat of the
one-point timings runs over 100 different targets so the branch pattern is realistic.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

from sct_sim.benchmarks.report import add_json_flag, measure_and_report

if TYPE_CHECKING:
    import numpy as np

    from sct_sim.constraints import GeneralizedCylinder

TICK_S = 1e-3  # 1 kHz control loop
N_POINTS = 100
BATCH = 10_000
XI_HAT = (0.0, 0.0, 0.05)


def _median(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _median_ratio(fn: Callable[[], object], ref: Callable[[], object], repeats: int) -> float:
    """Median over repeats of fn's time over ref's, the two timed back to back."""
    fn(), ref()  # warm-up
    ratios = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ref()
        t1 = time.perf_counter()
        fn()
        ratios.append((time.perf_counter() - t1) / (t1 - t0))
    return statistics.median(ratios)


def _mj_steps(n: int) -> Callable[[], object]:
    """``n`` physics steps of the cup-edge scene at its rest pose, the unit of the ratios."""
    import mujoco

    from sct_sim.sim import load_scenario

    sim = load_scenario("cup-edge")
    m = sim.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, sim.rest_key)
    return partial(mujoco.mj_step, m, d, nstep=n)


def _targets(
    tubes: list[GeneralizedCylinder], rng: np.random.Generator, inside: bool, k: int = 100
) -> list[tuple[GeneralizedCylinder, np.ndarray]]:
    """``k`` (tube, target) pairs, taking the tubes in turn, all inside or all outside.

    A target is at a random place along the whole directrix (a random segment and a random
    point on it, not a section's own plane), at a random angle and 0-0.8 (inside) or 1.5-4
    (outside) times the interpolated semi-axes; a draw that contains() does not class as
    asked (possible near a bend) is drawn again.
    """
    import numpy as np

    out: list[tuple[GeneralizedCylinder, np.ndarray]] = []
    while len(out) < k:
        gc = tubes[len(out) % len(tubes)]
        i = int(rng.integers(0, len(gc.centers) - 1))
        u, angle = rng.uniform(), rng.uniform(0.0, 2.0 * np.pi)
        frac = rng.uniform(0.0, 0.8) if inside else rng.uniform(1.5, 4.0)
        a = (1.0 - u) * gc.semi_axes[i] + u * gc.semi_axes[i + 1]
        p = (
            (1.0 - u) * gc.centers[i]
            + u * gc.centers[i + 1]
            + frac * (a[0] * np.cos(angle) * gc.axes[i, 0] + a[1] * np.sin(angle) * gc.axes[i, 1])
        )
        if bool(gc.contains(p, tol=0.0)) == inside:
            out.append((gc, p))
    return out


def _each_project(targets: list[tuple[GeneralizedCylinder, np.ndarray]]) -> list[np.ndarray]:
    return [gc.project(p) for gc, p in targets]


def _each_closest(targets: list[tuple[GeneralizedCylinder, np.ndarray]]) -> list[object]:
    return [gc.closest(p) for gc, p in targets]


def run_benchmark(repeats: int, progress: bool = True) -> dict:
    """Time the cylinder's queries and builds; returns the JSON-ready result."""
    # Imported here: ``sct-sim bench gc --help`` imports none of what it measures.
    import numpy as np
    from scipy.spatial.transform import Rotation
    from tqdm import tqdm

    from sct_sim.benchmarks.kmp import synthetic_approach_demos
    from sct_sim.constraints import GeneralizedCylinder
    from sct_sim.learning import KMP, align_demos, reference_distribution, spread_actions
    from sct_sim.resources import OBJECT_ONLY_SCT
    from sct_sim.sct import SharedControlTemplate

    aligned = align_demos(synthetic_approach_demos(), n_samples=200)
    s, mu, sigma = reference_distribution(aligned.s, aligned.positions, n_points=N_POINTS)
    kmp = KMP().fit(s, mu, sigma)
    s_star = np.linspace(0.0, 1.0, N_POINTS)
    gc = GeneralizedCylinder.from_kmp(kmp, n_points=N_POINTS)
    states = SharedControlTemplate.load(OBJECT_ONLY_SCT).states
    shipped = [getattr(st, "constraint", None) for st in states]  # hand-coded states have none
    tubes = [gc] + [c for c in shipped if isinstance(c, GeneralizedCylinder)]
    rng = np.random.default_rng(0)
    quat = Rotation.random(N_POINTS, random_state=1).as_quat()
    loops: dict[str, Callable[[], object]] = {}
    for name, inside in (("inside", True), ("outside", False)):
        targets = _targets(tubes, rng, inside)
        loops[f"project_{name}"] = partial(_each_project, targets)
        loops[f"closest_{name}"] = partial(_each_closest, targets)
    pts = [p for _, p in _targets([gc], rng, False)]
    loops["orientation"] = lambda: [gc.orientation(p, quat) for p in pts]
    batch = gc.centers[rng.integers(0, N_POINTS, BATCH)] + rng.normal(size=(BATCH, 3)) * (
        2.0 * gc.semi_axes.max()
    )
    actions = spread_actions(0.5, XI_HAT, 20, 0.3, 1.0 / (N_POINTS - 1))
    kmp.predict_mean(s_star, actions)  # builds the KMP's Ψ cache once, as a session would
    covs = gc.covariances
    assert covs is not None  # from_kmp keeps them
    builds: dict[str, Callable[[], object]] = {
        "from_distribution": lambda: GeneralizedCylinder.from_distribution(gc.centers, covs),
        "correction_rebuild": lambda: GeneralizedCylinder.from_distribution(
            kmp.predict_mean(s_star, actions), covs
        ),
        "modulated_mean_only": lambda: kmp.predict_mean(s_star, actions),
        "from_kmp": lambda: GeneralizedCylinder.from_kmp(kmp, N_POINTS),
    }
    jobs = [*loops.items(), ("project_batch", lambda: gc.project(batch)), *builds.items()]
    times = {}
    for name, fn in tqdm(jobs, desc="bench gc", disable=not progress):
        per = 100 if name in loops else 1
        times[name] = _median(fn, repeats) / per
    one = {k: times[k] for k in loops}
    steps = _mj_steps(100)  # one step per point of a 100-point loop
    over_step = {
        k: _median_ratio(loops[k], steps, repeats) for k in ("project_inside", "project_outside")
    }
    return {
        "one_point_us": {k: 1e6 * v for k, v in one.items()},
        "one_point_over_mj_step": over_step,
        "one_point_tick_fraction": {k: v / TICK_S for k, v in one.items()},
        "batch": {
            "K": BATCH,
            "ms": 1e3 * times["project_batch"],
            "points_per_s": BATCH / times["project_batch"],
            "per_point_over_one_point_outside": times["project_batch"]
            / BATCH
            / times["project_outside"],
        },
        "build_ms": {k: 1e3 * times[k] for k in builds},
        "build_tick_fraction": {k: times[k] / TICK_S for k in builds},
        "N": N_POINTS,
        "repeats": repeats,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
        },
    }


def format_table(result: dict) -> str:
    lines = [f"{'one-point query (N=100)':<28} {'median µs':>10} {'of a 1 kHz tick':>16}"]
    for k, us in result["one_point_us"].items():
        lines.append(f"{k:<28} {us:>10.2f} {result['one_point_tick_fraction'][k]:>15.2%}")
    for k, ratio in result["one_point_over_mj_step"].items():
        lines.append(f"{k + ' / one mj_step (cup-edge)':<44} {ratio:>10.2f}")
    b = result["batch"]
    lines.append(
        f"batch project K={b['K']}: {b['ms']:.2f} ms, {b['points_per_s']:.3g} points/s, "
        f"{b['per_point_over_one_point_outside']:.2f}x the one-point time per point"
    )
    lines.append(f"{'build (N=100)':<28} {'median ms':>10} {'of a 1 kHz tick':>16}")
    for k, ms in result["build_ms"].items():
        lines.append(f"{k:<28} {ms:>10.3f} {result['build_tick_fraction'][k]:>15.1%}")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser)
    parser.add_argument("--quick", action="store_true", help="few repeats (a smoke run)")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(args, lambda: run_benchmark(repeats=5 if args.quick else 101),
                              format_table)
