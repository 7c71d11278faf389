"""Headless scripted pick trials with simulated users (DESIGN §1, §5).

A trial resets the scenario (object and start-pose jitter from the trial's seed), lets a
:class:`~sct_sim.users.Pilot` drive either the SCT runtime or the unconstrained baseline
(:class:`~sct_sim.sct.DirectTeleop`), and classifies the outcome with :class:`OutcomeJudge`:

* success: the object at least 0.10 m above its rest height, grasped (both fingers on it),
  continuously for 1 s, within the time limit;
* failures, named: ``finger_table_contact`` (the first finger–table contact ends the trial),
  ``knocked_over`` (tilt > 30°), ``dropped`` (the object was held up, then both fingers were
  off it for 0.2 s), ``sim_unstable`` (the physics diverged), ``timeout``.

Seeding. Trial ``i`` of a run with seed ``s`` uses the integer
``numpy.random.SeedSequence(s).spawn(n)[i].generate_state(1)[0]`` (see :func:`trial_seeds`):
it seeds the scenario's jitter (``Simulation.reset(seed)``) and, as ``[seed, 1]``, the pilot.
A trial depends on nothing else, so results do not depend on the number of workers, and one
trial is rerun alone with :meth:`TrialRunner.run`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from sct_sim.errors import InvalidInputError
from sct_sim.fileio import atomic_write_bytes, atomic_write_text
from sct_sim.resources import DEFAULT_SCT, shown_path
from sct_sim.sct import DirectTeleop, Runtime, SharedControlTemplate
from sct_sim.sim import SimUnstable, get_scenario, load_scenario
from sct_sim.users import Pilot, get_preset, observe

#: Failure reasons in the order they are checked and reported.
FAILURE_REASONS = ("finger_table_contact", "knocked_over", "dropped", "sim_unstable", "timeout")
#: Two-sided 95 % standard normal quantile.
Z95 = 1.959963984540054
_EPS = 1e-9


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


def trial_seeds(seed: int, n: int) -> list[int]:
    """Independent per-trial seeds derived from a run's seed (see the module docstring)."""
    return [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(n)]


# ---------------------------------------------------------------------------- outcome
@dataclass(frozen=True)
class Sample:
    """What the judge looks at after one control tick."""

    time: float
    lift_height: float
    grasped: bool
    tilt_deg: float
    finger_table: bool


@dataclass(frozen=True)
class Outcome:
    """How a trial ended: ``reason`` is ``"success"`` or one of :data:`FAILURE_REASONS`."""

    success: bool
    reason: str
    time: float


class OutcomeJudge:
    """Classifies a trial from its samples, tick by tick (a pure state machine; no simulator).

    Args:
        lift_height: Height above rest the object must reach, m.
        hold_s: Time it must stay there, grasped, s.
        time_limit: Trial length, s.
        max_tilt_deg: Tilt beyond which the object counts as knocked over, degrees.
        held_height: The object counts as held once grasped at least this high, m.
        drop_grace_s: A held object is dropped once ungrasped this long, s (brief losses of
            contact while the pads slip are not drops).

    Attributes:
        outcome: The outcome once decided, else None.
    """

    def __init__(
        self,
        lift_height: float = 0.10,
        hold_s: float = 1.0,
        time_limit: float = 30.0,
        max_tilt_deg: float = 30.0,
        held_height: float = 0.02,
        drop_grace_s: float = 0.2,
    ) -> None:
        if not (np.isfinite(time_limit) and time_limit > 0):
            raise InvalidInputError(f"time limit must be a finite number > 0 s, got {time_limit}")
        self.lift_height = lift_height
        self.hold_s = hold_s
        self.time_limit = time_limit
        self.max_tilt_deg = max_tilt_deg
        self.held_height = held_height
        self.drop_grace_s = drop_grace_s
        self.outcome: Outcome | None = None
        self._up_since: float | None = None
        self._lost_since: float | None = None
        self._was_held = False

    def _end(self, reason: str, time: float) -> Outcome:
        self.outcome = Outcome(reason == "success", reason, float(time))
        return self.outcome

    def update(self, s: Sample) -> Outcome | None:
        """Take one sample; return the outcome once it is decided (then always the same)."""
        if self.outcome is not None:
            return self.outcome
        if s.finger_table:
            return self._end("finger_table_contact", s.time)
        if s.tilt_deg > self.max_tilt_deg:
            return self._end("knocked_over", s.time)
        if s.grasped and s.lift_height >= self.lift_height:
            self._up_since = s.time if self._up_since is None else self._up_since
            if s.time - self._up_since >= self.hold_s - _EPS:
                return self._end("success", s.time)
        else:
            self._up_since = None
        if s.grasped:
            self._lost_since = None
            self._was_held = self._was_held or s.lift_height >= self.held_height
        elif self._was_held:
            self._lost_since = s.time if self._lost_since is None else self._lost_since
            if s.time - self._lost_since >= self.drop_grace_s - _EPS:
                return self._end("dropped", s.time)
        if s.time >= self.time_limit - _EPS:
            return self._end("timeout", s.time)
        return None

    def unstable(self, time: float) -> Outcome:
        """The physics diverged at ``time``."""
        return self._end("sim_unstable", time) if self.outcome is None else self.outcome


