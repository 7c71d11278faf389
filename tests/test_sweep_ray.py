"""The Ray executor (issue #13): the same records as the process pool, and a tiny sweep
through a local Ray with 2 CPUs. Skipped when Ray is not installed (``pip install '.[ray]'``).

One local Ray is started for the module (its startup costs several seconds), as the sweep
command starts one; the example connects to it at its address."""

import json

import pytest
from helpers import check_sweep_example

pytestmark = pytest.mark.ray
ray = pytest.importorskip("ray")

from sct_sim.cli import main  # noqa: E402
from sct_sim.trials import DEFAULT_SCT, TrialConfig  # noqa: E402
from sct_sim.trials.executors import RayExecutor, SerialExecutor, Task  # noqa: E402

SCT = str(DEFAULT_SCT)


def test_a_ray_address_where_nothing_listens_is_one_line(tmp_path, capsys):
    # Before any test starts a Ray in this process (the executor checks only the Ray it owns).
    import socket
    import time

    assert not ray.is_initialized()
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    start = time.monotonic()
    argv = ["sweep", "--sct", SCT, "--user", "expert", "--x", "0.65", "0.65", "--y", "-0.65",
            "-0.65", "--step", "0.1", "--n", "1", "--executor", "ray",
            "--ray-address", f"127.0.0.1:{port}", "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    assert time.monotonic() - start < 30.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no Ray cluster answers there" in err[0], err


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray of 2 CPUs, started by the executor as ``sweep --executor ray`` starts it
    (no address: it owns the Ray) and stopped by its ``close``."""
    owner = RayExecutor(2)
    assert ray.is_initialized() and owner.workers == 2
    yield owner
    owner.close()
    assert not ray.is_initialized()  # the executor stops the Ray it started


def test_the_sweep_example_runs_on_a_cluster_at_its_address(local_ray, tmp_path):
    """examples/04_sweep_ray.py, in its own process, on the module's Ray as on a cluster that
    ``ray start --head`` started (its ``--address``; a second start of a local Ray for the
    example alone cost ~8 s of CPU)."""
    check_sweep_example(tmp_path, "--address", ray.get_runtime_context().gcs_address)


def test_ray_gives_the_same_records_as_this_process(local_ray):
    tasks = [Task((sct, i), TrialConfig("cup-edge", "novice", sct, 2.0), seed, (0.68, -0.6))
             for sct in (SCT, None) for i, seed in enumerate((11, 12))]  # fmt: skip
    ex = RayExecutor(2)
    assert ex.workers == 2
    on_ray = dict(ex.run(tasks))
    ex.close()  # an already running Ray is left running
    assert ray.is_initialized()
    assert on_ray == dict(SerialExecutor().run(tasks)) and len(on_ray) == 4


def test_tiny_sweep_through_local_ray(local_ray, tmp_path, capsys):
    out = tmp_path / "ray"
    argv = ["sweep", "--sct", SCT, "--user", "novice", "--x", "0.62", "0.68", "--y", "-0.6",
            "-0.6", "--step", "0.06", "--n", "1", "--time-limit", "3", "--executor", "ray",
            "--workers", "2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    lines = [json.loads(s) for s in (out / "results.jsonl").read_text().splitlines()]
    shipped = "assets/sct/pick_cup.json"
    assert sorted((r["sct"] or "", r["x"]) for r in lines) == [
        ("", 0.62), ("", 0.68), (shipped, 0.62), (shipped, 0.68)
    ]  # fmt: skip
    cells = json.loads((out / "summary.json").read_text())["cells"]
    assert len(cells) == 4 and all(c["n"] == 1 for c in cells)
    assert "none (baseline)" in capsys.readouterr().out
