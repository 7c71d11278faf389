"""Shared test helpers; the browser tests' page-load times are printed in the summary."""

import pytest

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
