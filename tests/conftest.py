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


def pytest_configure(config):
    """The order of the xdist groups is chosen below (browser, plain, then slow): xdist's
    own reorder (by number of tests per group, on by default) would put them mid-queue."""
    if getattr(config.option, "dist", "no") == "loadgroup":
        config.option.loadscopereorder = False


#: Fixture scopes that a module's tests share: those tests must run in one process.
SHARED_SCOPES = ("module", "class", "package")


def shares_a_fixture(item) -> bool:
    """Does ``item`` use a fixture that its module sets up once for several tests?"""
    info = getattr(item, "_fixtureinfo", None)  # what pytest resolved for it (a test function)
    defs = {} if info is None else info.name2fixturedefs
    return any(defs[name][-1].scope in SHARED_SCOPES for name in item.fixturenames
               if name in defs)


def pytest_collection_modifyitems(config, items):
    """Groups for pytest-xdist's ``--dist loadgroup`` (the README's test command), made in each
    worker (xdist sets a worker's ``dist`` to "no"; its ``loadgroup`` says which mode runs): a
    module's tests that share a module fixture (a served session, a scene) run in one worker,
    so that it is set up once; the Ray tests run in one worker, one after another (two local
    Rays at once would each take the machine's CPUs); so do all the browser tests, so that at
    most one headless Chromium draws at a time; every other test goes to whichever worker is
    free. The order: the browser tests first (the longest group), then the plain tests, the
    slow and Ray ones last, each group keeping its tests' order. A tab drawing with software
    WebGL and its session's sim take what CPU they can while the tab is open: with both
    browser modules at once, or beside the multi-process slow tests, each took longer and
    spent more CPU (the whole suite, -n 2 on the idle machine: 286 s → 257–263 s; docs/notes.md,
    *Test suite*)."""
    if not getattr(config.option, "loadgroup", False):  # not an xdist worker of loadgroup
        return
    group_of = {}
    for item in items:
        if item.get_closest_marker("ray"):
            group_of[item] = "ray"
        elif item.get_closest_marker("browser"):
            group_of[item] = "browser"
        elif shares_a_fixture(item):
            group_of[item] = item.nodeid.split("::")[0]
        else:
            continue
        item.add_marker(pytest.mark.xdist_group(group_of[item]))
    rank: dict[str, int] = {}  # per group (or lone test): 0 browser, 1 plain, 2 slow or Ray
    for item in items:
        unit = group_of.get(item, item.nodeid)
        mine = 0 if item.get_closest_marker("browser") else \
            2 if item.get_closest_marker("slow") or item.get_closest_marker("ray") else 1
        rank[unit] = min(rank.get(unit, 2), mine)
    items.sort(key=lambda item: rank[group_of.get(item, item.nodeid)])  # stable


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
