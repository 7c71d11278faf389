"""The page's and the session's threads: shared state, error logging, programmatic updates.

A real viser server runs (no browser): the page's callbacks are called the way viser calls
them, and the redraw thread is stopped so the interleavings below are the test's.
"""

import logging
import threading
import time
from types import SimpleNamespace

import pytest
import trimesh
import viser

from sct_sim.ui import TeleopApp
from sct_sim.ui.app import ErrorLog
from sct_sim.ui.page import TeleopPage
from sct_sim.ui.scene import CAPSULE_COUNT, coarse_capsules


def _tracebacks(caplog):
    return [r for r in caplog.records if r.exc_info]


def test_error_log_logs_the_first_traceback_then_one_line_per_period(caplog):
    now = [0.0]
    errors = ErrorLog("page error", period_s=10.0, clock=lambda: now[0])

    def fail(kind):
        try:
            raise kind("boom\nsecond line")
        except Exception as exc:
            errors.report(exc)

    with caplog.at_level(logging.ERROR, logger="sct_sim.ui"):
        for _ in range(100):  # 100 errors in one second: one traceback, nothing else
            fail(ValueError)
            now[0] += 0.01
        assert len(caplog.records) == 1 and len(_tracebacks(caplog)) == 1
        assert caplog.records[0].getMessage() == "page error: ValueError: boom"
        now[0] = 10.5  # a period later the next one is summarised in one line, no traceback
        fail(ValueError)
        assert len(caplog.records) == 2 and len(_tracebacks(caplog)) == 1
        assert "again, 100 times in the last 10 s" in caplog.records[1].getMessage()
        fail(KeyError)  # another kind gets its own traceback at once
        assert len(_tracebacks(caplog)) == 2
    assert errors.count == 102


def test_a_persistent_tick_error_logs_one_traceback_not_one_per_tick(caplog, monkeypatch):
    app = TeleopApp()

    def broken():
        raise RuntimeError("tick broke")

    monkeypatch.setattr(app, "step_once", broken)
    with caplog.at_level(logging.ERROR, logger="sct_sim.ui"):
        app.start()
        try:
            end = time.monotonic() + 60.0
            while app.tick_errors.count < 20 and time.monotonic() < end:
                time.sleep(0.02)
        finally:
            app.stop()
    assert app.tick_errors.count >= 20  # the loop kept ticking through the errors
    assert len(_tracebacks(caplog)) == 1
    assert app.notice == "simulation error: tick broke"


@pytest.fixture()
def page():
    app = TeleopApp()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    page = TeleopPage(server, app)
    page.close()  # no redraw thread: the test drives _sync itself
    yield page
    server.stop()


def _client(page, cid):
    """A stand-in for a viser ClientHandle: its panel is built on the server's own GUI, and it
    answers the page's render request at once."""
    return SimpleNamespace(client_id=cid, gui=page.server.gui, scene=page.server.scene,
                           get_render=lambda *a, **k: None)


class _FirstFrameClient:
    """A browser whose answer to the render request the test gives (or withholds)."""

    def __init__(self, answer):
        self.client_id, self.answer, self.shown = 7, answer, []
        self.asked = threading.Event()
        self.scene = SimpleNamespace(set_global_visibility=self.shown.append)

    def get_render(self, height, width, timeout):
        self.asked.set()
        self.answer()


