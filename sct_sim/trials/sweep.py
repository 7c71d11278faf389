"""Sweeps: trials over a grid of object placements x pilots x SCTs, with the no-SCT baseline.

A sweep answers "where on the table does this SCT help, for whom, and where does it hurt?".
Every cell (SCT or baseline, pilot, placement (x, y)) runs the same ``n`` per-trial seeds
(:func:`~sct_sim.trials.stats.trial_seeds` of the sweep's seed), so the SCT and the baseline
see the same start-pose jitter, object yaw and pilot noise in each trial: their difference is
a paired comparison.

The output folder holds

* ``sweep.json``: what the sweep is (format ``sct_sim.sweep``), written before the first trial;
* ``results.jsonl``: one JSON line per finished trial, appended and synced as trials finish.
  Running the same sweep again skips every trial already there (a key is SCT, pilot, x, y and
  the trial's seed), so an interrupted sweep resumes and a finished one is not recomputed; a
  larger grid, more pilots or SCTs, or a larger ``n`` reuse what is there;
* ``summary.json`` (a list ``cells`` of ``{sct, user, x, y, n, successes, success_rate, ...}``),
  ``summary.csv`` and the PNG maps (:mod:`sct_sim.trials.maps`), written together at the end.

Placements where no trial can start (off the table, intersecting the chair or the arm, out of
reach; :mod:`sct_sim.sim.placement`) are skipped and listed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from tqdm import tqdm

from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.fileio import (
    JSON_REPORT,
    FileKind,
    atomic_write_many,
    atomic_write_text,
    check_outputs,
    csv_kind,
    read_head,
    tagged_json_kind,
)
from sct_sim.sct import SharedControlTemplate
from sct_sim.sim import get_scenario
from sct_sim.trials.executors import Executor, Task
from sct_sim.trials.output import shown_path
from sct_sim.trials.runner import TrialConfig, failure_reasons, placement_checker
from sct_sim.trials.stats import check_n_trials, summarize, trial_seeds, wilson_interval

SWEEP_FORMAT = "sct_sim.sweep"
#: Grid points per axis at most (a 1 mm step over a 0.2 m table edge is already 201).
MAX_AXIS_POINTS = 201
#: Trials one sweep may ask for (cells x n); 10⁶ trials are ~10⁴ CPU-hours here.
MAX_SWEEP_TRIALS = 1_000_000
RESULTS = "results.jsonl"
SPEC = "sweep.json"
#: Fields of sweep.json that change what a trial does: a resume needs them unchanged.
_RESULT_FIELDS = ("scenario", "seed", "time_limit")
_RECORD_KEYS = {"sct", "user", "x", "y", "seed", "success", "reason", "time_s"}


def grid_points(lo: float, hi: float, step: float) -> list[float]:
    """Evenly spaced points from ``lo`` to ``hi``, both included, at most ``step`` apart."""
    if not all(math.isfinite(v) for v in (lo, hi, step)):
        raise InvalidInputError(f"grid range and step must be finite, got {lo}..{hi} by {step}")
    if step <= 0:
        raise InvalidInputError(f"grid step must be > 0 m, got {step}")
    if hi < lo:
        raise InvalidInputError(f"grid range must go up, got {lo}..{hi}")
    count = math.ceil((hi - lo) / step - 1e-9) + 1
    if count > MAX_AXIS_POINTS:
        raise InvalidInputError(
            f"grid {lo:g}..{hi:g} by {step:g} has {count:.3g} points per axis; at most "
            f"{MAX_AXIS_POINTS}"
        )
    return [round(float(v), 6) for v in np.linspace(lo, hi, count)]


def sct_label(path: str | None) -> str | None:
    """How an SCT is named in the results: its path (relative to the repository when inside
    it), or None for the baseline."""
    return None if path is None else shown_path(path)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs.

    Attributes:
        scenario: Scene the trials run in (its object is placed at each grid point).
        scts: SCT files (as given).
        baseline: Also run the no-SCT baseline (direct teleoperation) in every cell.
        users: Pilot presets.
        xs, ys: Grid coordinates (world frame, m).
        n: Trials per cell.
        seed: Seed of the per-trial seeds (the same in every cell).
        time_limit: Trial length, s.
    """

    scenario: str
    scts: tuple[str, ...]
    baseline: bool
    users: tuple[str, ...]
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    n: int
    seed: int
    time_limit: float = 30.0
    arms: tuple[str | None, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "arms", ((None,) if self.baseline else ()) + tuple(self.scts))

    def validate(self) -> None:
        """Raise a one-line error on anything wrong, before any trial or worker starts."""
        get_scenario(self.scenario)
        if not self.arms:
            raise InvalidInputError("a sweep needs an SCT or the baseline (both are off)")
        if not self.users:
            raise InvalidInputError("a sweep needs at least one user")
        for name, values in (("SCT", [sct_label(s) for s in self.scts]), ("user", self.users)):
            if len(set(values)) < len(values):
                raise InvalidInputError(f"the same {name} is given twice: {list(values)}")
        check_n_trials(self.n)
        cells = len(self.xs) * len(self.ys) * len(self.users) * len(self.arms)
        if cells * self.n > MAX_SWEEP_TRIALS:
            raise InvalidInputError(
                f"the sweep asks for {cells} cells x {self.n} trials = {cells * self.n} trials; "
                f"at most {MAX_SWEEP_TRIALS}"
            )
        for arm in self.arms:
            for user in self.users:
                TrialConfig(self.scenario, user, arm, self.time_limit).validate()

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("arms")
        d["scts"] = [sct_label(s) for s in self.scts]
        return {"format": SWEEP_FORMAT, "version": 1, **d}


