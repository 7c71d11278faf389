"""The page's files: the paths typed into it, Save SCT and the browser demonstration file
(docs/design.md §8). Everything here runs outside the session's lock."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sct_sim.demos import DemoSet
from sct_sim.errors import SctSimError, one_line
from sct_sim.sct import SharedControlTemplate

#: Where the page's saves go unless the user types another path: under ``out/`` of the folder
#: the server was started in, as the README's commands write (git ignores ``out/``).
SCT_SAVE_PATH = "out/corrected_sct.json"
DEMO_PATH = "out/browser_demos.npz"
#: Where the next step of the recipe (README, *Record in the browser*) writes the learned SCT.
LEARNED_SCT_PATH = "out/my_sct.json"

#: What a path typed into the page can raise before any file is touched: ``~nosuchuser/x``
#: (RuntimeError from expanduser), a NUL byte (ValueError), plus the usual file errors.
PATH_ERRORS = (OSError, RuntimeError, ValueError, SctSimError)


def user_path(text: str | Path) -> Path:
    """The path typed into the page, ``~`` expanded, made absolute (the notices say where a
    file went whatever folder the server runs in); ValueError if it is blank."""
    text = str(text).strip()
    if not text:
        raise ValueError("no path given")
    return Path(text).expanduser().absolute()


def reason(exc: BaseException) -> str:
    """One line saying why a file operation failed."""
    strerror = getattr(exc, "strerror", None)
    return strerror.splitlines()[0] if strerror else one_line(exc)


def is_sct(path: Path) -> bool:
    """True if ``path`` loads as an SCT (only such a file may be replaced by Save SCT)."""
    try:
        SharedControlTemplate.load(path)
    except SctSimError:
        return False
    return True


def write_demo(new: DemoSet, text: str | Path) -> tuple[bool, str]:
    """Save the browser demo set ``new`` (one demonstration) to a file, appending to a browser
    demo file of the same scene and phases.

    Returns:
        Whether it was written, and the one-line notice to show.
    """
    path: Path | str = str(text).strip() or "(no path)"
    demos = list(new.demos)
    try:
        path = user_path(text)
        if path.exists():
            old = DemoSet.load(path)
            same = (old.scene, old.source, old.state_names, old.site_names) == (
                new.scene, "browser", new.state_names, new.site_names)
            if not same:
                return False, (f"{path} holds {old.source} demos of {old.scene} "
                               f"({', '.join(old.state_names)}); not overwritten, choose "
                               "another path")
            demos = [*old.demos, *demos]
        DemoSet(demos=demos, scene=new.scene, source="browser", state_names=new.state_names,
                site_names=new.site_names).save(path)
    except PATH_ERRORS as exc:
        return False, f"could not save the demonstration to {path}: {reason(exc)}"
    return True, (f"saved demonstration {len(demos)} to {path}{missing_phases(new)}; "
                  + next_step(path, len(demos)))


def next_step(path: Path, count: int) -> str:
    """What to do with a browser demonstration file of ``count`` demos (learning needs 2)."""
    if count < 2:
        return "record at least one more to learn an SCT from them"
    return f"learn an SCT from them: sct-sim learn {path} --out {LEARNED_SCT_PATH}"


def missing_phases(demos: DemoSet) -> str:
    """The notice's tail naming the phases a recording lacks (learning needs every one)."""
    seen = set(np.unique(demos.demos[-1].phase).tolist())
    missing = [n for k, n in enumerate(demos.state_names) if k not in seen]
    return f" (phases not recorded: {', '.join(missing)})" if missing else ""
