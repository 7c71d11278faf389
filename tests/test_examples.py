"""Every script in examples/ runs as a user would run it (a fresh process, from another
folder), at its --small size, and prints what its docstring promises."""

import importlib.util

import pytest
from helpers import EXAMPLES, check_sweep_example
from helpers import run_example as run

pytestmark = pytest.mark.slow


def test_every_example_is_tested():
    tested = {"01_learn_and_look.py", "02_headless_runtime.py", "03_adapt.py",
              "04_sweep_ray.py", "05_custom_page.py", "06_drink.py"}  # fmt: skip
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_01_learn_and_look(tmp_path):
    out = run("01_learn_and_look.py", "--plot", str(tmp_path / "tube.png"), cwd=tmp_path)
    assert "of the demonstrated approach samples lie inside the tube" in out
    assert "x and y move by 0.0e+00 m" in out  # the decorrelated push moves z only
    assert "is unchanged: True" in out  # null-space actions never change the covariance
    assert (tmp_path / "tube.png").read_bytes()[:4] == b"\x89PNG"


def test_02_headless_runtime(tmp_path):
    out = run("02_headless_runtime.py", cwd=tmp_path).splitlines()
    assert len(out) == 2
    for line in out:
        assert "lift -> done" in line and "grasped True" in line
        assert "outside the constraint on 0 ticks" in line


def test_03_adapt(tmp_path):
    out = run("03_adapt.py", "--out", str(tmp_path / "adapted.json"), cwd=tmp_path)
    assert "(finished: True)" in out and (tmp_path / "adapted.json").is_file()
    assert "unadapted SCT  0/2 picked" in out and "adapted SCT    2/2 picked" in out


@pytest.mark.skipif(importlib.util.find_spec("ray") is not None,
                    reason="with Ray, tests/test_sweep_ray.py runs it on the module's Ray")
def test_04_sweep_ray(tmp_path):
    check_sweep_example(tmp_path, "--executor", "pool")


def test_05_custom_page(tmp_path):
    out = run("05_custom_page.py", cwd=tmp_path)
    assert "open http://127.0.0.1:" in out and "raised the mean at s-hat by 0.9" in out


def test_06_drink(tmp_path):
    out = run("06_drink.py", "--user", "expert", "--seed", "3", cwd=tmp_path).splitlines()
    assert out[3].startswith("tilt      hand-coded: stick -x tips the cup toward the mouth")
    assert "anchored at 'site:mouth'" in out[2]
    assert out[-1].startswith("drink SCT: success at ") and "0 mode switches" in out[-1]
