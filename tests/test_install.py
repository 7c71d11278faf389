"""The installation: every module imports, the shipped data is found, the wheel carries it all."""

import importlib
import pkgutil
import sys
from pathlib import Path

import pytest

import sct_sim
from sct_sim import resources
from sct_sim.demos import DemoSet
from sct_sim.sct import SharedControlTemplate
from sct_sim.sim import SCENARIOS

REPO = Path(__file__).resolve().parents[1]
MODULES = sorted(m.name for m in pkgutil.walk_packages(sct_sim.__path__, "sct_sim."))


@pytest.mark.parametrize("name", MODULES)
def test_every_module_imports(name):
    # A dependency used but not declared fails here, with the module's name, at the top of
    # the report rather than deep inside one feature's test.
    importlib.import_module(name)


def test_the_walk_finds_the_modules_of_every_layer():
    # Guards the test above: a walk that found nothing would pass vacuously.
    for package in ("learning", "constraints", "sct", "sim", "users", "ui", "commands"):
        assert any(m.startswith(f"sct_sim.{package}.") for m in MODULES), package


def test_the_scenes_are_found_and_every_scenario_file_exists():
    for scenario in SCENARIOS.values():
        assert scenario.path.is_file(), scenario.path
        assert scenario.path.parent == resources.SCENES_DIR


def test_the_shipped_sct_files_and_demonstrations_load():
    for stem in ("pick_cup", "pick_cup_center", "pick_thermos"):
        sct = SharedControlTemplate.load(resources.shipped_sct(stem))
        assert [s.name for s in sct.states] == ["approach", "lift"]
    assert resources.shipped_sct("pick_cup") == resources.DEFAULT_SCT
    assert len(DemoSet.load(resources.SHIPPED_DEMOS).demos) >= 2


def test_shipped_paths_are_shown_relative_to_the_data_root(tmp_path):
    assert resources.shown_path(resources.DEFAULT_SCT) == "assets/sct/pick_cup.json"
    outside = tmp_path / "mine.json"
    assert resources.shown_path(outside) == str(outside)


@pytest.mark.skipif(sys.version_info < (3, 11), reason="tomllib is in the stdlib from 3.11")
def test_the_wheel_lists_every_package_and_every_data_file():
    import tomllib

    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    in_tree = {
        ".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "sct_sim").rglob("__init__.py")
    }
    assert in_tree <= listed, f"add to [tool.setuptools] packages: {sorted(in_tree - listed)}"
    mapped = {name: REPO / folder for name, folder in config["package-dir"].items()}
    assert set(mapped.values()) == {REPO / "scenes", REPO / "assets"}
    data = dict(config["package-data"])
    # PEP 561: the marker that tells type checkers the installed package carries its types.
    assert data.pop("sct_sim") == ["py.typed"] and (REPO / "sct_sim" / "py.typed").is_file()
    shipped = set()
    for package, patterns in data.items():
        root = mapped.get(package)
        parent = next((p for p in mapped if package.startswith(p + ".")), None)
        if root is None and parent is not None:  # sct_sim.assets.sct -> assets/sct
            root = mapped[parent].joinpath(*package[len(parent) + 1 :].split("."))
        elif root is None:  # a package of the source tree: sct_sim.ui -> sct_sim/ui
            root = REPO.joinpath(*package.split("."))
        for pattern in patterns:
            shipped |= set(root.glob(pattern))
    on_disk = {p for folder in mapped.values() for p in folder.rglob("*") if p.is_file()}
    # Files of the source tree that are not Python (the page's input script) ship too.
    on_disk |= {p for p in (REPO / "sct_sim").rglob("*") if p.is_file()
                and p.suffix not in {".py", ".pyc"} and p.name != "py.typed"
                and "__pycache__" not in p.parts}
    assert on_disk == shipped, f"not in the wheel: {sorted(map(str, on_disk - shipped))}"


def test_a_missing_data_folder_is_a_one_line_error(monkeypatch, tmp_path):
    fake = tmp_path / "site-packages" / "sct_sim"
    fake.mkdir(parents=True)
    monkeypatch.setattr(resources, "files", lambda _: fake)
    with pytest.raises(resources.MissingResourceError, match="the scenes/ data folder is missing"):
        resources._data_dir("scenes")
    (fake / "scenes").mkdir()
    assert resources._data_dir("scenes") == (fake / "scenes").resolve()  # inside the package wins
