"""Trial episodes (``sct-sim trials --record / --video / --plot-episodes``): they do not change
the trials, they replay to the same outcome, they export like demonstrations, and their
output folders follow the output rule."""

import io
import os
import subprocess
import sys

import h5py
import mujoco
import numpy as np
import pytest

from sct_sim import cli
from sct_sim.datasets import robomimic_bytes
from sct_sim.demos import DemoSet
from sct_sim.fileio import PNG_MAGIC
from sct_sim.sim import load_scenario
from sct_sim.sim.recording import playback_targets
from sct_sim.trials import TrialConfig, TrialRunner, run_trials
from sct_sim.trials.episodes import (
    Episode,
    EpisodeOutputs,
    EpisodeWriter,
    replay_outcome,
    trial_meta,
)

CONFIG = TrialConfig(scenario="cup-edge", user="expert")


@pytest.fixture(scope="module")
def runner():
    return TrialRunner(CONFIG)


@pytest.fixture(scope="module")
def recorded(runner, tmp_path_factory):
    """One whole trial, recorded and plotted; its record, and the folder."""
    out = tmp_path_factory.mktemp("episodes")
    writer = EpisodeWriter(EpisodeOutputs(record_dir=str(out), plot_dir=str(out), index=7),
                           trial_meta(CONFIG))
    return runner.run(21, observer=writer), out


def test_recording_does_not_change_the_trial(runner, recorded):
    record, _ = recorded
    assert runner.run(21) == record


def test_files_are_named_by_index_seed_and_outcome(recorded):
    record, out = recorded
    stem = f"trial0007_seed21_{record['reason']}"
    assert sorted(p.name for p in out.iterdir()) == [f"{stem}.npz", f"{stem}.png"]
    assert (out / f"{stem}.png").read_bytes()[:8] == PNG_MAGIC


def test_the_episode_is_a_demonstration_that_replays_to_the_same_outcome(recorded):
    record, out = recorded
    path = next(out.glob("*.npz"))
    demos = DemoSet.load(path)  # what playback, export and learn read
    assert demos.source == "trial" and demos.state_names == ("approach", "lift")
    demo = demos.demos[0]
    assert demo.time[-1] == pytest.approx(record["time_s"])
    assert demo.phase[0] == 0 and demo.phase[-1] == 1  # the SCT state per tick
    assert np.abs(demo.command).max() > 0.5  # the pilot's commands, not the scripted zeros
    sim = load_scenario("cup-edge")
    assert playback_targets(sim, demo).max_deviation == 0.0
    episode = Episode.load(path)
    outcome = replay_outcome(sim, episode)
    assert (outcome.reason, round(outcome.time, 6)) == (record["reason"], record["time_s"])
    assert episode.info["record"] == record and episode.info["config"]["user"] == "expert"
    # the tubes it drove in, as placed: the approach tube ends at the object's grasp
    assert [t["state"] for t in episode.info["tubes"]] == ["approach", "lift"]
    grasp_end = episode.tubes[0][-1].mean(axis=0)
    assert np.linalg.norm(grasp_end[:2] - demo.object_pose[0, :2]) < 0.03


def test_an_episode_exports_with_its_outcome_as_reward(recorded):
    record, out = recorded
    demos = DemoSet.load(next(out.glob("*.npz")))
    data = robomimic_bytes(demos, {"env_name": demos.scene}, success=[record["success"]])
    with h5py.File(io.BytesIO(data)) as f:
        rewards = f["data/demo_0/rewards"][()]
    assert rewards[-1] == float(record["success"]) and rewards[:-1].sum() == 0


def test_the_baseline_records_gripper_states(tmp_path):
    config = TrialConfig(scenario="cup-edge", user="novice", sct=None, time_limit=4.0)
    writer = EpisodeWriter(EpisodeOutputs(record_dir=str(tmp_path)), trial_meta(config))
    record = TrialRunner(config).run(2, observer=writer)
    episode = Episode.load(next(tmp_path.glob("*.npz")))
    assert episode.demos.state_names == ("open", "closed") and episode.tubes == []
    assert replay_outcome(load_scenario("cup-edge"), episode).reason == record["reason"]


@pytest.mark.slow
def test_run_trials_with_episodes_gives_the_same_records(tmp_path):
    config = TrialConfig(scenario="cup-edge", user="novice", time_limit=3.0)
    plain = run_trials(config, n=2, seed=3, progress=False)
    out = EpisodeOutputs(record_dir=str(tmp_path / "rec"), plot_dir=str(tmp_path / "rec"))
    kept = run_trials(config, n=2, seed=3, progress=False, episodes=out)
    assert kept == plain
    names = sorted(p.name for p in (tmp_path / "rec").glob("*.npz"))
    assert names == [f"trial{i:04d}_seed{t['seed']}_{t['reason']}.npz"
                     for i, t in enumerate(plain["trials"])]


