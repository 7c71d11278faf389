"""What a run of trials writes: the printed table, JSON, CSV and a PNG figure.

Files are written atomically (:mod:`sct_sim.fileio`); a run with several outputs checks them
all before the trials start (:func:`sct_sim.fileio.check_outputs` with the kinds of
:data:`OUTPUT_KINDS`) and writes all of them or none (:func:`write_outputs`).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.fileio import PNG_FILE, atomic_write_bytes, atomic_write_many, csv_kind, json_kind
from sct_sim.resources import shown_path
from sct_sim.trials.judge import FAILURE_REASONS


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


def json_bytes(results: dict[str, Any]) -> bytes:
    """The results as a JSON document."""
    return (json.dumps(results, indent=1) + "\n").encode()


def csv_bytes(results: dict[str, Any]) -> bytes:
    """One row per trial, with the header :data:`CSV_FIELDS`."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for t in results["trials"]:
        row = {k: t[k] for k in CSV_FIELDS if k in t}
        row["object_x"], row["object_y"] = t["object_xy"]
        writer.writerow(row)
    return buf.getvalue().encode()


def write_json(results: dict[str, Any], path: str | Path) -> Path:
    """Write the results as JSON, atomically."""
    return atomic_write_bytes(path, json_bytes(results))


def write_csv(results: dict[str, Any], path: str | Path) -> Path:
    """One row per trial, atomically."""
    return atomic_write_bytes(path, csv_bytes(results))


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
    """Write :func:`plot_png` to ``path``, atomically."""
    return atomic_write_bytes(path, plot_png(results))


def plot_png(results: dict[str, Any]) -> bytes:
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
    return buf.getvalue()


# ----------------------------------------------------------------------- output files
#: Output kinds of ``sct-sim trials``: (what an existing file must be to be replaced, renderer).
OUTPUT_KINDS = {
    "json": (
        json_kind(
            "a trials results JSON file",
            lambda d: isinstance(d, dict) and {"config", "summary", "trials"} <= d.keys(),
        ),
        json_bytes,
    ),
    "csv": (csv_kind("a trials results CSV file", CSV_FIELDS), csv_bytes),
    "png": (PNG_FILE, plot_png),
}


def write_outputs(results: dict[str, Any], outputs: dict[str, str | Path | None]) -> list[Path]:
    """Render every output asked for (kind -> path, or None) first, then write them all or
    none."""
    items = [(p, OUTPUT_KINDS[kind][1](results)) for kind, p in outputs.items() if p is not None]
    return atomic_write_many(items)


__all__ = [
    "CSV_FIELDS",
    "OUTPUT_KINDS",
    "csv_bytes",
    "format_table",
    "json_bytes",
    "plot_png",
    "plot_results",
    "shown_path",
    "write_csv",
    "write_json",
    "write_outputs",
]
