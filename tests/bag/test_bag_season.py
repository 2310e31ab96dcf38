"""``eh-bag season`` on a small season of real bags recorded through the nodes (composed lockstep runs).

Two rigs, by the recorder's ``rig_id``: rig-a runs once on the nominal plant, then twice with its
valve's flow gain gamma at 0.7 (a worn valve: a plant file of its own); rig-b twice on the nominal
plant. With ``--baseline 1`` the first run of each rig is its baseline, so:

- after the first four bags (the local cluster of 2 workers): no alarm yet (one changed run is not
  a change: the clipped z-score of one run stays below the CUSUM's threshold);
- adding rig-a's third run and a corrupt bag (``dask scheduler`` and two ``dask worker`` processes
  on 127.0.0.1 started by the test): only those two are analysed, the corrupt one is a row with its
  error, and rig-a's gamma alarms as a step of about -30 % from its second run; rig-b never alarms.

Also: the bag's fleet data (metadata.yaml and the MCAP record) and ``eh-bag info`` showing them.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from eh_bringup.bringup import RunOptions, run_stack
from eh_msgs_py.config import config_file
from eh_msgs_py.runtime.environment import lease_domain

BIN = Path(sys.executable).parent
GAMMA_FACTOR = 0.7
RUNS = (("rig-a", "a1", 1.0), ("rig-a", "a2", GAMMA_FACTOR), ("rig-b", "b1", 1.0), ("rig-b", "b2", 1.0))
LATE = ("rig-a", "a3", GAMMA_FACTOR)
DURATION_S = 3.0


def _plant_file(folder: Path, factor: float) -> Path:
    document = yaml.safe_load(config_file("eh_plant_sim", "plant.yaml").read_text(encoding="utf-8"))
    document["plant"]["gamma"] = float(document["plant"]["gamma"]) * factor
    path = folder / f"plant-gamma-{factor:g}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


def _record(root: Path, domain: int, rig: str, name: str, factor: float) -> Path:
    run_dir = root / "runs" / name
    params: dict[str, dict[str, Any]] = {"recorder_node": {"rig_id": rig}}
    if factor != 1.0:
        params["plant_sim_node"] = {"config_file": str(_plant_file(root, factor))}
    bag = root / "bags" / rig / name
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=DURATION_S,
            record=True,
            run_dir=run_dir,
            bag_dir=bag,
            progress=False,
            domain_id=domain,
            node_params=params,
        )
    )
    assert result.completed, f"the run {name} did not complete; logs in {run_dir}"
    return bag


@pytest.fixture(scope="module")
def season_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The five runs recorded through the nodes, in wall-clock order (a3 last)."""
    root = tmp_path_factory.mktemp("season")
    bags: dict[str, Path] = {}
    with lease_domain() as lease:
        for rig, name, factor in (*RUNS, LATE):
            bags[name] = _record(root, lease.domain_id, rig, name, factor)
    # a3 is added later: keep it out of the folders the first season reads.
    late = root / "later" / "a3"
    late.parent.mkdir()
    shutil.move(bags["a3"], late)
    bags["a3"] = late
    return bags


def _season(args: list[str]) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.run(
        [str(BIN / "eh-bag"), "season", *args],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
        check=False,
    )


