"""Demonstration file format: exact round trip and one clear error for every kind of bad file."""

import json

import numpy as np
import pytest

from sct_sim.demos import Demo, DemoSet
from sct_sim.errors import FileFormatError, InvalidInputError


def make_demo(rng, t=20, nq=9, ns=30):
    quat = rng.normal(size=(t, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return Demo(
        time=np.arange(t) * 0.01,
        tcp_pos=rng.normal(size=(t, 3)),
        tcp_quat=quat,
        target_pos=rng.normal(size=(t, 3)),
        target_quat=quat,
        gripper=(np.arange(t) > t // 2).astype(float),
        opening=rng.uniform(0, 0.1, size=t),
        qpos=rng.normal(size=(t, nq)),
        object_pose=rng.normal(size=(t, 7)),
        command=rng.uniform(-1, 1, size=(t, 3)),
        phase=(np.arange(t) > t // 2).astype(int),
        mj_state=rng.normal(size=(t, ns)),
    )


@pytest.fixture
def demo_set():
    rng = np.random.default_rng(0)
    return DemoSet(demos=[make_demo(rng), make_demo(rng, t=25)], scene="cup-edge")


def test_round_trip_is_exact(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    back = DemoSet.load(path)
    assert back.scene == "cup-edge" and back.source == "scripted"
    assert back.state_names == ("approach", "lift") and back.created == demo_set.created
    for a, b in zip(demo_set.demos, back.demos):
        for name in ("time", "tcp_pos", "qpos", "mj_state", "phase", "command"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    with np.load(path, allow_pickle=False) as npz:  # documented to need no pickle
        assert json.loads(str(npz["meta"][()]))["n_demos"] == 2


def test_segment(demo_set):
    demo = demo_set.demos[0]
    seg = demo.segment(1)
    assert np.all(demo.phase[seg] == 1) and np.all(demo.phase[: seg.start] == 0)


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="no such demonstration file"):
        DemoSet.load(tmp_path / "nope.npz")


def test_truncated_file(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(FileFormatError, match=str(path.name)):
        DemoSet.load(path)


def test_not_an_npz(tmp_path):
    path = tmp_path / "d.npz"
    path.write_text("hello")
    with pytest.raises(FileFormatError, match="not an .npz demonstration file") as err:
        DemoSet.load(path)
    assert "allow_pickle" not in str(err.value)  # never nudge toward unpickling


def _rewrite(path, **changes):
    with np.load(path, allow_pickle=False) as npz:
        data = {k: npz[k] for k in npz.files}
    meta = json.loads(str(data["meta"][()]))
    for key, value in changes.items():
        if key == "meta":
            meta.update(value)
        elif value is None:
            del data[key]
        else:
            data[key] = value
    data["meta"] = np.array(json.dumps(meta))
    np.savez(path, **data)


def test_wrong_version(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    _rewrite(path, meta={"version": 99})
    with pytest.raises(FileFormatError, match="version 99 is not supported"):
        DemoSet.load(path)


def test_wrong_format(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    _rewrite(path, meta={"format": "something.else"})
    with pytest.raises(FileFormatError, match="not an sct_sim demonstration file"):
        DemoSet.load(path)


def test_missing_array(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    _rewrite(path, **{"demo1.tcp_pos": None})
    with pytest.raises(FileFormatError, match="demo1.tcp_pos"):
        DemoSet.load(path)


def test_wrong_shape_in_file(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    _rewrite(path, **{"demo0.tcp_pos": np.zeros((20, 2))})
    with pytest.raises(FileFormatError, match="demo 0: 'tcp_pos' has shape"):
        DemoSet.load(path)


def test_nan_rejected_and_existing_file_kept(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    before = path.read_bytes()
    demo_set.demos[1].tcp_pos[3, 0] = np.nan
    with pytest.raises(InvalidInputError, match="demo 1: 'tcp_pos' contains NaN"):
        demo_set.save(path)
    assert path.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))


def test_malformed_values_in_file(tmp_path, demo_set):
    path = demo_set.save(tmp_path / "d.npz")
    _rewrite(path, **{"demo0.time": np.array(["a"] * 20)})
    with pytest.raises(FileFormatError, match="demo 0: 'time' must hold numbers, got dtype <U1"):
        DemoSet.load(path)
    path = demo_set.save(tmp_path / "e.npz")
    _rewrite(path, meta={"n_demos": "abc"})
    with pytest.raises(FileFormatError, match="'n_demos' must be an integer in"):
        DemoSet.load(path)


def test_zero_quaternion_and_gripper_range(demo_set):
    demo_set.demos[0].tcp_quat[2] = 0.0
    with pytest.raises(InvalidInputError, match="'tcp_quat' has a zero quaternion"):
        demo_set.validate()
    demo_set.demos[0].tcp_quat[2] = [1.0, 0.0, 0.0, 0.0]
    demo_set.demos[1].gripper[0] = 2.0
    with pytest.raises(InvalidInputError, match="'gripper' must lie in"):
        demo_set.validate()


def test_time_must_increase(demo_set):
    demo_set.demos[0].time[5] = demo_set.demos[0].time[4]
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        demo_set.validate()


def test_phase_must_index_state_names(demo_set):
    demo_set.demos[0].phase[-1] = 2
    with pytest.raises(InvalidInputError, match="state_names"):
        demo_set.validate()
