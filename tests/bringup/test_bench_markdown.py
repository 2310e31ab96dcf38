"""``python -m eh_bringup.bench --markdown FILE``: the generated sections between markers (pure rewrite)."""

from __future__ import annotations

from pathlib import Path

import pytest

from eh_bringup.bench import __main__ as bench

DOC = """# Performance

Hand-written text before.

<!-- bench:plant start -->
old plant output
<!-- bench:plant end -->

Hand-written text between, with a `code span`.

<!-- bench:reference start -->
old reference output
<!-- bench:reference end -->
Tail text.
"""


def test_rewrite_replaces_only_between_markers() -> None:
    out = bench.rewrite_sections(DOC, {"plant": "new plant\ntable"})
    assert "old plant output" not in out
    assert "<!-- bench:plant start -->\nnew plant\ntable\n<!-- bench:plant end -->" in out
    # Everything outside the plant markers is unchanged, byte for byte.
    before, after = (
        DOC.split("<!-- bench:plant start -->", maxsplit=1)[0],
        DOC.split("<!-- bench:plant end -->")[1],
    )
    assert out.startswith(before)
    assert out.endswith(after)
    assert "old reference output" in out


def test_rewrite_is_idempotent_and_handles_several() -> None:
    sections = {"plant": "P", "reference": "R"}
    once = bench.rewrite_sections(DOC, sections)
    assert bench.rewrite_sections(once, sections) == once
    assert "Hand-written text between, with a `code span`." in once
    assert once.endswith("<!-- bench:reference end -->\nTail text.\n")


def test_missing_section_is_appended_with_markers() -> None:
    out = bench.rewrite_sections(DOC, {"delay": "D"})
    assert out.startswith(DOC)
    assert out.endswith("### bench delay\n\n<!-- bench:delay start -->\nD\n<!-- bench:delay end -->\n")
    # The appended section is found (and replaced, not duplicated) next time.
    again = bench.rewrite_sections(out, {"delay": "D2"})
    assert again.count("<!-- bench:delay start -->") == 1
    assert "\nD2\n" in again


@pytest.mark.parametrize(
    "broken",
    [
        "<!-- bench:plant start -->\nno end\n",
        "<!-- bench:plant end -->\n<!-- bench:plant start -->\n",
        "<!-- bench:plant start -->\n<!-- bench:plant end -->\n<!-- bench:plant start -->\n",
    ],
)
def test_broken_markers_are_refused(broken: str) -> None:
    with pytest.raises(ValueError, match="plant"):
        bench.rewrite_sections(broken, {"plant": "x"})


def test_section_body_names_command_date_machine_and_fences_output() -> None:
    body = bench.section_body(
        "plant", "a | b\n```inner```", command="python -m eh_bringup.bench plant", date="D", host="H", cpus=2
    )
    assert body.startswith("`python -m eh_bringup.bench plant` (D, host `H`, 2 CPUs;")
    assert "````text\na | b\n```inner```\n````" in body  # a longer fence than the output's own


def test_markdown_run_writes_the_benchmark_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """main() with --markdown tees a benchmark's print()s into its section (a stub benchmark)."""
    import sys
    import types

    stub = types.ModuleType("eh_bringup.bench.stubbench")

    def stub_main() -> None:
        print("figure 42 us")

    stub.main = stub_main  # type: ignore[attr-defined]
    monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() sets sys.argv for each benchmark
    monkeypatch.setitem(sys.modules, "eh_bringup.bench.stubbench", stub)
    monkeypatch.setitem(bench.BENCHMARKS, "stubbench", "a stub")
    doc = tmp_path / "perf.md"
    doc.write_text("# P\n\nkept\n", encoding="utf-8")
    assert bench.main(["--markdown", str(doc), "stubbench"]) == 0
    text = doc.read_text(encoding="utf-8")
    assert text.startswith("# P\n\nkept\n")
    inside = text.split("<!-- bench:stubbench start -->")[1].split("<!-- bench:stubbench end -->")[0]
    assert "figure 42 us" in inside
    assert "`python -m eh_bringup.bench stubbench`" in inside


def test_markdown_file_must_exist(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        bench.main(["--markdown", str(tmp_path / "absent.md"), "plant"])


def test_one_benchmark_takes_its_own_options_after_its_name(monkeypatch: pytest.MonkeyPatch) -> None:
    """`python -m eh_bringup.bench NAME --opt V` hands --opt V to NAME, as --options NAME='--opt V'."""
    import sys
    import types

    seen: list[list[str]] = []
    stub = types.ModuleType("eh_bringup.bench.stubbench")
    stub.main = lambda: seen.append(list(sys.argv[1:]))  # type: ignore[attr-defined]
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.setitem(sys.modules, "eh_bringup.bench.stubbench", stub)
    monkeypatch.setitem(bench.BENCHMARKS, "stubbench", "a stub")
    assert bench.main(["stubbench", "--kills", "30", "--roles", "simulator"]) == 0
    assert seen == [["--kills", "30", "--roles", "simulator"]]
    with pytest.raises(SystemExit) as err:  # two benchmarks: whose options would these be?
        bench.main(["stubbench", "plant", "--kills", "30"])
    assert err.value.code == 2


def test_benchmark_help_is_the_benchmarks_own(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """`python -m eh_bringup.bench faults --help` lists the faults benchmark's options."""
    import sys

    monkeypatch.setattr(sys, "argv", list(sys.argv))
    with pytest.raises(SystemExit) as err:  # argparse exits 0 after printing the help
        bench.main(["faults", "--help"])
    assert err.value.code == 0
    assert "--kills" in capsys.readouterr().out


def test_split_argv_keeps_the_dispatchers_options_wherever_they_stand() -> None:
    own, extra = bench.split_argv(["faults", "--kills", "30", "--markdown", "docs/performance.md"])
    assert own == ["faults", "--markdown", "docs/performance.md"]
    assert extra == ["--kills", "30"]
    assert bench.split_argv(["--markdown=F", "plant", "reference"]) == (
        ["--markdown=F", "plant", "reference"],
        [],
    )
    # A name after the first option is the benchmark's word, not a second benchmark.
    assert bench.split_argv(["loop", "--variants", "default", "plant"])[1] == [
        "--variants",
        "default",
        "plant",
    ]
