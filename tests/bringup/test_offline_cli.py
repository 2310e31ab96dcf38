"""eh-sim: help, an open-loop run writing CSV/JSON/PNG, one-line user errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eh_bringup.offline import main

HEADER = "t,r,r_d1,r_d2,r_d3,r_d4,x1,x2,x3,x4,x5,u"
EH_SIM = Path(sys.executable).parent / "eh-sim"


def test_help_lists_the_options() -> None:
    result = subprocess.run([str(EH_SIM), "--help"], capture_output=True, text=True, check=False, timeout=60)
    assert result.returncode == 0
    for option in (
        "--duration",
        "--no-disturbance",
        "--csv",
        "--json",
        "--plot",
        "--controller",
        "--set",
        "--quiet",
    ):
        assert option in result.stdout


def test_open_loop_run_writes_csv_json_and_png(tmp_path: Path) -> None:
    csv, report, figure = tmp_path / "run.csv", tmp_path / "run.json", tmp_path / "run.png"
    status = main(
        [
            "--controller",
            "open-loop",
            "--duration",
            "3",
            "--quiet",
            "--csv",
            str(csv),
            "--json",
            str(report),
            "--plot",
            str(figure),
        ]
    )
    assert status == 0
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert lines[0] == HEADER
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (3000, 12)
    assert np.allclose(np.diff(table[:, 0]), 1e-3)
    assert np.all(np.isfinite(table))
    assert np.ptp(table[:, 6]) > 1e-3  # the open-loop input moves the piston
    document = json.loads(report.read_text(encoding="utf-8"))
    assert document["controller"] == "open-loop"
    assert document["disturbance"] is True
    for key in ("rms_error_m", "max_error_m", "u_peak", "saturated_fraction", "control_variation"):
        assert np.isfinite(document["metrics"][key])
    assert document["metrics"]["saturated_fraction"] == 0.0
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_disturbance_changes_the_run_and_is_deterministic(tmp_path: Path) -> None:
    paths = [tmp_path / f"{name}.csv" for name in ("a", "b", "c")]
    base = ["--controller", "open-loop", "--duration", "1", "--quiet", "--reference", "hold"]
    assert main([*base, "--no-disturbance", "--csv", str(paths[0])]) == 0
    assert main([*base, "--no-disturbance", "--csv", str(paths[1])]) == 0
    assert main([*base, "--csv", str(paths[2])]) == 0
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert paths[0].read_bytes() != paths[2].read_bytes()


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(EH_SIM), *args], capture_output=True, text=True, check=False, timeout=120)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("mass: 24.0", "plant.mass: -24.0 is out of range"),
        ("supply_pressure: 1.03e+7", "plant.supply_pressure: 0.0 is out of range"),
    ],
)
def test_bad_plant_yaml_is_one_line_and_status_2(tmp_path: Path, edit: str, message: str) -> None:
    from eh_plant_sim.core import default_config_path

    text = default_config_path().read_text(encoding="utf-8")
    assert edit in text
    key = edit.split(":", maxsplit=1)[0]
    bad = "-24.0" if key == "mass" else "0.0"
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(edit, f"{key}: {bad}"), encoding="utf-8")
    result = run_cli("--controller", "open-loop", "--duration", "1", "--plant-config", str(path))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert result.stderr.startswith("eh-sim: error: ")
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_file_and_bad_values_are_user_errors(tmp_path: Path) -> None:
    missing = run_cli("--controller", "open-loop", "--plant-config", str(tmp_path / "none.yaml"))
    assert missing.returncode == 2
    assert missing.stderr.startswith("eh-sim: error: ")
    assert "cannot read" in missing.stderr
    negative = run_cli("--controller", "open-loop", "--duration", "-1")
    assert negative.returncode == 2
    assert negative.stderr.strip() == "eh-sim: error: --duration: -1.0 must be a positive number of seconds"
    preset = run_cli("--controller", "open-loop", "--set", "k1=3")
    assert preset.returncode == 2
    assert "apply to a controller" in preset.stderr


def test_controller_comparison_writes_metrics_per_controller_and_a_figure(tmp_path: Path) -> None:
    report, figure = tmp_path / "compare.json", tmp_path / "compare.png"
    args = ["--controller", "bcsm-hinf", "--compare", "pid", "--duration", "2.5", "--quiet"]
    assert main([*args, "--json", str(report), "--plot", str(figure)]) == 0
    document = json.loads(report.read_text(encoding="utf-8"))
    assert document["controller"] == "bcsm-hinf"
    assert set(document["compare"]) == {"pid"}
    for metrics in (document["metrics"], document["compare"]["pid"]):
        assert metrics["samples"] == 500
        assert 0.0 < metrics["rms_error_m"] <= metrics["max_error_m"]
        assert 0.0 <= metrics["saturated_fraction"] <= 1.0
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_unknown_controller_parameter_is_a_user_error() -> None:
    result = run_cli("--controller", "pid", "--set", "no_such_gain=1", "--duration", "1")
    assert result.returncode == 2
    assert result.stderr.startswith("eh-sim: error: pid")
    assert "no_such_gain" in result.stderr
    assert "Traceback" not in result.stderr
