"""``sct-sim export``: demonstrations as a robomimic HDF5 dataset, replayed by setting the
states and by re-executing the actions, and its one-line errors."""

import io
import json

import h5py
import numpy as np
import pytest

from sct_sim import cli
from sct_sim.datasets import robomimic_bytes, split
from sct_sim.demos import DemoSet
from sct_sim.resources import CUP_EDGE_DEMOS


@pytest.fixture(scope="module")
def shipped():
    return DemoSet.load(CUP_EDGE_DEMOS)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The shipped cup-edge demonstrations exported by the command, by their shipped name."""
    out = tmp_path_factory.mktemp("export") / "pick.hdf5"
    assert cli.main(["export", "pick_cup", "--format", "robomimic", "--out", str(out)]) == 0
    return out


def test_set_state_replay_reproduces_the_tcp_exactly(exported, shipped, sim):
    """npz → HDF5 → for every step, setting ``states[t]`` puts the TCP exactly at
    ``obs/tcp_pos[t]``, the npz's own recorded TCP."""
    with h5py.File(exported) as f:
        for i in (0, len(shipped.demos) - 1):
            g = f[f"data/demo_{i}"]
            states, tcp = g["states"][()], g["obs/tcp_pos"][()]
            assert len(states) == g.attrs["num_samples"] == len(shipped.demos[i]) - 1
            for t in range(len(states)):
                sim.set_state(states[t])
                assert np.array_equal(sim.tcp_pose()[0], tcp[t]), (i, t)
            assert np.array_equal(tcp, shipped.demos[i].tcp_pos[:-1])


def test_actions_replayed_through_the_physics_give_next_obs(sim, tmp_path):
    """Actions are aligned with the transitions: from ``states[0]``, stepping ``actions[t]``
    reaches ``next_obs/tcp_pos[t]`` bit for bit (deterministic MuJoCo and controller; on a
    fresh recording: the shipped files were made by an older MuJoCo)."""
    from sct_sim.sim.recording import record_scripted_demos

    demos = record_scripted_demos(sim, 2, seed=11)
    with h5py.File(io.BytesIO(robomimic_bytes(demos, {"env_name": demos.scene}))) as f:
        g = f["data/demo_1"]
        actions, nxt = g["actions"][()], g["next_obs/tcp_pos"][()]
        sim.set_state(g["states"][0])
    assert actions.shape[1] == 8
    for t, a in enumerate(actions):
        sim.step(a[:3], a[3:7], float(1.0 - a[7]))
        assert np.array_equal(sim.tcp_pose()[0], nxt[t]), t


def test_layout_counts_split_and_env_args(exported, shipped, sim):
    with h5py.File(exported) as f:
        data = f["data"]
        names = sorted(data.keys(), key=lambda k: int(k.split("_")[1]))
        assert names == [f"demo_{i}" for i in range(len(shipped.demos))]
        assert data.attrs["total"] == sum(data[k].attrs["num_samples"] for k in names)
        train = [n.decode() for n in f["mask/train"][()]]
        valid = [n.decode() for n in f["mask/valid"][()]]
        assert sorted(train + valid, key=lambda k: int(k.split("_")[1])) == names
        assert len(valid) >= 1 and not set(train) & set(valid)
        env = json.loads(data.attrs["env_args"])
        assert env["env_name"] == shipped.scene == env["env_kwargs"]["scene"]
        assert env["env_kwargs"]["controller"]["control_hz"] == pytest.approx(1 / sim.control_dt)
        assert env["env_kwargs"]["sct"] is None  # scripted demonstrations ran no SCT
        g = data["demo_0"]
        n = g.attrs["num_samples"]
        assert list(g["dones"][()]) == [0] * (n - 1) + [1]
        assert list(g["rewards"][()]) == [0.0] * (n - 1) + [1.0]
        assert not g["interventions"][()].any()
        np.testing.assert_array_equal(g["next_obs/phase"][()], shipped.demos[0].phase[1:])


def test_correction_stretches_become_interventions(shipped):
    demo = shipped.demos[0]
    correcting = np.zeros(len(demo))
    correcting[40:90] = 1
    demo = type(demo)(**{**demo.__dict__, "correcting": correcting})
    data = robomimic_bytes(DemoSet([demo, shipped.demos[1]], scene=shipped.scene),
                           {"env_name": shipped.scene})
    with h5py.File(io.BytesIO(data)) as f:
        got = f["data/demo_0/interventions"][()]
    # transition t leads to sample t + 1: the ticks spent in correction mode are 40..89
    assert np.flatnonzero(got).tolist() == list(range(39, 89))


@pytest.mark.parametrize("n", [2, 3, 12, 50])
def test_split_is_a_seeded_partition(n):
    train, valid = split(n, 0.1, seed=4)
    assert sorted(train + valid) == list(range(n)) and 1 <= len(valid) < n
    assert split(n, 0.1, seed=4) == (train, valid)
    assert split(n, 0.0, seed=4) == (list(range(n)), [])


def test_refusals_are_one_line(tmp_path, capsys):
    png = tmp_path / "keep.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nrest")

    def refused(argv):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0]
        return err[0]

    out = str(tmp_path / "d.hdf5")
    assert "PyTorch" in refused(["export", "pick_cup", "--format", "lerobot", "--out", out])
    assert "unknown format" in refused(["export", "pick_cup", "--format", "zarr", "--out", out])
    assert "not an HDF5 file" in refused(
        ["export", "pick_cup", "--format", "robomimic", "--out", str(png)])
    assert png.read_bytes() == b"\x89PNG\r\n\x1a\nrest"
    # a demonstration file without its MuJoCo states
    d = DemoSet.load(CUP_EDGE_DEMOS)
    arrays = {k: v for k, v in d.arrays().items() if not k.endswith(".mj_state")}
    stateless = tmp_path / "stateless.npz"
    np.savez(stateless, **arrays)
    assert "mj_state" in refused(
        ["export", str(stateless), "--format", "robomimic", "--out", out])
    assert not (tmp_path / "d.hdf5").exists()


def test_an_existing_dataset_is_replaced_whole(exported, tmp_path):
    out = tmp_path / "again.hdf5"
    out.write_bytes(exported.read_bytes())
    assert cli.main(["export", "pick_cup", "--format", "robomimic", "--out", str(out),
                     "--valid-fraction", "0"]) == 0
    with h5py.File(out) as f:
        assert len(f["mask/valid"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["again.hdf5"]  # no temporary left
