"""Demonstrations and trial episodes as datasets other tools read (docs/design.md §7.6).

robomimic's HDF5 layout (also robosuite's): one group per demonstration under ``data``, each
with ``num_samples`` transitions t = 0 … N − 1 of a demonstration of N + 1 samples:

================== ========= ================================================================
dataset            shape     meaning
================== ========= ================================================================
``states``         (N, S)    MuJoCo's full state at sample t (``Simulation.state()``): setting
                             it reproduces ``obs/tcp_pos[t]`` bit for bit
``actions``        (N, 8)    what the controller was asked at the step from t to t + 1: TCP
                             target position (3), orientation (wxyz, 4), gripper (0 open, 1
                             closed)
``rewards``        (N,)      sparse: 1 at the last step of a success (a demonstration counts as
                             one; a trial episode as its judge decided), else 0
``dones``          (N,)      1 at the last step
``interventions``  (N,)      1 where the step was spent in correction mode, else 0
``obs/<key>``      (N, …)    the demonstration's fields at sample t: ``tcp_pos``, ``tcp_quat``
                             (wxyz), ``opening``, ``qpos``, ``object_pose``, ``command`` (the
                             joystick), ``phase`` (SCT state index), ``site_pos`` if recorded
``next_obs/<key>`` (N, …)    the same at sample t + 1
================== ========= ================================================================

``data.attrs["total"]`` is the sum of ``num_samples``; ``data.attrs["env_args"]`` a JSON
record of what the data was recorded on (scene, controller, rates, the SCT if any), made by the
caller; ``mask/train`` and ``mask/valid`` name the demonstrations of a seeded split.

LeRobot's format (parquet and MP4 through the ``lerobot`` package) is not written: that
package pulls in PyTorch, about 1 GB, for a file format (README, *Files*).
"""

from __future__ import annotations

import io
import json
from typing import Any

import numpy as np

from sct_sim.demos import Demo, DemoSet
from sct_sim.errors import InvalidInputError
from sct_sim.fileio import FileKind, read_head

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
#: What an HDF5 output may replace (:func:`sct_sim.fileio.check_outputs`).
HDF5_FILE = FileKind("an HDF5 file", lambda p: read_head(p, 8) == HDF5_MAGIC)
#: The demonstration fields stored as observations.
OBS_KEYS = ("tcp_pos", "tcp_quat", "opening", "qpos", "object_pose", "command", "phase")


def split(n: int, valid_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Indices of a seeded train / valid split of ``n`` demonstrations: round(fraction · n)
    valid ones, at least one when the fraction is > 0 and n ≥ 2, never all of them."""
    if not 0.0 <= valid_fraction < 1.0:
        raise InvalidInputError(f"valid fraction: expected a number in [0, 1), got "
                                f"{valid_fraction}")
    k = round(valid_fraction * n)
    if valid_fraction > 0 and n >= 2:
        k = max(k, 1)
    k = min(k, n - 1)
    order = np.random.default_rng(seed).permutation(n)
    valid = sorted(int(i) for i in order[:k])
    return [i for i in range(n) if i not in valid], valid


#: gzip level of every dataset: level 4 stores the shipped demonstrations in about a third of
#: the space (the MuJoCo states compress well) for a fraction of a second.
GZIP_LEVEL = 4


def _put(group: Any, name: str, data: np.ndarray) -> None:
    group.create_dataset(name, data=data, compression="gzip", compression_opts=GZIP_LEVEL)


def _write_demo(group: Any, demo: Demo, success: bool) -> int:
    n = len(demo) - 1
    group.attrs["num_samples"] = n
    _put(group, "states", demo.mj_state[:n])
    actions = np.concatenate([demo.target_pos, demo.target_quat, demo.gripper[:, None]], axis=1)
    _put(group, "actions", actions[1:])
    last = np.zeros(n)
    last[-1] = 1.0
    _put(group, "rewards", last if success else np.zeros(n))
    _put(group, "dones", last.astype(np.int64))
    _put(group, "interventions", demo.correcting[1:].astype(np.int64))
    keys = [*OBS_KEYS, *(["site_pos"] if demo.site_pos.shape[1] else [])]
    for name, rows in (("obs", slice(0, n)), ("next_obs", slice(1, n + 1))):
        obs = group.create_group(name)
        for key in keys:
            _put(obs, key, getattr(demo, key)[rows])
    return n


def robomimic_bytes(
    demo_set: DemoSet,
    env_args: dict[str, Any],
    valid_fraction: float = 0.1,
    seed: int = 0,
    success: list[bool] | None = None,
) -> bytes:
    """The demonstrations as a robomimic HDF5 file (the layout above), in memory, for an
    atomic write.

    Args:
        demo_set: The demonstrations (each at least 2 samples, which the set guarantees).
        env_args: JSON-serialisable record of the scene, controller, rates and SCT.
        valid_fraction, seed: The split of :func:`split`.
        success: Per demonstration, whether it ended in success (default: all).
    """
    import h5py  # only here: the other commands do not pay for it

    demo_set.validate()
    n = len(demo_set.demos)
    success = [True] * n if success is None else success
    if len(success) != n:
        raise InvalidInputError(f"success: expected {n} values, got {len(success)}")
    train, valid = split(n, valid_fraction, seed)
    buf = io.BytesIO()
    # HDF5 1.10's object headers: an attribute may exceed 64 kB (an SCT in env_args).
    with h5py.File(buf, "w", libver=("v110", "latest")) as f:
        data = f.create_group("data")
        total = sum(_write_demo(data.create_group(f"demo_{i}"), demo, ok)
                    for i, (demo, ok) in enumerate(zip(demo_set.demos, success, strict=True)))
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps(env_args)
        mask = f.create_group("mask")
        for name, idx in (("train", train), ("valid", valid)):
            mask.create_dataset(name, data=np.array([f"demo_{i}" for i in idx], dtype="S"))
    return buf.getvalue()


__all__ = ["HDF5_FILE", "OBS_KEYS", "robomimic_bytes", "split"]