@pytest.mark.slow
def test_filming_does_not_change_the_trial(tmp_path):
    import av

    config = TrialConfig(scenario="cup-edge", user="novice", time_limit=1.5)
    runner = TrialRunner(config)
    writer = EpisodeWriter(EpisodeOutputs(video_dir=str(tmp_path), index=3), trial_meta(config))
    filmed = runner.run(8, observer=writer)
    assert filmed == runner.run(8)
    (path,) = tmp_path.iterdir()
    assert path.name == f"trial0003_seed8_{filmed['reason']}.mp4"
    with av.open(str(path)) as f:
        frames = sum(1 for _ in f.decode(video=0))
    ticks = round(filmed["time_s"] / 0.01)
    assert frames == 1 + -(-ticks // 4)  # the reset, then every fourth of the ticks


@pytest.mark.slow
def test_video_shows_the_gripper_and_the_object(sim):
    """Segmentation through the video's own camera: the object's and the fingers' geoms are in
    the picture, at the start (the gripper far from the object) and at the grasp."""
    from sct_sim.sim.video import VideoRecorder

    sim.reset(seed=0)
    video = VideoRecorder(sim)
    seg = mujoco.Renderer(sim.model, 480, 640)
    seg.enable_segmentation_rendering()
    obj, fingers = set(sim.geom_ids("object")), set(sim.geom_ids("finger"))
    pos, quat = sim.tcp_pose()
    goal = sim.object_pose()[0] + np.array([0.0, 0.0, sim.scenario.grasp_height])
    for k in range(120):
        if k in (0, 119):
            video._aim()
            seg.update_scene(sim.data, camera=video.camera)
            ids = seg.render()
            geoms = ids[..., 0][ids[..., 1] == mujoco.mjtObj.mjOBJ_GEOM]
            seen = set(np.unique(geoms).tolist())
            assert seen & obj and seen & fingers, k
        sim.step(pos + (goal - pos) * min(1.0, k / 100), quat, False)
        video.tick()
    data = video.finish()
    seg.close()
    import av

    with av.open(io.BytesIO(data)) as f:
        frames = list(f.decode(video=0))
    assert len(frames) == 120 // video.every and (frames[0].width, frames[0].height) == (640, 480)


def test_output_folders_are_checked_before_any_trial(tmp_path, capsys):
    full = tmp_path / "full"
    full.mkdir()
    (full / "mine.txt").write_text("keep")
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for flag, path, why in (("--record", full, "not empty"), ("--plot-episodes", afile,
                                                               "not a folder")):
        assert cli.main(["trials", "--n", "1", flag, str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and why in err[0] and flag in err[0]
    assert (full / "mine.txt").read_text() == "keep" and afile.read_text() == "keep"
    assert sorted(p.name for p in full.iterdir()) == ["mine.txt"]


def test_video_without_offscreen_gl_says_how_to_get_one(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["MUJOCO_GL"] = "glfw"  # no display here: GLFW cannot make a context
    done = subprocess.run(
        [sys.executable, "-m", "sct_sim.cli", "trials", "--n", "1", "--video",
         str(tmp_path / "v")], env=env, capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "MUJOCO_GL=egl" in lines[0] and "libegl1" in lines[0]
    assert not (tmp_path / "v").exists()


@pytest.mark.slow
def test_trials_video_record_and_plots_from_the_command_line(tmp_path, capsys):
    """The real user path: every output on, two workers; the records equal a plain run's (in
    this process: outputs and worker processes change nothing)."""
    base = ["trials", "--n", "2", "--seed", "5", "--time-limit", "12"]
    assert cli.main([*base, "--workers", "1", "--out", str(tmp_path / "plain.json")]) == 0
    assert cli.main([*base, "--workers", "2", "--out", str(tmp_path / "kept.json"), "--record",
                     str(tmp_path / "e"), "--video", str(tmp_path / "e"), "--plot-episodes",
                     str(tmp_path / "e")]) == 0
    import json

    plain, kept = (json.loads((tmp_path / f).read_text()) for f in ("plain.json", "kept.json"))
    assert plain["trials"] == kept["trials"]
    for i, t in enumerate(kept["trials"]):
        stem = tmp_path / "e" / f"trial{i:04d}_seed{t['seed']}_{t['reason']}"
        for ext in (".npz", ".mp4", ".png"):
            assert stem.with_suffix(ext).stat().st_size > 0
        assert stem.with_suffix(".mp4").stat().st_size < 1_000_000
        assert cli.main(["playback", str(stem.with_suffix(".npz"))]) == 0
        assert f"recorded {t['reason']} at {t['time_s']:.2f} s, replayed {t['reason']} at " \
            f"{t['time_s']:.2f} s" in capsys.readouterr().out


@pytest.mark.slow
def test_a_drink_episode_replays_to_the_same_outcome(tmp_path):
    from sct_sim.resources import DRINK_SCT

    config = TrialConfig(scenario="drink", user="expert", sct=str(DRINK_SCT), time_limit=40.0)
    writer = EpisodeWriter(EpisodeOutputs(record_dir=str(tmp_path)), trial_meta(config))
    record = TrialRunner(config).run(4, observer=writer)
    episode = Episode.load(next(tmp_path.glob("*.npz")))
    assert episode.demos.site_names == ("mouth",)
    outcome = replay_outcome(load_scenario("drink"), episode)
    assert (outcome.reason, round(outcome.time, 6)) == (record["reason"], record["time_s"])


def test_a_damaged_episode_record_is_one_line(recorded, tmp_path, capsys):
    """An episode whose record lost its outcome is refused by playback in one line."""
    import json

    _, out = recorded
    with np.load(next(out.glob("*.npz")), allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"][()]))
    del meta["episode"]["record"]["reason"]
    arrays["meta"] = np.array(json.dumps(meta))
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    assert cli.main(["playback", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "episode.record" in err[0]