def placements(spec: SweepSpec) -> tuple[list[tuple[float, float]], list[dict[str, Any]]]:
    """The grid's placements where trials can start, and the skipped ones with the reason."""
    checker = placement_checker(spec.scenario)
    ok, skipped = [], []
    for x in spec.xs:
        for y in spec.ys:
            why = checker.problem((x, y))
            if why is None:
                ok.append((x, y))
            else:
                skipped.append({"x": x, "y": y, "reason": why})
    return ok, skipped


# ------------------------------------------------------------------------- the folder
def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError, RecursionError) as exc:
        raise FileFormatError(f"{path}: not a readable sweep file ({exc})") from None


def check_out_dir(out: str | Path, spec: SweepSpec) -> Path:
    """Check the output folder before any work: a folder (or nothing yet), empty or holding a
    sweep whose trials would be the same (scenario, seed, time limit).

    Raises:
        InvalidInputError: Naming the folder and the problem.
    """
    d = Path(out)
    if d.exists() and not d.is_dir():
        raise InvalidInputError(f"{d}: is not a directory (the sweep's output folder)")
    if d.is_dir() and any(d.iterdir()):
        if not (d / SPEC).is_file():
            raise InvalidInputError(
                f"{d}: refusing to write into a non-empty folder without {SPEC}"
            )
        old = _read_json(d / SPEC)
        if not isinstance(old, dict) or old.get("format") != SWEEP_FORMAT:
            raise InvalidInputError(f"{d / SPEC}: refusing to replace a file that is not a sweep")
        new = spec.to_dict()
        for k in _RESULT_FIELDS:
            if old.get(k) != new[k]:
                raise InvalidInputError(
                    f"{d}: holds a sweep with {k} {old.get(k)!r}, this one has {new[k]!r}; "
                    "a resume needs the same (or use another --out)"
                )
    check_outputs(
        [("--out", d / RESULTS, FileKind("a sweep results log", _is_results_log)),
         ("--out", d / SPEC, tagged_json_kind("a sweep spec", SWEEP_FORMAT)),
         ("--out", d / "summary.json", JSON_REPORT),
         ("--out", d / "summary.csv", csv_kind("a sweep summary CSV", SUMMARY_FIELDS))],
        [("--sct", s) for s in spec.scts],
    )  # fmt: skip
    return d


def _is_results_log(path: Path) -> bool:
    """Whether the first line of ``path`` is a sweep trial record."""
    try:
        r = json.loads(read_head(path, 64 * 1024).split(b"\n", 1)[0])
    except ValueError:
        return False
    return isinstance(r, dict) and _RECORD_KEYS <= r.keys()


Key = tuple[str | None, str, float, float, int]


