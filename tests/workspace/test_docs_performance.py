"""docs/performance.md says what is true now: dated figures with their commands, generated sections last.

Its headline table gives, per row, the figure's command (in backticks) and the UTC date it was
measured; the benchmarks' generated sections (between ``<!-- bench:NAME start/end -->``) are the
file's last part, where ``--markdown`` appends a benchmark without markers yet; every marker in the
docs names a benchmark the dispatcher knows, and the file rewrites cleanly. The dated history is in
docs/journal.md, which says at its top in which order it grows.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from eh_bringup.bench import __main__ as bench

ROOT = Path(__file__).resolve().parents[2]
PERFORMANCE = ROOT / "docs" / "performance.md"
JOURNAL = ROOT / "docs" / "journal.md"
GENERATED = "## Generated benchmark sections"
DATE = re.compile(r"\b20\d\d-\d\d-\d\d\b")


def table_rows(text: str, heading: str) -> list[list[str]]:
    """The body rows (cells) of the first table under ``heading``."""
    section = text.split(heading + "\n", 1)[1]
    rows = []
    for line in section.splitlines():
        if line.startswith("|"):
            rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
        elif rows:
            break
    return rows[2:]  # header and the |---| line out


def test_headline_rows_have_a_command_and_a_date() -> None:
    rows = table_rows(PERFORMANCE.read_text(encoding="utf-8"), "## Headline figures")
    assert len(rows) >= 8
    for cells in rows:
        figure, measured_by, date = cells[0], cells[-2], cells[-1]
        assert "`" in measured_by, f"{figure}: no command"
        assert DATE.search(date), f"{figure}: no date ({date!r})"


def test_generated_sections_come_last() -> None:
    text = PERFORMANCE.read_text(encoding="utf-8")
    assert text.count(GENERATED) == 1
    tail = text.split(GENERATED, 1)[1]
    headings = re.findall(r"^(#{1,6}) (.+)$", tail, flags=re.MULTILINE)
    others = [h for level, h in headings if not (level == "###" and h.startswith("bench "))]
    assert not others, f"hand-written sections after the generated ones: {others}"
    assert tail.rstrip().endswith("end -->"), "text after the last generated section"


@pytest.mark.parametrize("doc", sorted((ROOT / "docs").glob("*.md")), ids=lambda p: p.name)
def test_markers_name_benchmarks_and_rewrite(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    names = set(re.findall(r"^<!-- bench:(\w+) (?:start|end) -->$", text, flags=re.MULTILINE))
    assert names <= set(bench.BENCHMARKS), names - set(bench.BENCHMARKS)
    sections = {name: f"new {name}" for name in names}
    rewritten = bench.rewrite_sections(text, sections)  # raises on a broken pair
    assert all(f"<!-- bench:{n} start -->\nnew {n}\n<!-- bench:{n} end -->" in rewritten for n in names)


def test_the_journal_says_its_order() -> None:
    top = JOURNAL.read_text(encoding="utf-8").split("\n## ", 1)[0]
    assert "append-only" in top.lower()
    assert "oldest first" in top.lower()
    dates = re.findall(r"^## (20\d\d-\d\d-\d\d)", JOURNAL.read_text(encoding="utf-8"), flags=re.MULTILINE)
    assert dates == sorted(dates), dates
