"""A trial's episode, kept tick by tick (docs/design.md §7.5): ``sct-sim trials --record``,
``--video`` and ``--plot-episodes``.

An episode file is a demonstration file (:mod:`sct_sim.demos`) holding one demonstration of
``source`` ``"trial"``: per tick the full MuJoCo state, the joystick command, the target the
controller was asked for, the SCT state (``phase``, named by the SCT's states; without an SCT
``open`` / ``closed``); its ``meta["episode"]`` has the trial's configuration, record (the
outcome) and the SCT it ran. So it plays back (``sct-sim playback``), exports
(``sct-sim export``) and learns like demonstrations. Beside them, ``tube{j}.rings`` (N, M, 3)
holds the j-th tube the trial drove in, as placed in the world when its state was entered
(``meta["episode"]["tubes"][j]`` names the state and the time), for the episode plot.

Recording only observes: it reads the simulation after each tick and never writes to it, so a
trial's record is the same with and without it (tests/test_episodes.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.demos import DemoSet
from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.fileio import atomic_write_many, npz_bytes
from sct_sim.resources import shown_path
from sct_sim.sct import DirectTeleop, Runtime
from sct_sim.sim import SimUnstable
from sct_sim.sim.recording import MOUTH_SITE, DemoRecorder
from sct_sim.sim.simulation import Simulation
from sct_sim.trials.drink_judge import DrinkJudge, DrinkSample
from sct_sim.trials.judge import Outcome, OutcomeJudge, Sample

#: Vertices per ring of a stored tube (enough for its outline in a plot).
TUBE_RING = 16
#: The states of a trial without an SCT: the gripper's.
DIRECT_STATES = ("open", "closed")


def episode_name(index: int, record: dict[str, Any]) -> str:
    """A trial's file name without extension: its index, seed and outcome."""
    return f"trial{index:04d}_seed{record['seed']}_{record['reason']}"


@dataclass
class Episode:
    """One recorded trial: the demonstration file's contents and the tubes it drove in."""

    demos: DemoSet
    tubes: list[np.ndarray] = field(default_factory=list)

    @property
    def info(self) -> dict[str, Any]:
        """``meta["episode"]``: ``config``, ``record``, ``sct`` and ``tubes``."""
        assert self.demos.episode is not None
        return self.demos.episode

    def npz(self) -> bytes:
        """The episode file's bytes."""
        arrays = self.demos.arrays()
        for j, rings in enumerate(self.tubes):
            arrays[f"tube{j}.rings"] = rings
        return npz_bytes(arrays)

    @classmethod
    def load(cls, path: str | Path) -> Episode:
        """Load a file written by ``sct-sim trials --record``.

        Raises:
            FileFormatError: Not a demonstration file, or not a trial's (no episode record),
                or a damaged tube.
        """
        demos = DemoSet.load(path)
        info = demos.episode
        if demos.source != "trial" or info is None or len(demos.demos) != 1:
            raise FileFormatError(f"{path}: a demonstration file, not a recorded trial")
        config, record = info.get("config"), info.get("record")
        limit = config.get("time_limit_s") if isinstance(config, dict) else None
        if not (isinstance(limit, int | float) and not isinstance(limit, bool) and limit > 0):
            raise FileFormatError(f"{path}: meta 'episode.config.time_limit_s' must be a "
                                  f"number > 0, got {limit!r:.40}")
        if not (isinstance(record, dict) and isinstance(record.get("reason"), str)
                and isinstance(record.get("time_s"), int | float)):
            raise FileFormatError(f"{path}: meta 'episode.record' must hold the trial's "
                                  "'reason' and 'time_s'")
        tubes_meta = info.get("tubes", [])
        if not isinstance(tubes_meta, list) or not all(
                isinstance(t, dict) and isinstance(t.get("state"), str) for t in tubes_meta):
            raise FileFormatError(f"{path}: meta 'episode.tubes' must be a list of states")
        tubes = []
        with np.load(path, allow_pickle=False) as npz:
            for j in range(len(tubes_meta)):
                key = f"tube{j}.rings"
                rings = npz[key] if key in npz.files else None
                if (rings is None or rings.ndim != 3 or rings.shape[2] != 3
                        or rings.dtype.kind != "f" or not np.all(np.isfinite(rings))):
                    raise FileFormatError(f"{path}: '{key}' missing or not (N, M, 3) finite")
                tubes.append(rings)
        return cls(demos, tubes)


def _rings(cylinder: Any) -> np.ndarray:
    """(N, TUBE_RING, 3) points on a cylinder's sections (its mesh without the caps)."""
    vertices = np.asarray(cylinder.to_trimesh(n_around=TUBE_RING).vertices)
    return vertices[:-2].reshape(len(cylinder.centers), TUBE_RING, 3)