def classify(samples: Iterable[Sample], **judge_args: float) -> Outcome | None:
    """The outcome of a whole sequence of samples (None if undecided when it ends)."""
    judge = OutcomeJudge(**judge_args)
    for s in samples:
        if (out := judge.update(s)) is not None:
            return out
    return None


# ---------------------------------------------------------------------------- trials
@dataclass(frozen=True)
class TrialConfig:
    """What a run of trials does.

    Attributes:
        scenario: Scenario name.
        user: Pilot preset name.
        sct: SCT file to drive through, or None for the baseline (direct teleoperation with the
            orientation and speed of :data:`DEFAULT_SCT`).
        time_limit: Trial length, s.
        object_xy: Fixed object (x, y), or None for the scenario's placement with jitter.
    """

    scenario: str = "cup-edge"
    user: str = "expert"
    sct: str | None = str(DEFAULT_SCT)
    time_limit: float = 30.0
    object_xy: tuple[float, float] | None = None

    def validate(self) -> None:
        """Raise a one-line :class:`~sct_sim.errors.SctSimError` on anything wrong."""
        get_scenario(self.scenario)
        get_preset(self.user)
        if not (math.isfinite(self.time_limit) and self.time_limit > 0):
            raise InvalidInputError(f"--time-limit must be > 0 s, got {self.time_limit}")
        if self.object_xy is not None and not all(math.isfinite(v) for v in self.object_xy):
            raise InvalidInputError(f"--object-pos must be finite, got {self.object_xy}")
        SharedControlTemplate.load(self.sct if self.sct is not None else DEFAULT_SCT)


