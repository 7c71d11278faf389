"""docs/results.md is generated from the JSON files in docs/ and must match them: a stale
results page fails here (run ``python scripts/make_results.py``). Links in the README and the
docs must point to files that exist."""

import importlib.util
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
SCRIPT = REPO / "scripts" / "make_results.py"
sys.path.insert(0, str(SCRIPT.parent))  # as running the script does: its sections' package
spec = importlib.util.spec_from_file_location("make_results", SCRIPT)
make_results = importlib.util.module_from_spec(spec)
sys.modules["make_results"] = make_results
spec.loader.exec_module(make_results)
from results_doc.common import USERS, Docs  # noqa: E402
from results_doc.drink import readme_drink_rows  # noqa: E402

STALE = "docs/results.md differs from the data: run python scripts/make_results.py and commit it"


def test_results_md_is_what_the_data_gives(tmp_path):
    out = tmp_path / "results.md"
    assert make_results.main(["--docs", str(DOCS), "--out", str(out)]) == 0
    assert out.read_text() == (DOCS / "results.md").read_text(), STALE
    assert make_results.main(["--docs", str(DOCS), "--check"]) == 0


def test_check_fails_on_a_stale_file(tmp_path, capsys):
    stale = tmp_path / "results.md"
    stale.write_text((DOCS / "results.md").read_text().replace("50/50", "49/50", 1))
    assert make_results.main(["--docs", str(DOCS), "--out", str(stale), "--check"]) == 1
    assert "is stale" in capsys.readouterr().err


def test_every_measurement_file_is_shown():
    """A JSON file in docs/ that the results page ignores is a measurement nobody sees."""
    _, used = make_results.render(DOCS)
    on_disk = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.json")}
    assert on_disk == used, f"not in docs/results.md: {sorted(on_disk - used)}"


LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchors(page: Path) -> set[str]:
    """The heading anchors GitHub gives a Markdown page ("## 6. Measuring" -> 6-measuring)."""
    heads = re.findall(r"^#+ (.+)$", page.read_text(), flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def test_links_point_to_files_and_headings_that_exist():
    pages = [REPO / "README.md", *sorted(DOCS.glob("*.md"))]
    missing = []
    for page in pages:
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+://", target):
                continue
            name, _, fragment = target.partition("#")
            path = (page.parent / name).resolve() if name else page
            if not path.exists():
                missing.append(f"{page.relative_to(REPO)}: {target}")
            elif fragment and path.suffix == ".md" and fragment not in anchors(path):
                missing.append(f"{page.relative_to(REPO)}: {target} (no such heading)")
    assert missing == []


CITATION = re.compile(r"docs/design\.md((?:,? ?§\d+(?:\.\d+)?(?:–§\d+(?:\.\d+)?)?)+)")


def test_design_citations_name_sections_that_exist():
    """Every "docs/design.md §N" in the code names a numbered heading of docs/design.md."""
    heads = re.findall(r"^#+ (\d+(?:\.\d+)?)\.? ", (DOCS / "design.md").read_text(), flags=re.M)
    sections = set(heads)
    cited, missing = 0, []
    for folder in ("sct_sim", "scripts", "tests", "examples"):
        for path in sorted((REPO / folder).rglob("*.py")):
            for refs in CITATION.findall(path.read_text()):
                for number in re.findall(r"§(\d+(?:\.\d+)?)", refs):
                    cited += 1
                    if number not in sections:
                        missing.append(f"{path.relative_to(REPO)}: §{number}")
    assert cited > 30 and missing == []


def test_the_readme_drink_table_is_the_data():
    """The README quotes the drinking trials; its numbers must be docs/'s."""
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    start = lines.index(DRINK_HEADER)
    rows = [line for line in lines[start + 2:] if line.startswith("|")]
    rows = rows[: len(USERS)]
    assert [r.split("|")[1].strip() for r in rows] == [f"`{u}`" for u in USERS]
    assert rows == readme_drink_rows(Docs(DOCS))


DRINK_HEADER = "| pilot | drink SCT | median s | mode switching | median s | switches |"
