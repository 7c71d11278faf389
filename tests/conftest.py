"""Shared fixtures (helpers that tests import are in tests/helpers.py); the browser tests'
page-load times are printed in the summary."""

import os

# One BLAS thread per test process, set before numpy loads: the suite runs a process per core
# (pytest-xdist), and each one's BLAS starting a thread per core made numpy-heavy tests contend
# (the inner tier on 2 cores: 94 s wall and 177 s CPU, against 62 s and 114 s with one).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import pytest  # noqa: E402
from helpers import KEY_CM, PAGE_LOAD_S, TAP_CM  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1)  # (in case a plugin loaded numpy's BLAS before this file)


def pytest_collection_modifyitems(config, items):
    """Groups for pytest-xdist's ``--dist loadgroup`` (the README's test command): a module's
    tests run in one worker, so that its module fixtures (a served session, a browser, a
    scene) are set up once; the Ray tests run in one worker, one after another (two local
    Rays at once would each take the machine's CPUs). The modules with browser tests, the
    longest groups by far, go first: started last, one of them kept one worker busy alone."""
    if getattr(config.option, "dist", "no") == "no":  # one process: nothing to group
        return
    for item in items:
        group = "ray" if item.get_closest_marker("ray") else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(group))
    browser = {item.path for item in items if item.get_closest_marker("browser")}
    items.sort(key=lambda item: item.path not in browser)  # stable: each module keeps its order


def pytest_sessionfinish(session):
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:  # an xdist worker: its measurements go to the controller
        workeroutput["measured"] = [PAGE_LOAD_S, TAP_CM, KEY_CM]


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """The controller gathers what its xdist workers measured, for the summary below."""
    page_load_s, tap_cm, key_cm = getattr(node, "workeroutput", {}).get("measured", ({}, [], []))
    for what, times in page_load_s.items():
        PAGE_LOAD_S[what].extend(times)
    TAP_CM.extend(map(tuple, tap_cm))
    KEY_CM.extend(map(tuple, key_cm))


def pytest_terminal_summary(terminalreporter):
    for what, times in PAGE_LOAD_S.items():
        if times:
            times = sorted(times)
            terminalreporter.write_line(
                f"teleop page: {what} {times[0]:.1f}–{times[-1]:.1f} s after load (median "
                f"{times[len(times) // 2]:.1f} s, {len(times)} tabs, headless Chromium)"
            )
    for target, tcp, held in TAP_CM:
        terminalreporter.write_line(
            f"teleop page: a 0.1 s tap on +z up moved the target {target:.1f} cm and the TCP "
            f"{tcp:.1f} cm; held {held:.2f} s as the test timed it (headless Chromium)"
        )
    for moved, held, overrun in KEY_CM:
        terminalreporter.write_line(
            f"teleop page: U held {held:.2f} s moved the target {moved:.1f} cm, "
            f"and {overrun:.2f} cm after its key-up (headless Chromium)")


@pytest.fixture(scope="module")
def sim():
    """One cup-edge simulation per test module, shared by its tests: each resets it as it
    needs (a module that needs a fresh one per test defines its own ``sim``)."""
    from sct_sim.sim import load_scenario

    return load_scenario("cup-edge")


@pytest.fixture
def shipped_sct():
    """The shipped cup SCT, loaded fresh (tests may correct it)."""
    from sct_sim.resources import DEFAULT_SCT
    from sct_sim.sct import SharedControlTemplate

    return SharedControlTemplate.load(DEFAULT_SCT)


@pytest.fixture
def flag_error(capsys):
    """``flag_error(main, argv)``: the error line of a command line that argparse refuses (a
    flag's ``type=`` check): it exits with code 2 before the command runs, naming the flag."""

    def refused(main, argv) -> str:
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert "Traceback" not in "".join(err)
        return err[-1]

    return refused


@pytest.fixture(scope="module")
def viser_port():
    """A bare viser server on loopback: what a module's gateways relay."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.get_port()
    server.stop()


@pytest.fixture(scope="module")
def session():
    """One served teleop session (app, page, gateway on free loopback ports) per module."""
    from sct_sim.ui import serve

    s = serve(port=0)
    yield s
    s.stop()
