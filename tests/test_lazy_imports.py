"""Packages import their names on first use (sct_sim.lazy), and ``sct-sim trials --help``
imports none of the trial machinery (issue #30: a CLI start near its imports)."""

from __future__ import annotations

import importlib
import subprocess
import sys
import textwrap

import pytest

from sct_sim.lazy import _type_checking_imports, lazy_exports

LAZY_PACKAGES = ("sct_sim.learning", "sct_sim.sim", "sct_sim.sct", "sct_sim.trials",
                 "sct_sim.ui", "sct_sim.users")


@pytest.mark.parametrize("name", LAZY_PACKAGES)
def test_every_exported_name_is_the_object_of_its_module(name):
    package = importlib.import_module(name)
    where = _type_checking_imports(package.__file__)
    assert sorted(where) == sorted(package.__all__)
    for attr, module in where.items():
        assert getattr(package, attr) is getattr(importlib.import_module(module), attr), attr
    assert set(package.__all__) <= set(dir(package))


def test_unknown_name_is_an_attribute_error():
    import sct_sim.sim

    with pytest.raises(AttributeError, match="no attribute 'Simulatoin'"):
        _ = sct_sim.sim.Simulatoin
    assert not hasattr(sct_sim.sim, "nothing_here")


def test_exports_that_disagree_with_the_imports_are_refused(tmp_path):
    init = tmp_path / "__init__.py"
    init.write_text(textwrap.dedent("""\
        from typing import TYPE_CHECKING
        if TYPE_CHECKING:
            from json import dumps, loads
    """))
    namespace = {"__name__": "pkg", "__file__": str(init), "__all__": ["dumps", "loads"]}
    getattr_, dir_ = lazy_exports(namespace)
    import json

    assert getattr_("loads") is json.loads and namespace["loads"] is json.loads
    assert {"dumps", "loads"} <= set(dir_())
    with pytest.raises(ImportError, match=r"differ in \['dump', 'loads'\]"):
        lazy_exports({**namespace, "__all__": ["dumps", "dump"]})


def test_an_error_inside_the_module_is_reported_not_hidden(tmp_path, monkeypatch):
    # A module that fails while importing with an AttributeError (an API gone from a
    # dependency) must not read as "no such name" (`from pkg import name` would then say only
    # "cannot import name" and import the module twice).
    package = tmp_path / "lazypkg"
    package.mkdir()
    (package / "__init__.py").write_text(textwrap.dedent("""\
        from typing import TYPE_CHECKING
        from sct_sim.lazy import lazy_exports
        if TYPE_CHECKING:
            from lazypkg.broken import thing
        __all__ = ["thing"]
        __getattr__, __dir__ = lazy_exports(globals())
    """))
    (package / "broken.py").write_text("import math\nthing = math.no_such_function()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ImportError, match=r"lazypkg\.thing: importing it from lazypkg\.broken "
                       r"failed: AttributeError: .*no_such_function") as info:
        exec("from lazypkg import thing")
    assert isinstance(info.value.__cause__, AttributeError)


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        check=True, capture_output=True, text=True,
    ).stdout
    return set(out.split())


HEAVY = {"mujoco", "mink", "scipy", "sklearn", "OpenGL", "viser", "tqdm"}


def test_trials_help_imports_no_simulation_or_learning():
    code = textwrap.dedent("""\
        import contextlib, io
        from sct_sim.cli import main
        with contextlib.redirect_stdout(io.StringIO()) as help_text:
            try:
                main(["trials", "--help"])
            except SystemExit:
                pass
        assert "--user" in help_text.getvalue() and "expert" in help_text.getvalue()
    """)
    assert _modules_after(code) & HEAVY == set()


# What no ``--help`` may import: the simulation, the IK, the page, the compiled kernels, the
# learning stack and the optional runners (issue #30: a help screen should not wait for them).
HELP_HEAVY = HEAVY | {"mjviser", "numba", "trimesh", "ray", "daqp", "websockets", "matplotlib",
                      "h5py", "torch"}
#: Commands whose parser names a registry or table that lives beside numpy code (the pilots
#: and correctors, the input profiles): numpy is the one import allowed.
NEEDS_NUMPY = {"trials", "sweep", "adapt", "teleop"}


def _help_argvs() -> list[list[str]]:
    from sct_sim.cli import BENCHMARKS, COMMANDS

    return [[], *([name] for name in COMMANDS), ["bench"],
            *(["bench", name] for name in BENCHMARKS)]


@pytest.mark.parametrize("argv", _help_argvs(), ids=lambda a: " ".join(a) or "sct-sim")
def test_help_imports_no_heavy_package(argv):
    # The real entry point in a fresh interpreter, as a user starts it.
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(f"""\
            import runpy, sys
            sys.argv = ["sct-sim", *{argv!r}, "--help"]
            try:
                runpy.run_module("sct_sim.cli", run_name="__main__")
            except SystemExit as exc:
                assert exc.code in (0, None), exc.code
            print("MODULES", " ".join(sys.modules))
        """)],
        check=True, capture_output=True, text=True,
    ).stdout
    usage, modules = out.rsplit("MODULES ", 1)
    assert usage.startswith("usage: sct-sim") and "--help" in usage
    loaded = {m.split(".")[0] for m in modules.split()}
    heavy = HELP_HEAVY if argv and argv[0] in NEEDS_NUMPY else HELP_HEAVY | {"numpy"}
    assert loaded & heavy == set()


def test_a_submodule_import_does_not_load_its_package_siblings():
    # The scenario table is a file list; importing it must not start MuJoCo through sim's
    # __init__ (the controller), nor the pilot registry the drinking scene.
    assert _modules_after("import sct_sim.sim.scenarios") & HEAVY == set()
    assert _modules_after("from sct_sim.users import PILOTS; assert 'expert' in PILOTS") \
        & HEAVY == set()
