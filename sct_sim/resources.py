"""Where the shipped data lives: the MJCF scenes, demonstrations and learned SCT files.

This module is the one home of these paths. In the repository the data sits beside the package
(``scenes/`` and ``assets/`` at the top level, the layout users know); a wheel maps both folders
into the package (``sct_sim/scenes``, ``sct_sim/assets``, see ``pyproject.toml``), so a
non-editable install works from any working directory. Both are found through
:func:`importlib.resources.files`, inside the package first.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from sct_sim.errors import FileFormatError, SctSimError, did_you_mean


class MissingResourceError(SctSimError):
    """The installation lacks a data folder it should ship (a broken or partial install)."""


def _data_dir(name: str) -> Path:
    package = files("sct_sim")
    if not isinstance(package, Path):
        # MuJoCo opens scene files (and their <include>s) by path, so a zipped install cannot work.
        raise MissingResourceError(
            f"sct_sim is installed as {package!r}, not as a folder; install it with pip"
        )
    package = package.resolve()
    for candidate in (package / name, package.parent / name):  # wheel, then source checkout
        if candidate.is_dir():
            return candidate
    raise MissingResourceError(
        f"the {name}/ data folder is missing from the installation at {package}; reinstall sct_sim"
    )


#: MJCF files: robot, wheelchair, table, objects and the scenario scenes.
SCENES_DIR: Path = _data_dir("scenes")
#: Shipped demonstrations and learned SCT files.
ASSETS_DIR: Path = _data_dir("assets")
#: Folder of the shipped learned SCT files.
SHIPPED_SCT_DIR: Path = ASSETS_DIR / "sct"
#: The task-parameterised pick SCT (start and object frames), learned from demonstrations at
#: six placements across the table: the default everywhere.
DEFAULT_SCT: Path = SHIPPED_SCT_DIR / "pick_cup.json"
#: The scripted demonstrations that :data:`DEFAULT_SCT` was learned from.
SHIPPED_DEMOS: Path = ASSETS_DIR / "demos" / "pick_cup_placements.npz"
#: The paper's object-only pick SCT, learned on ``cup-edge`` alone; the adapted SCTs
#: ``pick_cup_center.json`` and ``pick_thermos.json`` were made from it (paper §V-B).
OBJECT_ONLY_SCT: Path = SHIPPED_SCT_DIR / "pick_cup_object.json"
#: The ``cup-edge`` demonstrations that :data:`OBJECT_ONLY_SCT` was learned from.
CUP_EDGE_DEMOS: Path = ASSETS_DIR / "demos" / "pick_cup.npz"
#: The drinking SCT (approach, lift, carry to the mouth, tilt, return): the default of the
#: ``drink`` scenarios. Its twelve scripted demonstrations (six placements, the head jittered)
#: are 22 MB, too large to ship; ``sct-sim record --scripted --scenario drink`` remakes them
#: in 30 s (README, "A second skill: drinking").
DRINK_SCT: Path = SHIPPED_SCT_DIR / "drink_cup.json"


def default_sct(task: str) -> Path:
    """The shipped SCT a scenario's task runs by default: the drink SCT for ``"drink"``, else
    the pick SCT (:data:`DEFAULT_SCT`)."""
    return DRINK_SCT if task == "drink" else DEFAULT_SCT


def shipped_sct(name: str) -> Path:
    """Path of a shipped SCT file by its stem, e.g. ``shipped_sct("pick_thermos")``."""
    return SHIPPED_SCT_DIR / f"{name}.json"


def shipped_names(kind: str) -> list[str]:
    """Stems of the shipped files of a kind: ``"sct"`` or ``"demos"``."""
    suffix = ".json" if kind == "sct" else ".npz"
    return sorted(p.stem for p in (ASSETS_DIR / kind).glob(f"*{suffix}"))


#: What a kind's files are called in messages: (with its article, plural).
_KIND_NAMES = {"sct": ("an SCT", "SCTs"), "demos": ("a demonstration", "demonstrations")}


def check_is_file(path: Path, kind: str) -> None:
    """Raise the loader's one-line error if ``path`` is a folder or missing (naming the
    shipped files of ``kind``, ``"sct"`` or ``"demos"``, and the closest of them).

    Raises:
        FileFormatError: ``path`` is a directory, or no file.
    """
    called, plural = _KIND_NAMES[kind]
    noun = called.split(" ", 1)[1]
    if path.is_dir():
        raise FileFormatError(f"{path}: is a directory, not {called} file")
    if not path.is_file():
        names = shipped_names(kind)
        raise FileFormatError(
            f"{path}: no such {noun} file{did_you_mean(path.stem, names)} (shipped {plural}, "
            f"by name: {', '.join(names)})"
        )


def find_shipped(text: str, kind: str) -> str:
    """``text`` if it names an existing file; else the shipped file it names, by its stem
    (``pick_cup``), its name (``pick_cup.json``) or the repository path
    (``assets/sct/pick_cup.json``, typed in another folder); else ``text`` unchanged, for the
    loader to say that it is missing. ``kind`` is ``"sct"`` or ``"demos"``."""
    typed = Path(text)
    if typed.exists():
        return text
    suffix = ".json" if kind == "sct" else ".npz"
    if typed.suffix not in ("", suffix) or typed.parent.as_posix() not in (".", f"assets/{kind}"):
        return text
    shipped = ASSETS_DIR / kind / f"{typed.stem}{suffix}"
    return str(shipped) if shipped.is_file() else text


def shown_path(path: str | Path) -> str:
    """``path`` relative to the data root if it is shipped data, else as given.

    Result files name the SCT they ran with; a shipped SCT is then written as
    ``assets/sct/pick_cup.json`` whatever the install location, so results stay comparable.
    """
    try:
        return Path(path).resolve().relative_to(ASSETS_DIR.parent).as_posix()
    except ValueError:
        return str(path)