class EpisodeRecorder:
    """Keeps one trial's episode (a :class:`~sct_sim.trials.runner.TickObserver`)."""

    def __init__(self, meta: dict[str, Any]) -> None:
        self.meta = meta
        self.episode: Episode | None = None

    def start(self, sim: Simulation, ctl: Runtime | DirectTeleop) -> None:
        self.sim, self.ctl = sim, ctl
        self.sites = (MOUTH_SITE,) if sim.scenario.task == "drink" else ()
        self.recorder = DemoRecorder(sim, site_names=self.sites)
        self.names = (tuple(s.name for s in ctl.sct.states) if isinstance(ctl, Runtime)
                      else DIRECT_STATES)
        self.tubes: list[np.ndarray] = []
        self.tube_meta: list[dict[str, Any]] = []
        self._constraint: Any = None
        self._see_tube()

    def _see_tube(self) -> None:
        ctl = self.ctl
        if isinstance(ctl, Runtime) and ctl.constraint is not None \
                and ctl.constraint is not self._constraint:
            self._constraint = ctl.constraint
            self.tubes.append(_rings(ctl.constraint))
            self.tube_meta.append({"state": ctl.state.name, "time_s": round(self.sim.time, 6)})

    def tick(self, u: np.ndarray) -> None:
        ctl, sim = self.ctl, self.sim
        assert sim.last_command is not None  # the tick stepped the simulation
        pos, quat, opening = sim.last_command
        if isinstance(ctl, Runtime):
            phase, correcting = ctl.state_index, ctl.correction is not None
        else:
            phase, correcting = DIRECT_STATES.index(ctl.state_name), False
        self.recorder.record(pos, quat, 1.0 - opening, np.asarray(u, dtype=float), phase,
                             correcting)
        self._see_tube()

    def finish(self, record: dict[str, Any]) -> None:
        sct = getattr(self.ctl, "sct", None)
        info = {**self.meta, "record": record, "tubes": self.tube_meta,
                "sct": None if sct is None else {"name": sct.name, "states": list(self.names)}}
        demos = DemoSet([self.recorder.finish()], scene=self.sim.scenario.name, source="trial",
                        state_names=self.names, site_names=self.sites,
                        episode=json.loads(json.dumps(info)))
        self.episode = Episode(demos, self.tubes)


@dataclass(frozen=True)
class EpisodeOutputs:
    """Where a trial's episode goes (folders; None: not asked) and its index in the run.

    The folders are checked by the command (:func:`sct_sim.fileio.check_output_dir`) before
    any trial; each trial's files are written all or none when it ends.
    """

    record_dir: str | None = None
    video_dir: str | None = None
    plot_dir: str | None = None
    index: int = 0

    def __bool__(self) -> bool:
        return any((self.record_dir, self.video_dir, self.plot_dir))


class EpisodeWriter:
    """The observer of ``--record``, ``--video`` and ``--plot-episodes``: records, films and
    plots one trial and writes its files when it ends."""

    def __init__(self, outputs: EpisodeOutputs, meta: dict[str, Any]) -> None:
        self.outputs = outputs
        self.recorder = EpisodeRecorder(meta) if outputs.record_dir or outputs.plot_dir else None
        self.video: Any = None

    def start(self, sim: Simulation, ctl: Runtime | DirectTeleop) -> None:
        if self.recorder is not None:
            self.recorder.start(sim, ctl)
        if self.outputs.video_dir:
            from sct_sim.sim.video import VideoRecorder

            self.video = VideoRecorder(sim)
            self.video.frame()

    def tick(self, u: np.ndarray) -> None:
        if self.recorder is not None:
            self.recorder.tick(u)
        if self.video is not None:
            self.video.tick()

    def finish(self, record: dict[str, Any]) -> None:
        out, name = self.outputs, episode_name(self.outputs.index, record)
        files: list[tuple[Path, bytes]] = []
        if self.recorder is not None:
            self.recorder.finish(record)
            episode = self.recorder.episode
            assert episode is not None
            if out.record_dir:
                files.append((Path(out.record_dir) / f"{name}.npz", episode.npz()))
            if out.plot_dir:
                from sct_sim.trials.episode_plot import episode_png

                files.append((Path(out.plot_dir) / f"{name}.png", episode_png(episode)))
        if self.video is not None:
            files.append((Path(out.video_dir or ".") / f"{name}.mp4", self.video.finish()))
            self.video = None
        atomic_write_many(files)


def trial_meta(config: Any) -> dict[str, Any]:
    """The configuration part of an episode's record (the SCT file as results name it)."""
    return {"config": {
        "scenario": config.scenario, "user": config.user,
        "sct": shown_path(config.sct) if config.sct is not None else "none",
        "time_limit_s": config.time_limit,
        "object_xy": None if config.object_xy is None else list(config.object_xy),
    }}


def replay_outcome(sim: Simulation, episode: Episode) -> Outcome:
    """Re-execute an episode's recorded targets from its first state through the controller
    and physics, judge every tick as the trial did, and return the outcome the replay reaches
    (the trial's own, when the physics is the recording's: MuJoCo and the controller are
    deterministic).
    """
    demo, info = episode.demos.demos[0], episode.info
    limit = float(info["config"]["time_limit_s"])
    if demo.mj_state.shape[1] != sim.state_size:
        raise InvalidInputError(f"the episode's states have {demo.mj_state.shape[1]} values, "
                                f"the scenario {sim.scenario.name!r} needs {sim.state_size}")
    drink = sim.scenario.task == "drink"
    judge: DrinkJudge | OutcomeJudge = (DrinkJudge(time_limit=limit) if drink
                                         else OutcomeJudge(time_limit=limit))
    sim.set_state(demo.mj_state[0])
    for k in range(1, len(demo)):
        try:
            sim.step(demo.target_pos[k], demo.target_quat[k], float(1.0 - demo.gripper[k]))
        except SimUnstable:
            return judge.unstable(sim.time)
        finger_table = sim.contacts().finger_table
        if isinstance(judge, DrinkJudge):
            outcome = judge.update(DrinkSample(
                sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(),
                float(sim.rim_distance(MOUTH_SITE)), float(sim.person_force()), finger_table))
        else:
            c = sim.contacts()
            outcome = judge.update(Sample(sim.time, sim.lift_height(), c.grasped,
                                          sim.tilt_deg(), finger_table))
        if outcome is not None:
            return outcome
    return Outcome(False, "unfinished", sim.time)


__all__ = [
    "DIRECT_STATES",
    "Episode",
    "EpisodeOutputs",
    "EpisodeRecorder",
    "EpisodeWriter",
    "episode_name",
    "replay_outcome",
    "trial_meta",
]