class ResultsLog:
    """``results.jsonl``: one JSON object per line and trial, appended as trials finish."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def load(self) -> tuple[dict[Key, dict[str, Any]], bool]:
        """The records already there, by key; and whether a torn last line was dropped (the
        file is cut back to its last complete line, so that appending continues cleanly)."""
        if not self.path.exists():
            return {}, False
        data = self.path.read_bytes()
        torn = bool(data) and not data.endswith(b"\n")
        if torn:
            data = data[: data.rfind(b"\n") + 1]
            with self.path.open("r+b") as f:
                f.truncate(len(data))
        records: dict[Key, dict[str, Any]] = {}
        for k, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
            try:
                r = json.loads(line)
            except ValueError:
                r = None
            if not isinstance(r, dict) or not _RECORD_KEYS <= r.keys():
                raise FileFormatError(f"{self.path}: line {k} is not a sweep trial record")
            records[(r["sct"], r["user"], float(r["x"]), float(r["y"]), int(r["seed"]))] = r
        return records, torn

    def append(self, record: dict[str, Any]) -> None:
        """Append one record and sync it to disk (an interruption loses at most this line)."""
        with self.path.open("a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())


# -------------------------------------------------------------------------- running
def _tasks(
    spec: SweepSpec, ok: list[tuple[float, float]], seeds: list[int], done: dict
) -> Iterator[Task]:
    """The trials still to run, cell by cell, with SCT and baseline side by side."""
    for x, y in ok:
        for seed in seeds:
            for user in spec.users:
                for arm in spec.arms:
                    key = (sct_label(arm), user, x, y, seed)
                    if key not in done:
                        config = TrialConfig(spec.scenario, user, arm, spec.time_limit)
                        yield Task(key, config, seed, (x, y))


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    executor: Executor,
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run (or resume) a sweep into ``out`` and write its summary and maps.

    Returns:
        The summary (see :func:`summarize_sweep`); also in ``out/summary.json``.
    """
    spec.validate()
    d = check_out_dir(out, spec)
    ok, skipped = placements(spec)
    if skipped:
        first = skipped[0]
        say(
            f"skipping {len(skipped)} of {len(ok) + len(skipped)} placements where no trial "
            f"can start, e.g. ({first['x']:g}, {first['y']:g}): {first['reason']}"
        )
    if not ok:
        raise InvalidInputError("no placement of the grid is possible; see the reason above")
    d.mkdir(parents=True, exist_ok=True)
    atomic_write_text(d / SPEC, json.dumps(spec.to_dict(), indent=1) + "\n")
    log = ResultsLog(d / RESULTS)
    done, torn = log.load()
    if torn:
        say(f"{log.path}: dropped a torn last line (an interrupted write)")
    seeds = trial_seeds(spec.seed, spec.n)
    total = len(ok) * len(seeds) * len(spec.users) * len(spec.arms)
    todo = list(_tasks(spec, ok, seeds, done))
    if len(todo) < total:
        say(f"resuming: {total - len(todo)} of {total} trials are already in {log.path}")
    bar = tqdm(total=len(todo), desc="sweep", unit="trial", disable=not progress, mininterval=1.0)
    try:
        with bar:
            for key, record in executor.run(todo):
                label, user, x, y, _ = key = cast(Key, key)
                line = {"sct": label, "user": user, "x": x, "y": y, **record}
                log.append(line)
                done[key] = line
                bar.update(1)
    except KeyboardInterrupt:
        say(f"interrupted: the finished trials are in {log.path}; the same command resumes")
        raise
    summary = summarize_sweep(spec, ok, skipped, seeds, done)
    from sct_sim.trials.maps import render_maps  # matplotlib only once there is a map to draw

    files = [(d / "summary.json", (json.dumps(summary, indent=1) + "\n").encode()),
             (d / "summary.csv", summary_csv(summary))]  # fmt: skip
    files += [(d / name, png) for name, png in render_maps(summary).items()]
    for path in atomic_write_many(files):
        say(f"wrote {path}")
    return summary


