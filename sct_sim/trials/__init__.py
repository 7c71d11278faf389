"""Headless pick trials with simulated users (docs/design.md §6), one job per module:

* :mod:`~sct_sim.trials.judge`: the outcome judge (success and named failures);
* :mod:`~sct_sim.trials.stats`: Wilson intervals, per-trial seeds, summaries;
* :mod:`~sct_sim.trials.runner`: one trial (scenario, SCT or baseline, pilot, judge);
* :mod:`~sct_sim.trials.executors`: where trials run (this process, a process pool, Ray);
* :mod:`~sct_sim.trials.batch`: many trials of one configuration;
* :mod:`~sct_sim.trials.output`: the printed table and the JSON / CSV / PNG files;
* :mod:`~sct_sim.trials.episodes`: a trial kept tick by tick, filmed and plotted
  (:mod:`~sct_sim.trials.episode_plot`), and replayed to its outcome;
* :mod:`~sct_sim.trials.sweep`: trials over a grid of placements x pilots x SCTs, resumable;
* :mod:`~sct_sim.trials.maps`: the sweep's success-rate heatmaps.
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.trials.batch import run_trials
    from sct_sim.trials.judge import FAILURE_REASONS, Outcome, OutcomeJudge, Sample, classify
    from sct_sim.trials.output import (
        format_table,
        plot_results,
        write_csv,
        write_json,
    )
    from sct_sim.trials.runner import DEFAULT_SCT, TrialConfig, TrialRunner
    from sct_sim.trials.stats import MAX_TRIALS, summarize, trial_seeds, wilson_interval

__all__ = [
    "DEFAULT_SCT",
    "FAILURE_REASONS",
    "MAX_TRIALS",
    "Outcome",
    "OutcomeJudge",
    "Sample",
    "TrialConfig",
    "TrialRunner",
    "classify",
    "format_table",
    "plot_results",
    "run_trials",
    "summarize",
    "trial_seeds",
    "wilson_interval",
    "write_csv",
    "write_json",
]

__getattr__, __dir__ = lazy_exports(globals())