def _rows(out: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    rows: list[dict[str, Any]] = pq.read_table(out / "runs.parquet").to_pylist()
    return rows


@pytest.fixture(scope="module")
def first_season(season_bags: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The season of the first four bags on the default local cluster (2 workers)."""
    out = tmp_path_factory.mktemp("season-out") / "out"
    folders = sorted({str(season_bags[name].parent) for _, name, _ in RUNS})
    done = _season([*folders, "--out", str(out), "--workers", "2", "--baseline", "1"])
    assert done.returncode == 0, done.stderr
    return out, done.stderr


def test_the_recorder_files_each_bag_for_the_fleet(season_bags: dict[str, Path]) -> None:
    from mcap.reader import make_reader

    from eh_bag.storage import FLEET_METADATA, read_metadata

    custom = read_metadata(season_bags["a2"])["custom_data"]
    assert custom["rig_id"] == "rig-a"
    assert custom["namespace"] == "/eh"
    assert custom["plant_file"].endswith(f"plant-gamma-{GAMMA_FACTOR:g}.yaml")
    nominal = read_metadata(season_bags["a1"])["custom_data"]
    assert nominal["plant_file"] == ""
    assert nominal["config_hash"] != custom["config_hash"]  # another plant file, another hash
    assert nominal["config_hash"] == read_metadata(season_bags["b1"])["custom_data"]["config_hash"]
    # Wall-clock starts, in lockstep too: the runs were recorded one after the other, a minute apart at most.
    starts = [int(read_metadata(season_bags[n])["custom_data"]["start_wall_ns"]) for n in ("a1", "a2", "b1")]
    assert starts == sorted(starts)
    assert abs(starts[0] - time.time_ns()) < 3600 * 10**9
    part = next(season_bags["a2"].glob("*.mcap"))
    with part.open("rb") as stream:
        records = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    assert records[FLEET_METADATA]["rig_id"] == "rig-a"
    assert records[FLEET_METADATA]["config_hash"] == custom["config_hash"]
    info = subprocess.run(
        [str(BIN / "eh-bag"), "info", str(season_bags["a2"])], capture_output=True, text=True, check=True
    ).stdout
    assert "rig:       rig-a (namespace /eh), started " + custom["start_wall"] in info
    assert f"config hash {custom['config_hash']}" in info


def test_season_on_the_local_cluster(first_season: tuple[Path, str], season_bags: dict[str, Path]) -> None:
    out, log = first_season
    rows = _rows(out)
    assert [Path(r["bag"]).name for r in rows] == ["a1", "a2", "b1", "b2"]  # by rig, then wall-clock start
    assert [r["rig_id"] for r in rows] == ["rig-a", "rig-a", "rig-b", "rig-b"]
    assert all(r["error"] == "" for r in rows), [r["error"] for r in rows]
    assert rows[0]["start"] < rows[1]["start"]
    for row in rows:
        assert 0.0 < row["rms_error_m"] < 1e-3
        assert row["watchdog_error"] == 0
        for name in ("m", "alpha", "beta", "gamma", "Ka", "coulomb_friction"):
            assert row[f"{name}_stderr"] > 0.0
            assert row[name] > 0.0
    # gamma is identified to a few percent: the worn valve's runs show it.
    ratio = rows[1]["gamma"] / rows[0]["gamma"]
    assert abs(ratio - GAMMA_FACTOR) < 0.05, ratio
    assert abs(rows[3]["gamma"] / rows[2]["gamma"] - 1.0) < 0.01
    assert json.loads((out / "alarms.json").read_text())["alarms"] == []  # one changed run is no change
    assert log.count("ok (") == 4  # progress as bags finish
    assert "[4/4]" in log
    report = (out / "report.md").read_text()
    assert "![rig-a gamma](figures/rig-a_gamma.png)" in report
    assert (out / "figures" / "rig-a_gamma.png").is_file()


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; stopped however the test ends."""
    scheduler_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen[bytes]] = []
    logs = []

    def start(args: list[str], name: str) -> None:
        log = (tmp_path / f"{name}.log").open("wb")
        logs.append(log)
        procs.append(
            subprocess.Popen(
                [str(BIN / "dask"), *args], stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        )

    try:
        start(
            [
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(scheduler_file),
            ],
            "scheduler",
        )
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert scheduler_file.exists(), (tmp_path / "scheduler.log").read_text()
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for i in range(2):
            start(
                ["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                f"worker{i}",
            )
        yield address
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in reversed(procs):
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for log in logs:
            log.close()


def test_season_adds_new_bags_on_a_dask_scheduler(
    first_season: tuple[Path, str], season_bags: dict[str, Path], dask_cluster: str, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    shutil.copytree(first_season[0], out)
    before = {r["bag"]: r for r in _rows(out)}
    corrupt = tmp_path / "corrupt" / "c1"
    shutil.copytree(season_bags["b2"], corrupt)
    part = next(corrupt.glob("*.mcap"))
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])  # the recorder killed mid-write
    folders = [str(season_bags["a1"].parent), str(season_bags["b1"].parent), str(season_bags["a3"].parent)]
    done = _season(
        [*folders, str(corrupt.parent), "--out", str(out), "--scheduler", dask_cluster, "--baseline", "1"]
    )
    assert done.returncode == 0, done.stderr
    assert "6 bags found, 2 new, 4 in" in done.stderr
    rows = _rows(out)
    assert len(rows) == 6
    by_bag = {r["bag"]: r for r in rows}
    for bag, row in before.items():
        assert by_bag[bag]["analysis_s"] == row["analysis_s"]  # not analysed again
    broken = by_bag[str(corrupt.resolve())]
    assert "truncated or unfinished MCAP file" in broken["error"]
    assert broken["rig_id"] == "rig-b"  # filed from its metadata.yaml even though unreadable
    assert by_bag[str(season_bags["a3"].resolve())]["error"] == ""
    alarms = json.loads((out / "alarms.json").read_text())["alarms"]
    gamma = [a for a in alarms if a["parameter"] == "gamma"]
    assert len(gamma) == 1, alarms
    assert gamma[0]["rig_id"] == "rig-a"
    assert gamma[0]["kind"] == "step"
    assert gamma[0]["first_bag"] == str(season_bags["a2"].resolve())
    assert abs(gamma[0]["change"] - (GAMMA_FACTOR - 1.0)) < 0.05
    assert not [a for a in alarms if a["rig_id"] == "rig-b"]
    assert "c1" in (out / "report.md").read_text().split("## Bags not analysed")[1]