# -------------------------------------------------------------------------- summary
def summarize_sweep(
    spec: SweepSpec,
    ok: list[tuple[float, float]],
    skipped: list[dict[str, Any]],
    seeds: list[int],
    done: dict[Key, dict[str, Any]],
) -> dict[str, Any]:
    """The sweep's summary: one record per (sct, user, x, y) cell with ``n``, ``successes``,
    ``success_rate``, its Wilson 95 % interval ``ci95``, failures by reason and, for SCT cells
    with a baseline, ``baseline_success_rate``; totals per (sct, user) pooled over the cells;
    the skipped placements."""
    cells, totals = [], []
    rates: dict[tuple[str | None, str, float, float], float] = {}
    for arm in spec.arms:
        label = sct_label(arm)
        for user in spec.users:
            pooled = []
            for x, y in ok:
                recs = [done[key] for s in seeds if (key := (label, user, x, y, s)) in done]
                if not recs:
                    continue
                pooled += recs
                cell = {"sct": label, "user": user, "x": x, "y": y,
                        **summarize(recs, failure_reasons(spec.scenario))}
                rates[(label, user, x, y)] = cell["success_rate"]
                if label is not None and (None, user, x, y) in rates:
                    cell["baseline_success_rate"] = rates[(None, user, x, y)]
                cells.append(cell)
            if pooled:
                k, n = sum(r["success"] for r in pooled), len(pooled)
                totals.append({"sct": label, "user": user, "cells": len(pooled) // len(seeds),
                               "n": n, "successes": k, "success_rate": k / n,
                               "ci95": list(wilson_interval(k, n))})  # fmt: skip
    cfg = spec.to_dict()
    cfg["training_xy"] = {sct_label(p): training_xy(p) for p in spec.scts}
    table = placement_checker(spec.scenario).table
    cfg["table"] = {"x": list(table.x), "y": list(table.y)}
    return {"config": cfg, "cells": cells, "totals": totals, "skipped": skipped}


def training_xy(path: str) -> list[float] | None:
    """Where the SCT's demonstrations had the object: its scene's placement (None if the SCT
    names no known scene, or was learned at several placements: a task-parameterised one)."""
    import mujoco

    from sct_sim.sim.placement import default_object_xy

    sct = SharedControlTemplate.load(path)
    if any(st.frames for st in sct.learned_states):
        return None
    scene = sct.scene
    try:
        sc = get_scenario(scene)
    except InvalidInputError:
        return None
    return list(default_object_xy(mujoco.MjModel.from_xml_path(str(sc.path))))


SUMMARY_FIELDS = ("sct", "user", "x", "y", "n", "successes", "success_rate", "ci95_low",
                  "ci95_high", "baseline_success_rate")  # fmt: skip


def summary_csv(summary: dict[str, Any]) -> bytes:
    """One row per cell."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for c in summary["cells"]:
        w.writerow({**c, "sct": c["sct"] or "none", "ci95_low": c["ci95"][0],
                    "ci95_high": c["ci95"][1]})  # fmt: skip
    return buf.getvalue().encode()


def format_summary(summary: dict[str, Any]) -> str:
    """The printed table: per SCT (or baseline) and pilot, successes pooled over the cells
    with the Wilson 95 % interval, and how many cells the SCT wins or loses against the
    baseline by more than their intervals allow (the intervals do not overlap)."""
    by_cell = {(c["sct"], c["user"], c["x"], c["y"]): c for c in summary["cells"]}
    lines = [f"{'SCT':<34} {'user':<14} {'cells':>5} {'success':>14} {'Wilson 95% CI':>16}"
             f" {'better':>6} {'worse':>6}"]  # fmt: skip
    for t in summary["totals"]:
        better = worse = "-"
        if t["sct"] is not None:
            b = w = 0
            for (s, u, x, y), c in by_cell.items():
                base = by_cell.get((None, u, x, y))
                if s != t["sct"] or u != t["user"] or base is None:
                    continue
                b += c["ci95"][0] > base["ci95"][1]
                w += c["ci95"][1] < base["ci95"][0]
            better, worse = str(b), str(w)
        lo, hi = t["ci95"]
        name = "none (baseline)" if t["sct"] is None else t["sct"]
        lines.append(
            f"{name:<34} {t['user']:<14} {t['cells']:>5} "
            f"{t['successes']:>6}/{t['n']:<4} {t['success_rate']:>4.0%}"
            f" {lo:>7.1%} - {hi:<6.1%} {better:>6} {worse:>6}"
        )
    if summary["skipped"]:
        lines.append(f"({len(summary['skipped'])} placements skipped: see summary.json)")
    return "\n".join(lines)


__all__ = [
    "MAX_AXIS_POINTS",
    "MAX_SWEEP_TRIALS",
    "ResultsLog",
    "SweepSpec",
    "check_out_dir",
    "format_summary",
    "grid_points",
    "placements",
    "run_sweep",
    "summarize_sweep",
]
