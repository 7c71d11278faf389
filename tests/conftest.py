"""Shared test helpers; the browser tests' page-load times are printed in the summary."""

#: Seconds from opening the teleop page until its panel is usable (connected, buttons shown)
#: and until its scene is drawn, per tab opened by tests/test_ui_browser.py (headless
#: Chromium, software WebGL).
PAGE_LOAD_S: dict[str, list[float]] = {"panel usable": [], "scene drawn": []}


def pytest_terminal_summary(terminalreporter):
    for what, times in PAGE_LOAD_S.items():
        if times:
            times = sorted(times)
            terminalreporter.write_line(
                f"teleop page: {what} {times[0]:.1f}–{times[-1]:.1f} s after load (median "
                f"{times[len(times) // 2]:.1f} s, {len(times)} tabs, headless Chromium)"
            )
