"""Shared test helpers; the browser tests' page-load times are printed in the summary."""

import pytest

#: Seconds from opening the teleop page to its controls and scene being ready, per tab opened
#: by tests/test_ui_browser.py (headless Chromium, software WebGL).
PAGE_LOAD_S: list[float] = []


def pytest_terminal_summary(terminalreporter):
    if PAGE_LOAD_S:
        times = sorted(PAGE_LOAD_S)
        terminalreporter.write_line(
            f"teleop page usable {times[0]:.1f}–{times[-1]:.1f} s after load "
            f"(median {times[len(times) // 2]:.1f} s, {len(times)} tabs, headless Chromium)"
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