class TrialRunner:
    """Loads a scenario, SCT and pilot once and runs trials on them.

    Args:
        config: The run's configuration.
    """

    def __init__(self, config: TrialConfig) -> None:
        self.config = config
        self.sim = load_scenario(config.scenario)
        self.sct = SharedControlTemplate.load(config.sct if config.sct else DEFAULT_SCT)
        # The baseline holds the demonstrations' grasp orientation: the approach state's last
        # orientation, stored scalar-last (xyzw) in the file.
        x, y, z, w = self.sct.state("approach").orientations[-1]
        self.grasp_quat = np.array([w, x, y, z])
        self.pilot = Pilot.from_preset(config.user, self.sim.scenario.grasp_height)

    def run(self, seed: int) -> dict[str, Any]:
        """One trial; returns its record (see :func:`run_trials` for the fields)."""
        sim, cfg = self.sim, self.config
        sim.reset(seed=seed, object_xy=cfg.object_xy)
        start_xy = sim.object_pose()[0][:2]
        if cfg.sct is None:
            ctl: Runtime | DirectTeleop = DirectTeleop(sim, self.grasp_quat, self.sct.v_max)
        else:
            ctl = Runtime(sim, self.sct)
        self.pilot.reset([seed, 1])
        judge = OutcomeJudge(time_limit=cfg.time_limit)
        prev = sim.tcp_pose()[0]
        path = max_lift = max_tilt = 0.0
        contacts = 0
        outcome = None
        while outcome is None:
            u, press = self.pilot(observe(sim))
            try:
                ctl.tick(u, press)
            except SimUnstable:
                outcome = judge.unstable(sim.time)
                break
            c = sim.contacts()
            tcp = sim.tcp_pose()[0]
            path += float(np.linalg.norm(tcp - prev))
            prev = tcp
            sample = Sample(
                sim.time,
                sim.lift_height(),
                c.left_finger_object and c.right_finger_object,
                sim.tilt_deg(),
                c.finger_table,
            )
            contacts += sample.finger_table
            max_lift = max(max_lift, sample.lift_height)
            max_tilt = max(max_tilt, sample.tilt_deg)
            outcome = judge.update(sample)
        moved = float(np.linalg.norm(sim.object_pose()[0][:2] - start_xy))
        return {
            "seed": int(seed),
            "success": outcome.success,
            "reason": outcome.reason,
            "time_s": round(outcome.time, 6),
            "path_length_m": round(path, 6),
            "finger_table_contacts": contacts,
            "trigger_time_s": self.pilot.trigger_time,
            "max_lift_m": round(max_lift, 6),
            "max_tilt_deg": round(max_tilt, 3),
            "object_xy": [round(float(v), 6) for v in start_xy],
            "object_moved_m": round(moved, 6),
        }


_WORKER: TrialRunner | None = None


def _init_worker(config: TrialConfig) -> None:
    global _WORKER
    _WORKER = TrialRunner(config)


def _run_in_worker(index: int, seed: int) -> tuple[int, dict[str, Any]]:
    assert _WORKER is not None, "worker not initialized"
    return index, _WORKER.run(seed)


