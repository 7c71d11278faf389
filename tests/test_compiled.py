"""The compiled functions' cache (sct_sim.compiled): one folder per digest of every module with
compiled code, so that an edit of a module whose functions another module's carry compiled in
starts a new cache; and no writable folder means compiling in each process, not failing."""

import ast
from pathlib import Path

import numpy as np

import sct_sim
from sct_sim import compiled

PACKAGE = Path(sct_sim.__file__).resolve().parent


def test_the_digest_lists_every_module_with_compiled_functions():
    using = set()
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        if any(isinstance(n, ast.ImportFrom) and n.module == "sct_sim.compiled"
               and "compiled" in {a.name for a in n.names} for n in ast.walk(tree)):  # fmt: skip
            using.add(path.relative_to(PACKAGE).as_posix())
    assert using, "no module imports sct_sim.compiled: the walk is broken"
    assert sorted(using | {"compiled.py"}) == sorted(compiled.SOURCES)


def test_an_edit_of_any_listed_module_changes_the_digest(tmp_path):
    for name in compiled.SOURCES:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes((PACKAGE / name).read_bytes())
    digest = compiled.source_digest(tmp_path)
    assert digest == compiled.source_digest(PACKAGE)
    for name in compiled.SOURCES:
        original = (tmp_path / name).read_bytes()
        (tmp_path / name).write_bytes(original + b"\n# an edit\n")
        assert compiled.source_digest(tmp_path) != digest, name
        (tmp_path / name).write_bytes(original)


def test_the_first_writable_folder_is_used_and_none_means_no_cache(tmp_path):
    blocked = tmp_path / "a file"
    blocked.write_text("")  # a folder cannot be made under a file, not even by root
    free = tmp_path / "free"
    (free / "old").mkdir(parents=True)
    assert compiled.cache_folder([blocked / "x", free], "abc") == free / "abc"
    assert (free / "old").exists()  # another digest's folder, recently used: kept
    assert compiled.cache_folder([blocked / "x", blocked / "y"], "abc") is None


def test_without_a_cache_folder_functions_still_compile(monkeypatch):
    monkeypatch.setattr(compiled, "_FOLDER", None)

    @compiled.compiled
    def twice(x: float) -> float:
        return 2.0 * x

    assert twice(np.float64(1.5)) == 3.0
    assert not twice._cache_hits and type(twice._cache).__name__ == "NullCache"


def test_unreadable_sources_mean_no_cache_not_a_failed_import(monkeypatch):
    def unreadable(package=None):
        raise OSError("not a folder")

    monkeypatch.setattr(compiled, "source_digest", unreadable)
    assert compiled._folder() is None


def test_touching_names_the_groups_in_contact_and_compiles_once():
    """Against the groups' geom lists, on random contact lists of 0, 1 and 6 rows given as
    MuJoCo gives them (a strided view from two contacts on, contiguous below): the same flags,
    and one compiled version of the loop whatever the layout."""
    from types import SimpleNamespace

    from sct_sim.sim import load_scenario
    from sct_sim.sim.contacts import CONTACT_GROUPS, ContactGroups, _touching

    sim = load_scenario("drink")  # with a person: every group has geoms
    groups = ContactGroups(sim.model)
    members = {name: set(groups.geom_ids(name).tolist()) for name in
               {g for pair in CONTACT_GROUPS.values() for g in pair}}  # fmt: skip
    rng = np.random.default_rng(0)
    for n in [0, 1, 6] * 40:
        rows = np.zeros((n, 5), dtype=np.int32)
        rows[:, :2] = rng.integers(0, sim.model.ngeom, (n, 2))
        data = SimpleNamespace(contact=SimpleNamespace(geom=rows[:, :2]), ncon=n)
        got = groups.touching(data)
        for flag, (x, y) in CONTACT_GROUPS.items():
            x_set, y_set = members[x], members[y]
            want = any((a in x_set and b in y_set) or (a in y_set and b in x_set)
                       for a, b in rows[:, :2].tolist())  # fmt: skip
            assert getattr(got, flag) == want, (flag, rows[:, :2])
    assert len(_touching.signatures) == 1, _touching.signatures
