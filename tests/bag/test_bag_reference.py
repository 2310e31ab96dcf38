"""The committed reference bag: a 3 s lockstep run of the default loop, replayed and reported.

The bag was recorded with ``eh-bringup run --mode lockstep --duration 3``
(bcsm-hinf with its default preset, the Chen reference, the simulation
plant); see bags/README.md. Replay recomputes the commands with today's
controller core and preset, so a deliberate change of the default preset
or plant means re-recording the bag (the command is in the README).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from eh_bag import cli
from eh_bag.info import bag_info
from eh_bag.replay import replay
from eh_bag.report import make_report
from eh_bringup import offline
from eh_msgs_py import topics as contract

REFERENCE = Path(__file__).resolve().parents[2] / "bags" / "reference"
SIM_DURATION_S = 3.0


def test_reference_bag_is_small_complete_and_lockstep() -> None:
    info = bag_info(REFERENCE, progress=False)
    assert sum(f["bytes"] for f in info["files"]) < 2_000_000
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert set(counts) == {t.resolve() for t in contract.ALL_TOPICS}
    assert counts["/clock"] > 0
    assert counts["/diagnostics"] > 0


def test_replay_reproduces_the_recorded_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--no-progress", "replay", str(REFERENCE), "--check"]) == 0, capsys.readouterr().out
    result = replay(REFERENCE, progress=False)
    assert result.mode == "lockstep"
    assert result.comparison.ticks == round(SIM_DURATION_S / contract.CONTROL_PERIOD_S)
    assert result.comparison.held == 0
    assert result.comparison.max_abs_diff <= 1e-12


def test_report_metrics_equal_the_offline_closed_loop(tmp_path: Path) -> None:
    report = make_report(REFERENCE, tmp_path / "report", progress=False)
    assert (
        offline.main(["--duration", str(SIM_DURATION_S), "--json", str(tmp_path / "sim.json"), "--quiet"])
        == 0
    )
    simulated = json.loads((tmp_path / "sim.json").read_text())["metrics"]
    assert report.metrics == pytest.approx(simulated, rel=1e-9)
    assert report.missing == []
    assert (tmp_path / "report" / "trace.csv").read_text().splitlines()[
        0
    ] == "t,r,r_d1,r_d2,r_d3,r_d4,x1,x2,x3,x4,x5,u"
