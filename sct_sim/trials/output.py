"""What a run of trials writes: the printed table, JSON, CSV and a PNG figure.

Files are written atomically (:mod:`sct_sim.fileio`); a run with several outputs checks them
all before the trials start (:func:`check_outputs`) and writes all of them or none
(:func:`write_outputs`).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.fileio import atomic_write_bytes, atomic_write_many, check_writable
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
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _head(path: Path, size: int) -> bytes:
    with path.open("rb") as f:
        return f.read(size)


def is_results_json(path: Path) -> bool:
    """True if ``path`` holds a trials results document (``config``, ``summary``, ``trials``)."""
    if path.stat().st_size > 512 * 1024 * 1024:
        return False
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(doc, dict) and {"config", "summary", "trials"} <= doc.keys()


def is_results_csv(path: Path) -> bool:
    """True if ``path`` starts with the header of :func:`csv_bytes`."""
    return _head(path, 4096).split(b"\n", 1)[0] == ",".join(CSV_FIELDS).encode()


def is_png(path: Path) -> bool:
    """True if ``path`` is a PNG file."""
    return _head(path, 8) == PNG_MAGIC


def check_output(path: str | Path, is_kind, kind: str) -> Path:
    """Check that ``path`` can be written and, if it exists, holds a file of its kind (so an
    SCT or a demo file is never overwritten by a result); returns it.

    Raises:
        InvalidInputError: Naming the path and what is wrong.
    """
    p = check_writable(path)
    if p.exists() and not is_kind(p):
        raise InvalidInputError(f"{p}: refusing to replace a file that is not {kind}")
    return p


#: Output kinds of ``sct-sim trials``: (check of an existing file, its description, renderer).
OUTPUT_KINDS = {
    "json": (is_results_json, "a trials results JSON file", json_bytes),
    "csv": (is_results_csv, "a trials results CSV file", csv_bytes),
    "png": (is_png, "a PNG image", plot_png),
}


def check_outputs(outputs: dict[str, str | Path | None]) -> dict[str, Path]:
    """Check the requested outputs (kind -> path or None) before the trials start.

    Raises:
        InvalidInputError: On an unusable path, one that would replace a file of another
            kind, or the same path given twice.
    """
    chosen = {k: Path(p) for k, p in outputs.items() if p}
    resolved = [p.resolve() for p in chosen.values()]
    if len(set(resolved)) < len(resolved):
        raise InvalidInputError(
            f"the same output path is given twice: {sorted(map(str, chosen.values()))}"
        )
    for kind, p in chosen.items():
        is_kind, what, _ = OUTPUT_KINDS[kind]
        check_output(p, is_kind, what)
    return chosen


def write_outputs(results: dict[str, Any], outputs: dict[str, Path]) -> list[Path]:
    """Render every output first, then write them all or none."""
    items = [(p, OUTPUT_KINDS[kind][2](results)) for kind, p in outputs.items()]
    return atomic_write_many(items)


__all__ = [
    "CSV_FIELDS",
    "check_output",
    "check_outputs",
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
