"""Run the benchmarks: ``python -m eh_bringup.bench [NAME ...]`` (``make bench`` runs all).

Every benchmark prints its figures (medians, percentiles, ratios measured
side by side in one run) and asserts nothing: timings on a shared 2-core
machine vary from run to run, so they are reported, not tested.

``--markdown FILE`` also writes each benchmark's printed output into FILE,
between the markers ``<!-- bench:NAME start -->`` and ``<!-- bench:NAME end -->``
(with the command, the UTC date, the host name (``uname -n``) and ``nproc``), so the
tables of docs/performance.md come from a run, not from hand edits. Text
outside the markers is left as it is; a benchmark without markers yet gets a
new section at the end of the file.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib
import io
import os
import platform
import shlex
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TextIO

BENCHMARKS: dict[str, str] = {
    "plant": "one 1 ms plant step: cost per variant (issue 2)",
    "reference": "Chen reference: integration error, cost per sample, statistics (issue 2)",
    "controller": "tracking per controller and the naive sampled law; step cost (issue 3)",
    "closed_loop": "20 s offline closed loop: speed against real time (issue 3)",
    "delay": "tracking when every command is applied 0..3 periods late (issues 3, 4)",
    "robustness": "200 perturbed plants per controller: median/worst RMS (issue 3)",
    "sensors": "rig sensors, no velocity sensor: goals, estimators, Monte Carlo (issue 15)",
    "identify": "identify the plant from a 20 s bag: time, accuracy, identified vs paper design (issue 16)",
    "loop": "eh-bringup's real-time run per layout, idle and with a CPU hog; lockstep speed (issues 12, 13)",
    "realtime": "1 kHz real-time loop: ticks on time, jitter, latency, CPU (issue 4)",
    "lockstep": "three-process lockstep loop: sim seconds per wall second (issue 4)",
    "recorder": "recorder under 1 kHz load on every topic: drops, throughput, CPU (issue 5)",
    "faults": "SIGKILL of each loop process: survivors' reaction, profile vs none, DDS CPU (issue 11)",
    "gaps": "sensor gaps with a separate driver: safe at once, or step/hold for a while (issue 13)",
    "live": "watching live: decimator cost; the loop with eh-live and a (stalled) client (issue 32)",
    "estop": "latched e-stop per layout (centred, latched, back to tracking); plausibility faults (issue 29)",
    "envelope": "a reference 1.5x the stroke, envelope on and off: excursion, end-stop impacts (issue 29)",
    "season": "a season of bags: streaming memory and speed, Dask speed-up, fleet, alarms (issue 31)",
    "ros2_control": "a ros2_control rig (the stand-in): tracking, faults, the safe command (issue 30)",
}


def start_marker(name: str) -> str:
    """The line that opens the generated section of benchmark ``name``."""
    return f"<!-- bench:{name} start -->"


def end_marker(name: str) -> str:
    """The line that closes the generated section of benchmark ``name``."""
    return f"<!-- bench:{name} end -->"


def section_body(name: str, output: str, *, command: str, date: str, host: str, cpus: int) -> str:
    """The generated text of one benchmark: command, date, machine and its output in a code block."""
    fence = "````" if "```" in output else "```"
    return (
        f"`{command}` ({date}, host `{host}`, {cpus} CPUs; written by `--markdown`, do not edit)\n\n"
        f"{fence}text\n{output.rstrip()}\n{fence}\n"
    )


def rewrite_sections(text: str, sections: Mapping[str, str]) -> str:
    """Replace, in markdown ``text``, each named section's body between its markers.

    Everything outside the markers is kept byte for byte. A name without
    markers in ``text`` is appended at the end as ``### bench NAME`` with its
    markers. Raises ValueError when a start marker has no end marker after it
    or a marker appears twice.
    """
    for name, body in sections.items():
        start, end = start_marker(name), end_marker(name)
        if text.count(start) > 1 or text.count(end) > 1:
            raise ValueError(f"markers of bench {name!r} appear more than once")
        block = f"{start}\n{body.rstrip()}\n{end}"
        if start not in text and end not in text:
            sep = "" if not text or text.endswith("\n\n") else ("\n" if text.endswith("\n") else "\n\n")
            text = f"{text}{sep}### bench {name}\n\n{block}\n"
            continue
        i, j = text.find(start), text.find(end)
        if i < 0 or j < i:
            raise ValueError(f"bench {name!r}: start marker without an end marker after it (or the reverse)")
        text = text[:i] + block + text[j + len(end) :]
    return text


class _Tee(io.TextIOBase):
    """Write to the terminal and keep a copy (the benchmark's output for --markdown)."""

    def __init__(self, out: TextIO) -> None:
        self._out = out
        self.copy = io.StringIO()

    def write(self, data: str) -> int:
        self._out.write(data)
        self.copy.write(data)
        return len(data)

    def flush(self) -> None:
        self._out.flush()


def split_argv(argv: list[str]) -> tuple[list[str], list[str]]:
    """The dispatcher's arguments and a benchmark's own: ``faults --kills 30 --markdown F`` gives
    ``(['faults', '--markdown', 'F'], ['--kills', '30'])``. The benchmark names come first; from the
    first other word on, everything but ``--markdown FILE`` and ``--options NAME=ARGS`` (the
    dispatcher's, wherever they stand) is the benchmark's."""
    own: list[str] = []
    extra: list[str] = []
    words = iter(argv)
    for word in words:
        if word in ("--markdown", "--options"):
            own += [word, next(words, "")]
        elif word.startswith(("--markdown=", "--options=")) or (not extra and _dispatchers(word, own)):
            own.append(word)
        else:
            extra.append(word)
    return own, extra


def _dispatchers(word: str, own: list[str]) -> bool:
    """A leading word the dispatcher takes: a benchmark name, or -h before any name."""
    return word in BENCHMARKS or (word in ("-h", "--help") and not any(w in BENCHMARKS for w in own))


def main(argv: list[str] | None = None) -> int:
    """Run the named benchmarks (all by default) one after the other."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench",
        description="Run the EH stack's benchmarks; each prints a table of measured figures.",
        epilog="\n".join(f"  {name:12s} {text}" for name, text in BENCHMARKS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="benchmarks to run (default: all); one NAME may be followed by its own options, "
        "e.g. faults --kills 30 (python -m eh_bringup.bench NAME --help lists them)",
    )
    parser.add_argument(
        "--markdown",
        type=Path,
        metavar="FILE",
        help="also write each benchmark's output between its markers in this markdown file",
    )
    parser.add_argument(
        "--options",
        action="append",
        default=[],
        metavar="NAME=ARGS",
        help="options for one benchmark instead of its defaults, e.g. loop='--duration 30 --rounds 2'",
    )
    own, extra = split_argv(sys.argv[1:] if argv is None else list(argv))
    if extra and own and own[0] in BENCHMARKS and any(a in ("-h", "--help") for a in extra):
        # `python -m eh_bringup.bench faults --help`: the benchmark's own options, not the dispatcher's.
        sys.argv = [f"python -m eh_bringup.bench {own[0]}", "--help"]
        importlib.import_module(f"eh_bringup.bench.{own[0]}").main()
        return 0
    args = parser.parse_args(own)
    options: dict[str, list[str]] = {}
    for item in args.options:
        name, sep, text = item.partition("=")
        if not sep or name not in BENCHMARKS:
            parser.error(f"--options {item!r}: expected NAME=ARGS with NAME one of {', '.join(BENCHMARKS)}")
        options[name] = shlex.split(text)
    unknown = [name for name in args.names if name not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark {unknown[0]!r}; choose from {', '.join(BENCHMARKS)}")
    if extra:
        # One benchmark named: what follows its name is its own options
        # (`python -m eh_bringup.bench faults --kills 30`), as --options faults='--kills 30'.
        if len(args.names) != 1 or args.names[0] in options:
            parser.error(
                f"unrecognized arguments: {' '.join(extra)} (a benchmark's own options follow its name "
                "when it is the only one named; for several use --options NAME=ARGS)"
            )
        options[args.names[0]] = extra
    if args.markdown is not None and not args.markdown.is_file():
        parser.error(f"--markdown: no such file {str(args.markdown)!r}")
    failed: list[str] = []
    for name in args.names or list(BENCHMARKS):
        print(f"\n=== bench {name}: {BENCHMARKS[name]} ===", flush=True)
        start = time.perf_counter()
        tee = _Tee(sys.stdout)
        try:
            module = importlib.import_module(f"eh_bringup.bench.{name}")
            # Each benchmark parses its own options: its defaults, or what --options gave it.
            sys.argv = [f"eh_bringup.bench.{name}", *options.get(name, [])]
            with contextlib.redirect_stdout(tee):
                module.main()
        except Exception as err:  # one failing benchmark must not hide the others
            failed.append(name)
            print(f"bench {name} failed: {type(err).__name__}: {err}", flush=True)
        wall = time.perf_counter() - start
        print(f"(bench {name}: {wall:.1f} s wall)", flush=True)
        if args.markdown is not None and name not in failed:
            # Written after each benchmark, so a later failure or Ctrl-C keeps the earlier sections.
            date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
            body = section_body(
                name,
                f"{tee.copy.getvalue().rstrip()}\n({wall:.1f} s wall)",
                command=(
                    " ".join([f"python -m eh_bringup.bench.{name}", *map(shlex.quote, options[name])])
                    if name in options
                    else f"python -m eh_bringup.bench {name}"
                ),
                date=date,
                host=platform.node(),
                cpus=len(os.sched_getaffinity(0)),  # as nproc counts them
            )
            text = args.markdown.read_text(encoding="utf-8")
            args.markdown.write_text(rewrite_sections(text, {name: body}), encoding="utf-8")
    if failed:
        print(f"\nbenchmarks that failed: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