def test_the_scene_is_hidden_until_a_browser_has_drawn_its_first_frame(page, monkeypatch):
    """The panel is painted before software WebGL builds the scene's shaders (README,
    *Start-up*): each browser is shown the scene only once it answers a render request."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    hidden = []
    monkeypatch.setattr(server.scene, "set_global_visibility", hidden.append)
    TeleopPage(server, TeleopApp()).close()
    server.stop()
    assert hidden == [False]  # for every browser, in the state a new one is sent

    answered = threading.Event()
    client = _FirstFrameClient(lambda: answered.wait(10.0))
    monkeypatch.setattr(page.server, "get_clients", lambda: {7: client})
    showing = threading.Thread(target=page._show_scene_when_drawn, args=(client,))
    showing.start()
    assert client.asked.wait(10.0)
    showing.join(0.3)
    assert client.shown == []  # not before the browser answers
    answered.set()
    showing.join(10.0)
    assert client.shown == [True]


@pytest.mark.parametrize("failure", [TimeoutError, RuntimeError, TypeError])
def test_a_browser_that_cannot_answer_is_shown_the_scene_and_one_that_left_is_not(
    page, monkeypatch, failure
):
    """A frozen tab (TimeoutError), a failed capture (RuntimeError) or an error of the page's
    own (TypeError, logged and shown) still lets the browser see its scene."""
    def fail():
        raise failure("no frame")

    client = _FirstFrameClient(fail)
    clients = {7: client}
    monkeypatch.setattr(page.server, "get_clients", lambda: dict(clients))
    page._show_scene_when_drawn(client)
    assert client.shown == [True]
    unexpected = failure is TypeError
    assert page.redraw_errors.count == unexpected
    assert (page.app.notice == "page error: no frame") == unexpected
    clients.clear()  # the tab was closed before it answered
    page._show_scene_when_drawn(client)
    assert client.shown == [True]


def test_a_tab_connecting_during_a_redraw_gets_its_role_line(page, monkeypatch):
    """The lost update of issue #14: no shared "roles drawn" flag, each panel keeps its own."""
    page._on_connect(_client(page, 1))
    first = page.panels[1]
    shown = first.show

    def show_while_another_connects(snap):  # viser's pool connects tab 2 mid-redraw
        monkeypatch.setattr(first, "show", shown)
        page._on_connect(_client(page, 2))
        shown(snap)

    monkeypatch.setattr(first, "show", show_while_another_connects)
    page._sync(force=True)
    page._sync(force=True)
    assert first.role.content == "**You steer** (browser 1)."
    assert page.panels[2].role.content.startswith("**You are watching** (browser 2)")
    page._on_disconnect(SimpleNamespace(client_id=1))  # the watcher becomes the pilot
    page._sync(force=True)
    assert page.panels[2].role.content == "**You steer** (browser 2)."


def test_programmatic_widget_updates_never_reach_the_app(page, monkeypatch):
    """viser calls on_update with client_id=None when the server sets a value itself."""
    page._on_connect(_client(page, 1))
    panel = page.panels[1]
    calls = []
    for name in ("set_scenario", "seek", "play"):
        monkeypatch.setattr(page.app, name, lambda *a, _n=name: calls.append((_n, a)))
    panel.scenario.value = "thermos"
    panel.timeline.max = 10
    panel.timeline.value = 5
    panel.playing.value = True
    assert calls == []
    assert page.programmatic_updates == 3
    assert page.app.scenario == "cup-edge"


def test_redraw_errors_are_logged_once_and_shown(page, monkeypatch, caplog):
    def broken(force=False):
        raise ValueError("cannot draw")

    monkeypatch.setattr(page, "_sync", broken)
    with caplog.at_level(logging.ERROR, logger="sct_sim.ui"):
        for _ in range(50):
            page._sync_safely()
    assert len(_tracebacks(caplog)) == 1 and len(caplog.records) == 1
    assert page.app.notice == "page error: cannot draw"
    assert page.redraw_errors.count == 50


def test_the_page_draws_capsules_coarsely_and_leaves_trimesh_as_it_was(monkeypatch):
    """Software WebGL's frame time follows the triangles sent (README, *Start-up*): mjviser's
    capsules are built at CAPSULE_COUNT, and trimesh's own default is back afterwards."""

    original = trimesh.creation.capsule
    faces: dict[str, int] = {}
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    scene_api = type(server.scene)

    def counting(send):
        def add(self, name, mesh, *args, **kwargs):
            if kwargs.get("visible", True):
                faces[name] = len(mesh.faces)
            return send(self, name, mesh, *args, **kwargs)

        return add

    for method in ("add_mesh_trimesh", "add_batched_meshes_trimesh"):
        monkeypatch.setattr(scene_api, method, counting(getattr(scene_api, method)))
    try:
        page = TeleopPage(server, TeleopApp())
        page.close()
    finally:
        server.stop()
    assert trimesh.creation.capsule is original
    # link1 is one capsule: exactly trimesh's mesh at the page's count, not trimesh's default.
    link1 = trimesh.creation.capsule(radius=0.065, height=0.17, count=list(CAPSULE_COUNT))
    assert faces["/bodies/link1/group2"] == len(link1.faces) < len(original().faces)
    assert sum(faces.values()) < 10_000  # 43 148 with mjviser's default tessellation


def test_coarse_capsules_yields_to_an_explicit_count_and_restores_on_error():
    original = trimesh.creation.capsule
    with pytest.raises(RuntimeError):
        with coarse_capsules((8, 4)):
            assert len(trimesh.creation.capsule().faces) == len(original(count=[8, 4]).faces)
            explicit = trimesh.creation.capsule(count=[32, 16])
            assert len(explicit.faces) == len(original(count=[32, 16]).faces)
            raise RuntimeError("a failed scene build")
    assert trimesh.creation.capsule is original
