"""Soak the teleop session: random human-rate input for M simulated minutes, checked throughout.

    python scripts/soak.py --minutes 30 [--seed 0] [--browser]

Drives :class:`sct_sim.ui.app.TeleopApp` headless (its ``step_once`` is the sim thread's tick,
so simulated time runs as fast as the machine allows) with a random stream of what people do
on the page: joystick noise and NaN bursts, held buttons, grasp, correction mode with pushes,
commit, discard, undo, reset, scenario switches, save, record, play back, watchers' input,
clients connecting, handing over and disconnecting mid-correction. Events come at human rates:
a reaction delay of at least 0.3 s and about 1.5 s between actions on average.

After every event it checks (scripts/soak_checks.py): no exception escaped the app; nothing in
the simulation, the runtime or the snapshot is NaN or infinite; the TCP target is inside the
active constraint (teleop, correction and done modes); a saved SCT or demonstration file loads
back and matches; the process's resident memory after warm-up (the first fifth of the run),
sampled after a garbage collection and ``malloc_trim`` so that it counts what live objects hold,
grows by less than 50 MB. ``--browser`` then drives a real session through headless Chromium
pages (playwright, /usr/bin/chromium): tabs connect, click the controls, hand over and close
mid-correction, with the same checks. It prints a summary and exits 1 if any check failed.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections import deque
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sct_sim.demos import DemoSet
from sct_sim.sct import SharedControlTemplate
from sct_sim.sim import SCENARIOS
from sct_sim.ui import TeleopApp
from soak_checks import RSS_LIMIT_MB, WARMUP_FRACTION, Result, check_app, rss_mb

#: Reaction delay and mean pause between a person's actions, s.
REACTION_S = 0.3
MEAN_PAUSE_S = 1.5
#: Demonstrations per demo file before the soak starts a new one (files stay small).
DEMOS_PER_FILE = 4
#: Events kept in the history that --dump-on-failure writes.
HISTORY = 200

#: Event -> relative weight (how often people do it).
WEIGHTS = {
    "joystick": 20, "release_knob": 6, "nan_burst": 3, "hold": 5, "release_hold": 4,
    "watcher_input": 3, "grasp": 4, "enter_correction": 5, "push": 8, "commit": 3,
    "discard": 2, "undo": 2, "reset": 2, "scenario": 1, "save": 1, "record": 1,
    "stop_record": 2, "playback": 1, "play": 1, "seek": 1, "stop_playback": 2,
    "connect": 2, "hand_over": 2, "disconnect": 2,
}
GARBAGE = ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [1.0, 2.0], "up", None, [np.nan] * 3)


def _n_corrections(state) -> int:
    """Committed corrections of a state; a hand-coded state (the drink's tilt) has none."""
    return len(getattr(state, "corrections", ()))


class HeadlessSoak:
    """The random session on one TeleopApp, stepped by the soak itself."""

    def __init__(self, seed: int, folder: Path, res: Result) -> None:
        self.rng = np.random.default_rng(seed)
        self.app = TeleopApp(seed=seed)
        self.folder, self.res = folder, res
        self.next_client = 1
        #: The demonstration file each scenario records into now (a demo file holds one
        #: scene's demos: the page refuses to append another scene's), and every file saved.
        self.demo_paths: dict[str, Path] = {}
        self.saved_demo_files: list[Path] = []
        self.ticks = 0
        #: The last events, with the runtime's state before each (for --dump-on-failure).
        self.history: deque[dict] = deque(maxlen=HISTORY)
        for _ in range(2):
            self.connect()

    # ------------------------------------------------------------------ helpers
    def connect(self) -> None:
        self.app.connect(self.next_client)
        self.next_client += 1

    @property
    def pilot(self) -> int:
        if self.app.pilot is None:
            self.connect()
        return self.app.pilot

    def watcher(self) -> int | None:
        others = [c for c in self.app.clients if c != self.app.pilot]
        return int(self.rng.choice(others)) if others else None

    def tick(self, n: int) -> None:
        """Run ``n`` control periods (the sim thread's work) and count them."""
        for _ in range(n):
            self.ticks += 1  # counted first: a tick that raises still ran
            self.app.step_once()

    def pause_ticks(self) -> int:
        pause = REACTION_S + self.rng.exponential(MEAN_PAUSE_S - REACTION_S)
        return max(1, round(pause / self.app.sim.control_dt))

    # ------------------------------------------------------------------ events
    def event(self, name: str) -> None:
        app, rng, p = self.app, self.rng, self.pilot
        if name == "joystick":
            app.set_command(p, rng.uniform(-1.0, 1.0, 3) * rng.uniform(0.2, 1.0))
        elif name == "release_knob":
            app.set_command(p, np.zeros(3))
        elif name == "nan_burst":
            app.set_command(p, GARBAGE[rng.integers(len(GARBAGE))])
        elif name == "hold":
            app.hold(p, int(rng.integers(3)), float(rng.choice([-1.0, 1.0])))
        elif name == "release_hold":
            for axis in range(3):
                app.release(p, axis)
        elif name == "watcher_input":
            w = self.watcher()
            if w is not None:
                before = (app.mode, app.runtime.target.copy())
                ok = (app.set_command(w, [1.0, 0.0, 0.0]) or app.trigger(w)
                      or app.toggle_correction(w) or app.reset(w))
                if ok or app.mode != before[0]:
                    self.res.fail(self.res.violations, f"watcher {w}'s input was obeyed")
        elif name == "grasp":
            app.trigger(p)
        elif name == "enter_correction":
            if app.mode != "correction":
                app.toggle_correction(p)
        elif name == "push":  # one stroke of 0.2-0.8 s, then the knob springs back
            if app.mode == "correction":
                app.set_command(p, rng.normal(0.0, 0.6, 3).clip(-1, 1))
                self.tick(round(rng.uniform(0.2, 0.8) / app.sim.control_dt))
                app.set_command(p, np.zeros(3))
        elif name == "commit":
            if app.mode == "correction":
                state = app.runtime.state
                n = _n_corrections(state)
                had = bool(app.runtime.correction.actions)
                app.toggle_correction(p)
                if _n_corrections(state) != n + had:
                    self.res.fail(self.res.violations, "commit did not add the correction")
        elif name == "discard":
            if app.mode == "correction":
                app.undo(p)
                app.toggle_correction(p)
        elif name == "undo":
            if app.mode not in ("correction", "recording", "playback"):
                state = app.runtime.state
                n = _n_corrections(state)
                done = app.undo(p)
                if _n_corrections(state) != n - done:
                    self.res.fail(self.res.violations, "undo did not drop one correction")
        elif name == "reset":
            app.reset(p)
        elif name == "scenario":
            app.set_scenario(p, str(rng.choice(list(SCENARIOS))))
        elif name == "save":
            self.save_sct(p)
        elif name == "record":
            if app.mode in ("teleop", "done"):
                app.start_recording(p)
        elif name == "stop_record":
            if app.mode == "recording":
                self.stop_record(p)
        elif name == "playback":
            if self.saved_demo_files and app.mode in ("teleop", "done", "playback"):
                # Any scene's file: one recorded on another scenario loads that scenario.
                path = self.saved_demo_files[int(rng.integers(len(self.saved_demo_files)))]
                n = len(DemoSet.load(path).demos)
                app.load_playback(p, str(path), int(rng.integers(n)))
        elif name == "play":
            app.play(p, bool(rng.random() < 0.8))
        elif name == "seek":
            app.seek(p, int(rng.integers(0, 2000)))
        elif name == "stop_playback":
            app.stop_playback(p)
        elif name == "connect":
            if len(app.clients) < 6:
                self.connect()
        elif name == "hand_over":
            app.hand_over(p)
        elif name == "disconnect":
            # A pilot leaving mid-correction is the case that matters: prefer it then.
            correcting = app.mode == "correction"
            who = p if correcting or rng.random() < 0.5 else self.watcher()
            if who is not None:
                n = _n_corrections(app.runtime.state)
                app.disconnect(who)
                if correcting and who == p:
                    if app.mode == "correction" or _n_corrections(app.runtime.state) != n:
                        self.res.fail(self.res.violations,
                                      "a pilot leaving mid-correction did not discard it")
        else:
            raise ValueError(name)

    def save_sct(self, p: int) -> None:
        """Save the SCT (the current task's) and check the file: every save must succeed
        and load back with the corrections committed when it was made."""
        path = self.folder / "sct.json"
        with self.app.lock:
            want = [len(s.corrections) for s in self.app.sct.learned_states]
        if not self.app.save(p, str(path)):
            self.res.fail(self.res.violations, f"the SCT was not saved: {self.app.notice}")
            return
        back = SharedControlTemplate.load(path)
        self.res.files_checked += 1
        if [len(s.corrections) for s in back.learned_states] != want:
            self.res.fail(self.res.violations, "the saved SCT lost corrections")

    def demo_path(self, scenario: str) -> Path:
        """The file the next demonstration on ``scenario`` goes to: the scenario's own, a
        fresh one once it holds DEMOS_PER_FILE (loads stay quick)."""
        path = self.demo_paths.get(scenario)
        if path is None or (path.exists() and len(DemoSet.load(path).demos) >= DEMOS_PER_FILE):
            k = sum(f.name.startswith(f"demos_{scenario}_") for f in self.saved_demo_files)
            path = self.demo_paths[scenario] = self.folder / f"demos_{scenario}_{k}.npz"
        return path

    def stop_record(self, p: int) -> None:
        """Stop recording and check the save: the file gains exactly this demonstration, of
        this scenario. Only a recording too short to be a demonstration may go unsaved."""
        scenario = self.app.scenario
        path = self.demo_path(scenario)
        before = len(DemoSet.load(path).demos) if path.exists() else 0
        if not self.app.stop_recording(p, str(path)):
            if not self.app.notice.startswith("nothing recorded"):
                self.res.fail(self.res.violations,
                              f"the demonstration was not saved: {self.app.notice}")
            return
        back = DemoSet.load(path)
        self.res.files_checked += 1
        if path not in self.saved_demo_files:
            self.saved_demo_files.append(path)
        if len(back.demos) != before + 1:
            self.res.fail(self.res.violations, "the saved demonstration is missing")
        if back.scene != scenario:
            self.res.fail(self.res.violations,
                          f"a demonstration of {scenario} was saved to a {back.scene} file")

    # ------------------------------------------------------------------ debugging
    dump_dir: Path | None = None  # set: stop at the first failed check and write dump()

    def describe(self, name: str) -> dict:
        """The event about to run and the runtime's state before it (JSON-ready)."""
        app = self.app
        with app.lock:
            rt = app.runtime
            return {"event": name, "sim_s": self.ticks * app.sim.control_dt,
                    "scenario": app.scenario, "mode": app.mode, "state": rt.state_index,
                    "target": rt.target.tolist(), "frame_origin": rt.frame_origin.tolist(),
                    "corrections": [len(s.corrections) for s in app.sct.learned_states]}

    def dump(self) -> None:
        """Write the event history, the failures and the SCT as it is now to dump_dir."""
        out = self.dump_dir
        out.mkdir(parents=True, exist_ok=True)
        with self.app.lock:
            self.app.sct.save(out / "sct.json")
            after = self.describe("(after the failed event)")
        doc = {"history": list(self.history), "after": after, "crashes": self.res.crashes,
               "violations": self.res.violations}
        (out / "history.json").write_text(json.dumps(doc, indent=1))
        tqdm.write(f"soak: stopped at the first failure; wrote {out}/history.json and sct.json",
                   file=sys.stderr)

    # ------------------------------------------------------------------ the run
    def run(self, sim_seconds: float) -> None:
        names = list(WEIGHTS)
        weights = np.array([WEIGHTS[n] for n in names], dtype=float)
        weights /= weights.sum()
        app, res = self.app, self.res
        elapsed, next_report = 0.0, 60.0
        with tqdm(total=round(sim_seconds), unit="sim s", desc="soak", smoothing=0.05) as bar:
            while elapsed < sim_seconds:
                name = str(self.rng.choice(names, p=weights))
                ticks = self.pause_ticks()
                self.history.append(self.describe(name))
                n_failed = len(res.crashes) + len(res.violations)
                try:
                    self.event(name)
                    check_app(app, f"after {name}", res)
                    self.tick(ticks)
                    check_app(app, f"ticks after {name}", res)
                except Exception:  # anything escaping the app is a crash; the soak goes on
                    res.fail(res.crashes, f"{name}: {traceback.format_exc()}")
                res.events[name] += 1
                if self.dump_dir is not None and len(res.crashes) + len(res.violations) > n_failed:
                    self.dump()
                    return
                # Simulated time is the control periods run (sim.time restarts at a reset).
                elapsed = self.ticks * app.sim.control_dt
                res.raw_rss_max = max(res.raw_rss_max, rss_mb())
                res.rss.append((elapsed, rss_mb(trim=True)))
                if elapsed >= next_report:  # an interim line, kept if the run is cut short
                    next_report += 60.0
                    tqdm.write(f"soak: {elapsed / 60:.0f} sim min, {sum(res.events.values())} "
                               f"events, {len(res.crashes)} crashes, {len(res.violations)} "
                               f"failed checks, {res.files_checked} files checked, RSS "
                               f"{res.rss[-1][1]:.0f} MB")
                bar.n = min(round(elapsed), bar.total)
                bar.set_postfix(events=sum(res.events.values()), crashes=len(res.crashes),
                                rss=f"{res.rss[-1][1]:.0f}MB", refresh=False)
                bar.refresh()


def browser_soak(events: int, seed: int, res: Result) -> None:
    """Random clicks through real Chromium tabs on a served session (real-time sim thread)."""
    from playwright.sync_api import sync_playwright

    from sct_sim.ui import serve
    from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS

    rng = np.random.default_rng(seed)
    server, app, page, gateway = serve(port=0)
    url = gateway.url
    buttons = ["Grasp / next", "Enter correction mode", "Leave correction mode",
               "Undo correction", "Reset", "Hand over control", "+z up", "-x back", "+y left"]
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            tabs: list = []

            def open_tab():
                ctx = browser.new_context(viewport={"width": 800, "height": 600})
                tab = ctx.new_page()
                n = len(app.clients)
                tab.goto(url)
                tab.get_by_role("button", name="Grasp / next").wait_for(timeout=120_000)
                end = time.monotonic() + 60
                while len(app.clients) <= n and time.monotonic() < end:
                    time.sleep(0.05)
                tabs.append(ctx)
                return tab

            pages = [open_tab(), open_tab()]
            for _ in tqdm(range(events), desc="browser", unit="event"):
                kind = rng.choice(["click", "click", "click", "hold", "close", "open"])
                name = kind
                try:
                    if kind == "close" and len(pages) > 1:
                        if app.mode != "correction" and pages:  # close mid-correction
                            pages[0].get_by_role("button", name="Enter correction mode",
                                                 exact=True).dispatch_event("click")
                            time.sleep(0.5)
                        i = int(rng.integers(len(pages)))
                        pages.pop(i).context.close()
                    elif kind == "open" or not pages:
                        pages.append(open_tab())
                    else:
                        tab = pages[int(rng.integers(len(pages)))]
                        name = str(rng.choice(buttons))
                        button = tab.get_by_role("button", name=name, exact=True)
                        if button.count():
                            if kind == "hold":
                                button.dispatch_event("pointerdown")
                                time.sleep(float(rng.uniform(0.3, 1.5)))
                                button.dispatch_event("pointerup")
                            button.dispatch_event("click")
                    time.sleep(REACTION_S + float(rng.exponential(MEAN_PAUSE_S - REACTION_S)))
                    check_app(app, f"browser {kind} {name}", res)
                except Exception:
                    res.fail(res.crashes, f"browser {kind} {name}: {traceback.format_exc()}")
                res.events[f"browser {kind}"] += 1
            browser.close()
    finally:
        gateway.stop()
        page.close()
        app.stop()
        server.stop()
    if app.tick_errors.count or page.redraw_errors.count:
        res.fail(res.crashes, f"browser session: {app.tick_errors.count} tick errors, "
                              f"{page.redraw_errors.count} redraw errors")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=1.0, help="simulated minutes")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random session")
    parser.add_argument("--browser", action="store_true",
                        help="also drive a served session through Chromium pages")
    parser.add_argument("--browser-events", type=int, default=30,
                        help="events of the --browser part")
    parser.add_argument("--dump-on-failure", type=Path, default=None, metavar="DIR",
                        help="stop at the first failed check or crash and write the last "
                             f"{HISTORY} events (with the runtime's state before each) and the "
                             "SCT to DIR")
    args = parser.parse_args(argv)
    if not (np.isfinite(args.minutes) and args.minutes > 0):
        parser.error(f"--minutes must be a number > 0, got {args.minutes}")
    res = Result()
    wall = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="sct-soak-") as tmp:
        soak = HeadlessSoak(args.seed, Path(tmp), res)
        soak.dump_dir = args.dump_on_failure
        soak.run(60.0 * args.minutes)
        headless_wall = time.monotonic() - wall
        if args.browser:
            browser_soak(args.browser_events, args.seed, res)
    wall = time.monotonic() - wall
    warm_s = WARMUP_FRACTION * 60.0 * args.minutes
    warm = [r for t, r in res.rss if t <= warm_s]
    base = warm[-1] if warm else res.rss[0][1]
    growth = max((r for t, r in res.rss if t > warm_s), default=base) - base
    print(f"soak: {args.minutes:g} simulated minutes (seed {args.seed}) in {headless_wall:.0f} s "
          f"wall{f', browser part included: {wall:.0f} s' if args.browser else ''}")
    counts = ", ".join(f"{k} {v}" for k, v in sorted(res.events.items()))
    print(f"events: {sum(res.events.values())} ({counts})")
    print(f"crashes: {len(res.crashes)}; failed checks: {len(res.violations)}; "
          f"files saved and loaded back: {res.files_checked}")
    print(f"RSS (after gc and malloc_trim): {base:.0f} MB after warm-up, growth {growth:+.1f} MB "
          f"(limit {RSS_LIMIT_MB:g} MB); largest untrimmed sample {res.raw_rss_max:.0f} MB")
    ok = not res.crashes and not res.violations and growth < RSS_LIMIT_MB
    print("soak: PASS" if ok else "soak: FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
