"""``sct-sim bench kmp``: the paper's Fig. 6, null-space actions against via-point refits.

For each N and P, three ways to get the modulated KMP mean at all N reference inputs:

* null space: ``KMP.predict_mean(s, actions)`` with the P actions (eq 7, decorrelated);
* via-point add: the P modulated means as via-points appended, refit, mean (O((N+P)³));
* via-point replace: the same via-points replacing the nearest reference points, refit, mean.

Both routes start from their inputs (the P actions, the P via-points). The "correction tick"
line is end to end: ``spread_actions`` from one command ξ̂, then the modulated mean.

The via-points are matched to the null-space result: μ̄_i is the modulated mean at ŝ_i, with
a tiny Σ̄, so all three routes pass through the same points. Each time is the median of many
``time.perf_counter`` runs; the table prints the ratios measured in this one run.
"""

from __future__ import annotations

import argparse
import io
import json
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

P_FRACTIONS = (None, 0.1, 0.2, 0.5, 1.0)  # None means P = 1
XI_HAT = (0.0, 0.0, 0.05)  # 5 cm upward, the thermos-style correction
DECAY = 0.3
VIA_SIGMA = 1e-8


def synthetic_approach_demos(n_demos: int = 5, seed: int = 0) -> list[np.ndarray]:
    """Approach demos (metres) that start spread out and converge on one grasp pose.

    Each demo follows a rising, curved path from a start near (0.30, −0.45, 0.55) to the grasp
    point (0.65, −0.20, 0.80); start offsets are correlated across axes and fade as (1 − t)²,
    so the variance shrinks toward the end as in the paper's Fig. 5. Demos differ in speed
    profile and length, so they need DTW.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    goal = np.array([0.65, -0.20, 0.80])
    start = np.array([0.30, -0.45, 0.55])
    mix = np.array([[0.05, 0.0, 0.0], [0.03, 0.03, 0.0], [0.02, -0.02, 0.025]])
    demos = []
    for _ in range(n_demos):
        m = int(rng.integers(150, 260))
        tau = np.linspace(0.0, 1.0, m) ** rng.uniform(0.8, 1.25)  # speed profile
        base = start + np.outer(tau, goal - start)
        base[:, 2] += 0.08 * np.sin(np.pi * tau)  # rise over the table edge
        offset = mix @ rng.normal(size=3)
        demos.append(base + np.outer((1.0 - tau) ** 2, offset) + 1e-4 * rng.normal(size=(m, 3)))
    return demos


def _median_time(fn: Callable[[], object], budget: float, min_repeats: int) -> float:
    fn()  # warm-up
    times: list[float] = []
    end = time.perf_counter() + budget
    while len(times) < min_repeats or (time.perf_counter() < end and len(times) < 5000):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _p_values(n: int) -> list[int]:
    return [1 if f is None else max(1, round(f * n)) for f in P_FRACTIONS]


def run_benchmark(
    n_values: tuple[int, ...], budget: float, min_repeats: int, progress: bool = True
) -> dict:
    """Time the three routes for every (N, P); returns the JSON-ready result.

    BLAS runs on one thread for both routes: on a shared machine a second OpenBLAS thread that
    waits for a busy core turns a 1 ms Cholesky into hundreds of ms, so the ratio would measure
    scheduling, not the algorithms.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _run(n_values, budget, min_repeats, progress)


