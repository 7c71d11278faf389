"""DESIGN.md §2 dependency rule, checked on the source: the maths never imports sim or UI."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "sct_sim"

FORBIDDEN = {
    "learning": {"mujoco", "mink", "viser", "mjviser", "sct_sim.sim", "sct_sim.sct", "sct_sim.ui"},
    "constraints": {"mujoco", "mink", "viser", "mjviser", "sct_sim.sim", "sct_sim.sct",
                    "sct_sim.ui"},
    "sct": {"viser", "mjviser", "sct_sim.ui"},
    "sim": {"viser", "mjviser", "sct_sim.ui"},
    "users": {"viser", "mjviser", "sct_sim.ui"},
}


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif isinstance(node, ast.ImportFrom):  # relative: resolve against the file's package
            package = path.relative_to(PKG.parent).with_suffix("").parts[: -node.level]
            base = ".".join(package)
            names.add(f"{base}.{node.module}" if node.module else base)
            names.update(f"{base}.{alias.name}" for alias in node.names if not node.module)
    return names


def _violations(room: str) -> list[str]:
    bad = []
    for path in sorted((PKG / room).rglob("*.py")):
        for name in _imports(path):
            if any(name == f or name.startswith(f + ".") for f in FORBIDDEN[room]):
                bad.append(f"{path.relative_to(PKG)} imports {name}")
    return bad


@pytest.mark.parametrize("room", sorted(FORBIDDEN))
def test_dependency_rule(room):
    if not (PKG / room).is_dir():
        pytest.skip(f"sct_sim/{room} does not exist yet")
    assert _violations(room) == []


def test_only_cli_imports_ui():
    bad = [
        f"{p.relative_to(PKG)} imports {n}"
        for p in sorted(PKG.rglob("*.py"))
        if p.name != "cli.py" and "ui" not in p.relative_to(PKG).parts
        for n in _imports(p)
        if n == "sct_sim.ui" or n.startswith("sct_sim.ui.")
    ]
    assert bad == []