def summarize(trials: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The summary block: counts, success rate with its Wilson 95 % interval, median time of
    the successful trials (None without any), failures per reason."""
    n = len(trials)
    k = sum(t["success"] for t in trials)
    times = [t["time_s"] for t in trials if t["success"]]
    lo, hi = wilson_interval(k, n)
    return {
        "n": n,
        "successes": k,
        "success_rate": k / n,
        "ci95": [lo, hi],
        "median_time_s": statistics.median(times) if times else None,
        "failures": {r: sum(t["reason"] == r for t in trials) for r in FAILURE_REASONS},
    }


def run_trials(
    config: TrialConfig,
    n: int = 50,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
) -> dict[str, Any]:
    """Run ``n`` trials, in ``workers`` processes (each loads the scenario once).

    Returns:
        ``{"config": {...}, "summary": {...} (see :func:`summarize`), "trials": [...]}``; each
        trial record has ``seed``, ``success``, ``reason``, ``time_s`` (when it ended),
        ``path_length_m`` (TCP path), ``finger_table_contacts`` (ticks with one),
        ``trigger_time_s`` (when the pilot decided to grasp, or None), ``max_lift_m``,
        ``max_tilt_deg``, ``object_xy`` (where the object stood at the start) and
        ``object_moved_m`` (how far it was pushed or carried on the table plane), in seed
        order; ``config.sct`` is relative to the repository when the file is inside it.
    """
    if n <= 0:
        raise InvalidInputError(f"--n must be a number of trials > 0, got {n}")
    if workers <= 0:
        raise InvalidInputError(f"--workers must be > 0, got {workers}")
    config.validate()
    seeds = trial_seeds(seed, n)
    trials: list[dict[str, Any] | None] = [None] * n
    bar = tqdm(
        total=n,
        desc=f"trials {config.scenario}/{config.user}",
        unit="trial",
        disable=not progress,
        mininterval=1.0,
    )
    with bar:
        if workers == 1:
            runner = TrialRunner(config)
            for i, s in enumerate(seeds):
                trials[i] = runner.run(s)
                bar.update(1)
        else:
            with ProcessPoolExecutor(
                max_workers=min(workers, n),
                mp_context=get_context("spawn"),  # no fork of a process holding MuJoCo/threads
                initializer=_init_worker,
                initargs=(config,),
            ) as pool:
                futures = [pool.submit(_run_in_worker, i, s) for i, s in enumerate(seeds)]
                for fut in as_completed(futures):
                    i, record = fut.result()
                    trials[i] = record
                    bar.update(1)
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
        "summary": summarize(done),
        "trials": done,
    }


# ---------------------------------------------------------------------------- output
def format_table(results: dict[str, Any]) -> str:
    """A few printed lines: configuration, success rate with CI, time, failures."""
    c, s = results["config"], results["summary"]
    sct = "none (direct teleop)" if c["sct"] == "none" else c["sct"]
    lo, hi = s["ci95"]
    median = "-" if s["median_time_s"] is None else f"{s['median_time_s']:.2f} s"
    failures = ", ".join(f"{r} {k}" for r, k in s["failures"].items())
    return "\n".join(
        [
            f"scenario {c['scenario']}   user {c['user']}   SCT {sct}   seed {c['seed']}",
            f"{'success':<13} {s['successes']}/{s['n']} = {s['success_rate']:.1%}"
            f"   (Wilson 95% CI {lo:.1%} - {hi:.1%})",
            f"{'median time':<13} {median} (successful trials)",
            f"{'failures':<13} {failures}",
        ]
    )


CSV_FIELDS = (
    "seed",
    "success",
    "reason",
    "time_s",
    "path_length_m",
    "finger_table_contacts",
    "trigger_time_s",
    "max_lift_m",
    "max_tilt_deg",
    "object_x",
    "object_y",
    "object_moved_m",
)


def write_json(results: dict[str, Any], path: str | Path) -> Path:
    """Write the results as JSON, atomically."""
    return atomic_write_text(path, json.dumps(results, indent=1) + "\n")


def write_csv(results: dict[str, Any], path: str | Path) -> Path:
    """One row per trial, atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for t in results["trials"]:
        row = {k: t[k] for k in CSV_FIELDS if k in t}
        row["object_x"], row["object_y"] = t["object_xy"]
        writer.writerow(row)
    return atomic_write_text(path, buf.getvalue())


#: One colour per outcome, the same in every figure.
_COLORS = {
    "success": "tab:blue",
    "finger_table_contact": "tab:orange",
    "knocked_over": "tab:red",
    "dropped": "tab:purple",
    "sim_unstable": "tab:brown",
    "timeout": "tab:gray",
}


def plot_results(results: dict[str, Any], path: str | Path) -> Path:
    """Success rate with its Wilson 95 % interval, and the histogram of trial end times by
    outcome, as a PNG (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c, s = results["config"], results["summary"]
    fig, (ax_rate, ax_time) = plt.subplots(
        1, 2, figsize=(9, 3.6), gridspec_kw={"width_ratios": [1, 3]}
    )
    p, (lo, hi) = s["success_rate"], s["ci95"]
    ax_rate.bar([0], [p], color="tab:blue", width=0.6)
    ax_rate.errorbar([0], [p], yerr=[[p - lo], [hi - p]], color="k", capsize=8)
    ax_rate.set(
        xticks=[],
        ylim=(0, 1.05),
        ylabel="success rate (Wilson 95% CI)",
        title=f"{s['successes']}/{s['n']}",
    )
    reasons = ["success", *FAILURE_REASONS]
    times = [[t["time_s"] for t in results["trials"] if t["reason"] == r] for r in reasons]
    keep = [(r, ts) for r, ts in zip(reasons, times, strict=True) if ts]
    bins = np.linspace(0.0, c["time_limit_s"], 31)
    ax_time.hist(
        [ts for _, ts in keep],
        bins=bins,
        stacked=True,
        label=[r for r, _ in keep],
        color=[_COLORS[r] for r, _ in keep],
    )
    ax_time.set(xlabel="trial end time, s", ylabel="trials")
    ax_time.legend(fontsize=8)
    sct = "no SCT" if c["sct"] == "none" else Path(c["sct"]).name
    fig.suptitle(f"{c['scenario']} · {c['user']} · {sct}")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


__all__ = [
    "DEFAULT_SCT",
    "FAILURE_REASONS",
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
