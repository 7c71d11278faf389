"""Statistics and seeding of trial runs: Wilson intervals, per-trial seeds, summaries.

Seeding. Trial ``i`` of a run with seed ``s`` uses the integer
``numpy.random.SeedSequence(s).spawn(n)[i].generate_state(1)[0]`` (see :func:`trial_seeds`):
it seeds the scenario's jitter (``Simulation.reset(seed)``) and, as ``[seed, 1]``, the pilot.
A trial depends on nothing else, so results do not depend on the executor or the number of
workers, and one trial is rerun alone with :meth:`~sct_sim.trials.TrialRunner.run`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any

import numpy as np

from sct_sim.errors import InvalidInputError, check_int
from sct_sim.trials.judge import FAILURE_REASONS

#: Two-sided 95 % standard normal quantile.
Z95 = 1.959963984540054
#: Most trials one run (or one sweep cell) may ask for: seeds are derived up front (about
#: 0.6 kB each), and 10 000 trials already give a Wilson half-width under 1 %.
MAX_TRIALS = 10_000


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    ``(p̂ + z²/2n ± z·sqrt(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)`` with ``p̂ = successes / n``.
    """
    if n <= 0 or not 0 <= successes <= n:
        raise InvalidInputError(f"need 0 <= successes <= n and n > 0, got {successes}/{n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def check_n_trials(n: int) -> int:
    """``n`` if it is a number of trials in 1..:data:`MAX_TRIALS`, else InvalidInputError."""
    return check_int("number of trials", n, 1, MAX_TRIALS)


def trial_seeds(seed: int, n: int) -> list[int]:
    """Independent per-trial seeds derived from a run's seed (see the module docstring)."""
    check_n_trials(n)
    if seed < 0:
        raise InvalidInputError(f"seed must be >= 0, got {seed}")
    return [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(n)]


def summarize(
    trials: Sequence[dict[str, Any]], reasons: Sequence[str] = FAILURE_REASONS
) -> dict[str, Any]:
    """The summary block: counts, success rate with its Wilson 95 % interval, median time of
    the successful trials (None without any), failures per reason: the task's ``reasons`` (the
    pick's by default) in the judge's order, then any other reason that occurred."""
    n = len(trials)
    k = sum(t["success"] for t in trials)
    times = [t["time_s"] for t in trials if t["success"]]
    lo, hi = wilson_interval(k, n)
    seen = {t["reason"] for t in trials if t["reason"] != "success"}
    reasons = [*reasons, *sorted(seen - set(reasons))]
    return {
        "n": n,
        "successes": k,
        "success_rate": k / n,
        "ci95": [lo, hi],
        "median_time_s": statistics.median(times) if times else None,
        "failures": {r: sum(t["reason"] == r for t in trials) for r in reasons},
    }


__all__ = ["MAX_TRIALS", "Z95", "check_n_trials", "summarize", "trial_seeds", "wilson_interval"]
