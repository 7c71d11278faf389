"""Many trials of one configuration: seeds, an executor, a progress bar, the results block."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

from tqdm import tqdm

from sct_sim.errors import check_int
from sct_sim.trials.episodes import EpisodeOutputs
from sct_sim.trials.executors import Executor, Task, make_executor
from sct_sim.trials.output import shown_path
from sct_sim.trials.runner import TrialConfig, failure_reasons
from sct_sim.trials.stats import check_n_trials, summarize, trial_seeds


def run_trials(
    config: TrialConfig,
    n: int = 50,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    executor: Executor | None = None,
    episodes: EpisodeOutputs | None = None,
) -> dict[str, Any]:
    """Run ``n`` trials in ``workers`` processes (each loads the scenario once), or on the
    given executor (left open for the caller). With ``episodes``, every trial's episode, video
    or plot is written to its folders as the trial ends (:mod:`sct_sim.trials.episodes`).

    Everything is validated before any worker starts.

    Returns:
        ``{"config": {...}, "summary": {...} (see :func:`~sct_sim.trials.stats.summarize`),
        "trials": [...]}``; each trial record has ``seed``, ``success``, ``reason``,
        ``time_s`` (when it ended), ``path_length_m`` (TCP path), ``finger_table_contacts``
        (ticks with one), ``trigger_time_s`` (when the pilot decided to grasp, or None),
        ``max_lift_m``, ``max_tilt_deg``, ``object_xy`` (where the object stood at the start)
        and ``object_moved_m`` (how far it was pushed or carried on the table plane), in seed
        order; ``config.sct`` is relative to the repository when the file is inside it.
    """
    check_n_trials(n)
    check_int("workers", workers, 1)
    config.validate()
    seeds = trial_seeds(seed, n)
    trials: list[dict[str, Any] | None] = [None] * n
    owned = executor is None
    ex = make_executor("pool", min(workers, n)) if executor is None else executor
    bar = tqdm(
        total=n,
        desc=f"trials {config.scenario}/{config.user}",
        unit="trial",
        disable=not progress,
        mininterval=1.0,
    )
    try:
        with bar:
            for i, record in ex.run(
                    Task(i, config, s, episodes=None if episodes is None else
                         replace(episodes, index=i)) for i, s in enumerate(seeds)):
                trials[cast(int, i)] = record  # the batch's keys are the trial indices
                bar.update(1)
    finally:
        if owned:
            ex.close()
    done = [t for t in trials if t is not None]
    return {
        "config": {
            "scenario": config.scenario,
            "user": config.user,
            "sct": shown_path(config.sct) if config.sct is not None else "none",
            "n": n,
            "seed": seed,
            "time_limit_s": config.time_limit,
            "object_xy": list(config.object_xy) if config.object_xy is not None else None,
        },
        "summary": summarize(done, failure_reasons(config.scenario)),
        "trials": done,
    }


__all__ = ["run_trials"]
