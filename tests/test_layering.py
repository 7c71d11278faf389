"""docs/design.md §2.2 dependency rule, as the README's layout table writes it, checked on the
source.

Every row of the table names a module or package of ``sct_sim`` and what it may not import; a
module or package without a row fails, so a new one is documented before it lands.
"""

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "sct_sim"


def _layout() -> dict[str, set[str]]:
    """{module: names it may not import} from the README's "## Layout" table."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`sct_sim"):
            continue
        # A row may name several modules of one package: `sct_sim.ui.gateway`, `.access`.
        first, *more = re.findall(r"`([\w.]+)`", cells[0])
        for name in [first] + [first.rsplit(".", 1)[0] + m for m in more]:
            rows[name] = set(re.findall(r"`([\w.]+)`", cells[2]))
    return rows


LAYOUT = _layout()


def _files(module: str) -> list[Path]:
    path = PKG.parent / module.replace(".", "/")
    if path.is_dir():
        return sorted(path.rglob("*.py"))
    return [path.with_suffix(".py")]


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


def _violations(module: str) -> list[str]:
    bad = []
    for path in _files(module):
        for name in _imports(path):
            if name == module or name.startswith(module + "."):
                continue  # its own parts
            if any(name == f or name.startswith(f + ".") for f in LAYOUT[module]):
                bad.append(f"{path.relative_to(PKG.parent)} imports {name}")
    return bad


def test_the_table_has_the_rooms_of_the_design():
    for room in ("learning", "constraints", "sct", "sim", "users", "trials", "ui", "cli"):
        assert f"sct_sim.{room}" in LAYOUT
    assert {"mujoco", "mink", "viser"} <= LAYOUT["sct_sim.learning"]  # docs/design.md §2.2
    assert {"mujoco", "mink", "viser"} <= LAYOUT["sct_sim.constraints"]
    assert "viser" in LAYOUT["sct_sim.sct"]


@pytest.mark.parametrize("module", sorted(LAYOUT))
def test_no_module_imports_what_its_row_forbids(module):
    assert _files(module)[0].exists(), f"the README's layout names {module}, which does not exist"
    assert _violations(module) == []


def test_every_module_and_package_has_a_row():
    found = {f"sct_sim.{p.stem}" for p in PKG.glob("*.py") if p.name != "__init__.py"}
    found |= {f"sct_sim.{p.parent.name}" for p in PKG.glob("*/__init__.py")}
    assert sorted(found - set(LAYOUT)) == [], "add a row to the README's layout table"


def test_only_cli_imports_ui():
    bad = [
        f"{p.relative_to(PKG)} imports {n}"
        for p in sorted(PKG.rglob("*.py"))
        if p.name != "cli.py" and "ui" not in p.relative_to(PKG).parts
        for n in _imports(p)
        if n == "sct_sim.ui" or n.startswith("sct_sim.ui.")
    ]
    assert bad == []