def _run(n_values: tuple[int, ...], budget: float, min_repeats: int, progress: bool) -> dict:
    # Imported here: ``sct-sim bench kmp --help`` imports none of what it measures.
    import numpy as np
    from tqdm import tqdm

    from sct_sim.learning import KMP, align_demos, reference_distribution, spread_actions

    aligned = align_demos(synthetic_approach_demos(), n_samples=200)
    rows, models = [], {}
    for n in n_values:
        s, mu, sigma = reference_distribution(aligned.s, aligned.positions, n_points=n)
        models[n] = (KMP().fit(s, mu, sigma), s)
    cells = [(n, p) for n in n_values for p in _p_values(n)]
    for n, p in tqdm(cells, desc="bench kmp", disable=not progress):
        kmp, s = models[n]
        h = 1.0 / (n - 1)
        # Centre the P actions so that they sit exactly on P distinct reference inputs.
        s_hat = ((p - 1) / 2 + (n - p) // 2) * h
        actions = spread_actions(s_hat, XI_HAT, p, DECAY, h)
        s_bar = np.array([a.s_hat for a in actions])
        mu_bar = kmp.predict_mean(s_bar, actions)
        sigma_bar = np.broadcast_to(VIA_SIGMA * np.eye(3), (p, 3, 3))

        def null_space(kmp=kmp, s=s, actions=actions):
            return kmp.predict_mean(s, actions)

        def via(mode, kmp=kmp, s=s, s_bar=s_bar, mu_bar=mu_bar, sigma_bar=sigma_bar):
            return kmp.with_via_point(s_bar, mu_bar, sigma_bar, mode=mode).predict_mean(s)

        t_null = _median_time(null_space, budget, min_repeats)
        t_add = _median_time(partial(via, "add"), budget, min_repeats)
        t_rep = _median_time(partial(via, "replace"), budget, min_repeats)
        # Matched effect: every route passes through the same modulated points.
        mismatch = max(
            float(np.abs(kmp.with_via_point(s_bar, mu_bar, sigma_bar, mode=m)
                         .predict_mean(s_bar) - mu_bar).max())
            for m in ("add", "replace")
        )
        rows.append({
            "N": n, "P": p, "null_space_ms": 1e3 * t_null, "via_add_ms": 1e3 * t_add,
            "via_replace_ms": 1e3 * t_rep, "replace_over_null": t_rep / t_null,
            "add_over_null": t_add / t_null, "via_mismatch_m": mismatch,
        })
    tick = None
    if 100 in models:
        kmp, s = models[100]
        h = 1.0 / 99

        def correction_tick(kmp=kmp, s=s, h=h):
            return kmp.predict_mean(s, spread_actions(0.5, XI_HAT, 20, DECAY, h))

        tick = 1e3 * _median_time(correction_tick, budget, min_repeats)
    return {
        "rows": rows,
        "correction_tick_ms_N100_P20": tick,
        "budget_s_per_cell": budget,
        "blas_threads": 1,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
        },
    }


def format_table(result: dict) -> str:
    lines = [
        f"{'N':>4} {'P':>4} {'null-space ms':>14} {'via-add ms':>11} {'via-replace ms':>15} "
        f"{'replace/null':>13} {'add/null':>9}"
    ]
    for r in result["rows"]:
        lines.append(
            f"{r['N']:>4} {r['P']:>4} {r['null_space_ms']:>14.4f} {r['via_add_ms']:>11.3f} "
            f"{r['via_replace_ms']:>15.3f} {r['replace_over_null']:>12.1f}x "
            f"{r['add_over_null']:>8.1f}x"
        )
    if result["correction_tick_ms_N100_P20"] is not None:
        lines.append(
            "one correction tick (N=100, P=20, modulated mean at 100 points): "
            f"{result['correction_tick_ms_N100_P20']:.4f} ms"
        )
    return "\n".join(lines)


def plot(result: dict) -> bytes:
    """Log-scale time against P, one panel per N (the layout of the paper's Fig. 6)."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_values = sorted({r["N"] for r in result["rows"]})
    fig, axes = plt.subplots(1, len(n_values), figsize=(3.0 * len(n_values), 3.0), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, n in zip(axes, n_values, strict=True):
        rows = [r for r in result["rows"] if r["N"] == n]
        p = [r["P"] for r in rows]
        for key, label, style in [
            ("null_space_ms", "null space (7)", "o-"),
            ("via_add_ms", "via-points added", "s--"),
            ("via_replace_ms", "via-points replaced", "^:"),
        ]:
            ax.plot(p, [r[key] for r in rows], style, label=label, ms=4)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"N = {n}")
        ax.set_xlabel("P (actions / via-points)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time to update the mean [ms]")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="PATH", help="write the measurements as JSON")
    parser.add_argument("--png", metavar="PATH", help="write the log-scale timing plot")
    parser.add_argument("--quick", action="store_true", help="N in {50, 100}, short budgets")


def run(args: argparse.Namespace) -> int:
    from sct_sim.fileio import JSON_REPORT, PNG_FILE, atomic_write_many, check_outputs

    check_outputs([("--json", args.json, JSON_REPORT), ("--png", args.png, PNG_FILE)])
    if args.quick:
        result = run_benchmark((50, 100), budget=0.02, min_repeats=3)
    else:
        result = run_benchmark((50, 100, 200, 400), budget=0.25, min_repeats=7)
    print(format_table(result))
    files = [(args.json, (json.dumps(result, indent=2) + "\n").encode())] if args.json else []
    if args.png:
        files.append((args.png, plot(result)))
    for path in atomic_write_many(files):  # all or none
        print(f"wrote {path}")
    return 0
