"""The episode plot of one trial (``sct-sim trials --plot-episodes``): the TCP path inside the
tubes it drove in, seen from above (x, y) and from the side (x, z), and over time the
command's magnitude |u| and the SCT state.

A tube is drawn by its sections' rings projected onto the view's plane (a pale band: the
tube's silhouette) and its directrix; each is the tube as placed when its state was entered.
"""

from __future__ import annotations

import io

import numpy as np

from sct_sim.trials.episodes import Episode

#: One colour per SCT state index, the same in every panel.
_STATE_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _outline(rings: np.ndarray) -> list[np.ndarray]:
    """The two edges of a tube's silhouette in a plane, from its projected rings (N, M, 2):
    at each section the ring's farthest points on either side of the projected directrix.
    Sections where the directrix runs across the plane (no direction in it) are left out."""
    centers = rings.mean(axis=1)
    tangent = np.gradient(centers, axis=0)
    norm = np.linalg.norm(tangent, axis=1)
    keep = norm > 1e-3 * max(float(norm.max()), 1e-12)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1) / np.maximum(norm, 1e-12)[:, None]
    offset = np.einsum("nmk,nk->nm", rings - centers[:, None], normal)
    edges = [centers + offset.max(axis=1)[:, None] * normal,
             centers + offset.min(axis=1)[:, None] * normal]
    return [e[keep] for e in edges] if keep.sum() >= 2 else []


def episode_png(episode: Episode) -> bytes:
    """The four-panel figure as a PNG (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    demo, info = episode.demos.demos[0], episode.info
    names = episode.demos.state_names
    state_index = {n: i for i, n in enumerate(names)}
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), gridspec_kw={"height_ratios": [3, 2]})
    views = ((axes[0, 0], (0, 1), "top view", "y (m)"), (axes[0, 1], (0, 2), "side view",
                                                          "z (m)"))
    for ax, (a, b), title, ylabel in views:
        for rings, tube in zip(episode.tubes, info.get("tubes", []), strict=False):
            color = _STATE_COLORS[state_index.get(tube["state"], 0) % len(_STATE_COLORS)]
            sections = list(rings[:, :, [a, b]])
            ax.add_collection(PolyCollection(sections, facecolors=color, alpha=0.04,
                                             linewidths=0))
            centers = rings.mean(axis=1)
            ax.plot(centers[:, a], centers[:, b], "--", color=color, lw=0.8,
                    label=f"tube: {tube['state']}")
            for edge in _outline(rings[:, :, [a, b]]):
                ax.plot(edge[:, 0], edge[:, 1], "-", color=color, lw=0.6, alpha=0.6)
        for k in range(len(names)):
            idx = np.flatnonzero(demo.phase == k)
            if idx.size:
                ax.plot(demo.tcp_pos[idx, a], demo.tcp_pos[idx, b], ".", ms=1.5,
                        color=_STATE_COLORS[k % len(_STATE_COLORS)], label=f"TCP: {names[k]}")
        ax.plot(*demo.object_pose[0, [a, b]], "k*", ms=10, label="object at start")
        ax.set(title=title, xlabel="x (m)", ylabel=ylabel, aspect="equal")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper left")  # "best" costs a second
    t = demo.time - demo.time[0]
    axes[1, 0].plot(t, np.linalg.norm(demo.command, axis=1), lw=0.8)
    axes[1, 0].set(xlabel="time (s)", ylabel="|u| (command)", ylim=(0, 1.8), title="command")
    axes[1, 1].step(t, demo.phase, where="post")
    if demo.correcting.any():
        axes[1, 1].fill_between(t, -0.5, len(names) - 0.5, where=demo.correcting > 0,
                                color="tab:red", alpha=0.2, label="correction mode")
        axes[1, 1].legend(fontsize=7)
    axes[1, 1].set(xlabel="time (s)", yticks=range(len(names)), yticklabels=names,
                   ylim=(-0.5, len(names) - 0.5), title="SCT state")
    for ax in axes[1]:
        ax.grid(alpha=0.3)
    c, r = info["config"], info["record"]
    sct = "no SCT" if c["sct"] == "none" else c["sct"].rsplit("/", 1)[-1]
    fig.suptitle(f"{c['scenario']} · {c['user']} · {sct} · seed {r['seed']} · "
                 f"{r['reason']} at {r['time_s']:.2f} s")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


__all__ = ["episode_png"]
