"""Success maps of a sweep: heatmaps over the table of the success rate per SCT and pilot, the
baseline's, and their difference (matplotlib, Agg).

Seen from above with the chair behind the bottom edge: up is +x (away from the user), left is
+y. Each cell is one grid placement; grey cells are placements that were skipped. The table
top is outlined and the SCT's training placement (its scene's object position) is a star.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

#: Colour maps: a sequential one for rates, a diverging one (blue: SCT better) for differences.
RATE_CMAP = "viridis"
DIFF_CMAP = "RdBu"
#: Cells annotated with their value when the grid has at most this many.
ANNOTATE_MAX_CELLS = 150


def _edges(values: list[float]) -> np.ndarray:
    """Cell edges around sorted centres (half-way between neighbours)."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.025, v[0] + 0.025])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _grid(summary: dict[str, Any], value) -> np.ndarray:
    """A (len(xs), len(ys)) array of ``value(sct, user, x, y)`` (NaN where None)."""
    xs, ys = summary["config"]["xs"], summary["config"]["ys"]
    out = np.full((len(xs), len(ys)), np.nan)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            v = value(x, y)
            if v is not None:
                out[i, j] = v
    return out


def _figure(summary, values: np.ndarray, title: str, diff: bool, training) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    cfg = summary["config"]
    xs, ys = cfg["xs"], cfg["ys"]
    cmap = plt.get_cmap(DIFF_CMAP if diff else RATE_CMAP).with_extremes(bad="0.85")
    fig, ax = plt.subplots(figsize=(5.2, 4.6))
    # Horizontal axis: y (left is +y, so the axis is inverted); vertical axis: x.
    mesh = ax.pcolormesh(
        _edges(ys), _edges(xs), np.ma.masked_invalid(values), cmap=cmap,
        vmin=-1.0 if diff else 0.0, vmax=1.0, shading="flat",
    )  # fmt: skip
    if values.size <= ANNOTATE_MAX_CELLS:
        for i, x in enumerate(xs):
            for j, y in enumerate(ys):
                if np.isfinite(values[i, j]):
                    v = values[i, j]
                    text = f"{v:+.0%}" if diff else f"{v:.0%}"
                    dark = abs(v) > 0.6 if diff else v < 0.5
                    ax.text(y, x, text, ha="center", va="center", fontsize=7,
                            color="w" if dark else "k")  # fmt: skip
    tx, ty = cfg["table"]["x"], cfg["table"]["y"]
    ax.add_patch(Rectangle((ty[0], tx[0]), ty[1] - ty[0], tx[1] - tx[0], fill=False,
                           edgecolor="saddlebrown", linewidth=2, label="table top"))  # fmt: skip
    if training is not None:
        ax.plot(training[1], training[0], marker="*", markersize=12, color="gold",
                markeredgecolor="k", linestyle="none", label="training placement")  # fmt: skip
    ax.set_xlim(ty[1] + 0.03, ty[0] - 0.03)
    ax.set_ylim(tx[0] - 0.03, tx[1] + 0.03)
    ax.set_aspect("equal")
    ax.set_xlabel("y, m (left is +y)")
    ax.set_ylabel("x, m (forward, away from the chair)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    label = "success rate, SCT − baseline" if diff else "success rate"
    fig.colorbar(mesh, ax=ax, label=label, shrink=0.85)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def map_names(summary: dict[str, Any]) -> dict[str | None, str]:
    """File stem per SCT label (None: ``baseline``); SCTs with the same file name in different
    folders get a number."""
    names: dict[str | None, str] = {None: "baseline"}
    for label in summary["config"]["scts"]:
        stem, k = Path(label).stem, 2
        name = stem
        while name in names.values():
            name, k = f"{stem}-{k}", k + 1
        names[label] = name
    return names


def render_maps(summary: dict[str, Any]) -> dict[str, bytes]:
    """The PNGs of a sweep by file name: ``<sct>_<user>.png`` (the SCT's success rate),
    ``baseline_<user>.png``, ``<sct>_<user>_diff.png`` (SCT − baseline)."""
    cfg = summary["config"]
    rate = {(c["sct"], c["user"], c["x"], c["y"]): c["success_rate"] for c in summary["cells"]}
    n = cfg["n"]
    names = map_names(summary)
    out: dict[str, bytes] = {}
    for user in cfg["users"]:
        base = _grid(summary, lambda x, y, u=user: rate.get((None, u, x, y)))
        if cfg["baseline"]:
            out[f"baseline_{user}.png"] = _figure(
                summary, base, f"no SCT (direct teleop) · {user} · n={n}/cell", False, None
            )
        for label in cfg["scts"]:
            grid = _grid(summary, lambda x, y, s=label, u=user: rate.get((s, u, x, y)))
            training = cfg["training_xy"].get(label)
            out[f"{names[label]}_{user}.png"] = _figure(
                summary, grid, f"{Path(label).name} · {user} · n={n}/cell", False, training
            )
            if cfg["baseline"]:
                out[f"{names[label]}_{user}_diff.png"] = _figure(
                    summary, grid - base, f"{Path(label).name} − no SCT · {user}", True, training
                )
    return out


__all__ = ["DIFF_CMAP", "RATE_CMAP", "map_names", "render_maps"]
