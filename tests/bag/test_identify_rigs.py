"""Identification and design on rigs well away from the paper's (issue 31, first part).

Each rig is run by the nominal bcsm-hinf design (10 s of the Chen reference, offline loop), identified,
and the design check of `eh-bag identify` (eh_bag.design_check) decides between the design for the
identified plant and the nominal one. On the true rig the recommended design must track at least as
well as the nominal one, and not chatter where the nominal does not:

- heavy: the issue's rig (mass x3, piston area x2, alpha x0.6, gamma x1.8, viscous damping x2). The
  nominal law's command chatters there, the first-order valve fit (7) stretches tau to 10 ms (nrmse
  0.75) and the design for it tracked at 0.6 mm against 0.059 mm. Now the fit is named as poor, Ka and
  tau come from the second-order valve and the identified design is recommended and better.
- light: mass x0.7, alpha x0.8. The design for this rig's model (true or identified) is far worse than
  the nominal one (1.1 mm against 0.031 mm on the true rig): the check must not recommend it.
- slow valve: the valve's natural frequency halved (an x0.25, bn x0.5, cn x0.25): recommended, better.

At the end the issue's rig through the nodes: a lockstep run recorded by the recorder, then
`eh-bag identify` as the installed console script.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eh_bag.design_check import CHATTER_LIMIT, DesignCheck, check_design, predict
from eh_bag.identify import (
    Identification,
    RunArrays,
    identify_arrays,
    load_base,
    plant_document,
    write_plant_yaml,
)
from eh_bringup.bringup import SIMULATOR, RunOptions, run_stack
from eh_controller.core.closed_loop import run
from eh_controller.core.registry import make_controller
from eh_msgs_py.params import replace, save_yaml
from eh_plant_sim.core import SimulationPlant
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_reference.core import ReferenceConfig, make_reference

DURATION = 10.0
RIGS = {
    "heavy": {"mass": 3.0, "piston_area": 2.0, "alpha": 0.6, "gamma": 1.8, "viscous_damping": 2.0},
    "light": {"mass": 0.7, "alpha": 0.8},
    "slow valve": {"valve_an": 0.25, "valve_bn": 0.5, "valve_cn": 0.25},
}


def rig(name: str) -> SimulationConfig:
    config = load_simulation_config()
    changes = RIGS[name]
    return replace(
        config, plant=replace(config.plant, **{k: getattr(config.plant, k) * f for k, f in changes.items()})
    )


def nominal_run(config: SimulationConfig) -> RunArrays:
    """What a bag of the nominal design on ``config`` holds (ideal sensors)."""
    from eh_msgs_py.config import config_file
    from eh_msgs_py.params import load_yaml

    reference = make_reference(load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")))
    trace = run(SimulationPlant(config), reference, make_controller("bcsm-hinf"), DURATION, progress=False)
    return RunArrays(trace.t, trace.x1, trace.x2, trace.x3, trace.x4, trace.u)


def identify_and_check(name: str, tmp_path: Path) -> tuple[Identification, DesignCheck, Path]:
    base = load_base(None)
    result = identify_arrays(nominal_run(rig(name)), base)
    document = plant_document(result, base)
    plant_file = tmp_path / "identified.yaml"
    write_plant_yaml(result, base, plant_file, name)
    return result, check_design(document), plant_file


def on_true_rig(name: str, check: DesignCheck, plant_file: Path) -> tuple[dict[str, float], dict[str, float]]:
    """(nominal, recommended design) metrics on the true rig."""
    config = rig(name)
    nominal = predict(config)
    recommended = predict(config, design_from=plant_file) if check.recommended else nominal
    return nominal, recommended


def assert_at_least_as_good(nominal: dict[str, float], recommended: dict[str, float]) -> None:
    assert recommended["rms_error_m"] <= nominal["rms_error_m"], (recommended, nominal)
    assert recommended["control_variation"] <= max(nominal["control_variation"], CHATTER_LIMIT), (
        recommended,
        nominal,
    )


@pytest.fixture(scope="module")
def heavy(tmp_path_factory: pytest.TempPathFactory) -> tuple[Identification, DesignCheck, Path]:
    return identify_and_check("heavy", tmp_path_factory.mktemp("heavy"))


def test_heavy_rig_valve_time_constant_comes_from_the_second_order_fit(
    heavy: tuple[Identification, DesignCheck, Path],
) -> None:
    result, _, _ = heavy
    tau, ka = result.estimates["tau"], result.estimates["Ka"]
    # The first-order fit is named as poor: its value is not what the plant file gets.
    assert result.fit_quality["valve_first_order"] == "poor"
    assert tau.poor_fit
    assert not tau.trusted
    assert tau.value > 5e-3  # what the first-order fit made of the chattering command
    assert any(w.startswith("first-order valve fit") for w in result.warnings), result.warnings
    # Written: bn/an and cn/an of the second-order fit (the valve is the paper's: 2.435 ms, 0.947).
    assert tau.source.startswith("second-order")
    assert result.value("tau") == pytest.approx(625.29 / 2.5676e5, rel=0.01)
    assert result.value("Ka") == pytest.approx(2.4315e5 / 2.5676e5, rel=0.01)
    assert ka.written == result.value("Ka")
    # The fits that did describe the rig are used as estimated (m relative to the base piston area).
    assert result.estimates["m"].trusted
    assert result.value("m") == pytest.approx(72.0 / 2.0, rel=0.02)
    assert result.value("alpha") == pytest.approx(1.51e10 * 0.6, rel=0.03)


def test_heavy_rig_identified_design_is_recommended_and_tracks_better(
    heavy: tuple[Identification, DesignCheck, Path],
) -> None:
    _, check, plant_file = heavy
    assert check.recommended, check.lines()
    assert check.identified is not None
    assert check.identified["rms_error_m"] < 0.8 * check.nominal["rms_error_m"], check.lines()
    nominal, recommended = on_true_rig("heavy", check, plant_file)
    assert_at_least_as_good(nominal, recommended)
    # Measured: 0.015 mm against 0.059 mm (the first-order fit's design: 0.6 mm, 14 /s).
    assert recommended["rms_error_m"] < 0.5 * nominal["rms_error_m"]


def test_light_rig_design_predicted_worse_is_not_recommended(tmp_path: Path) -> None:
    result, check, plant_file = identify_and_check("light", tmp_path)
    assert result.estimates["m"].trusted
    assert result.value("m") == pytest.approx(24.0 * 0.7, rel=0.02)
    assert not check.recommended, check.lines()
    assert "predicted worse" in check.reason or "cannot be made" in check.reason, check.reason
    assert any(line.startswith("recommendation: keep the nominal design") for line in check.lines())
    nominal, recommended = on_true_rig("light", check, plant_file)
    assert_at_least_as_good(nominal, recommended)
    # The design it kept out: far worse on the true rig.
    identified = predict(rig("light"), design_from=plant_file)
    assert identified["rms_error_m"] > 2.0 * nominal["rms_error_m"]


def test_slow_valve_rig_identified_design_is_recommended_and_tracks_better(tmp_path: Path) -> None:
    result, check, plant_file = identify_and_check("slow valve", tmp_path)
    assert result.estimates["an"].value == pytest.approx(2.5676e5 * 0.25, rel=0.01)
    assert check.recommended, check.lines()
    nominal, recommended = on_true_rig("slow valve", check, plant_file)
    assert_at_least_as_good(nominal, recommended)
    # Measured: 0.036 mm against 0.058 mm.
    assert recommended["rms_error_m"] < 0.8 * nominal["rms_error_m"]


def test_the_check_refuses_the_first_order_fit_s_design_on_the_heavy_rig(
    heavy: tuple[Identification, DesignCheck, Path],
) -> None:
    """The design that the issue reported (tau 10 ms from the poor first-order fit) is predicted worse
    on the identified plant, so even without the valve fallback no user would have been told to use it."""
    result, _, _ = heavy
    document = plant_document(result, load_base(None))
    document["plant"]["valve_time_constant"] = result.estimates["tau"].value
    document["plant"]["valve_gain"] = result.estimates["Ka"].value
    check = check_design(document)
    assert not check.recommended, check.lines()
    assert check.identified is not None
    assert check.identified["rms_error_m"] > check.nominal["rms_error_m"]


def test_eh_bag_identify_says_why_it_keeps_the_nominal_design(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The light rig's bag: the plant file is written, and the terminal and its header say not to design
    from it, and why."""
    from eh_bag import cli
    from eh_bringup.bench.identify import write_bag

    data = nominal_run(rig("light"))
    keep = data.t < 5.0
    bag = tmp_path / "bag"
    write_bag(bag, RunArrays(*(getattr(data, c)[keep] for c in ("t", "x1", "x2", "x3", "x4", "u"))))
    out = tmp_path / "plant.yaml"
    assert cli.main(["--no-progress", "identify", str(bag), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "recommendation: keep the nominal design: the identified design is predicted worse" in text, text
    assert f"plant file: {out} (the identified plant; not recommended as design_from" in text
    assert "# recommendation: keep the nominal design" in out.read_text(encoding="utf-8")
    assert load_simulation_config(out).plant.mass == pytest.approx(24.0 * 0.7, rel=0.02)


def test_a_fit_ending_on_a_bound_is_seen() -> None:
    from eh_bag.identify.lsq import solve

    # The unconstrained optimum (2, 0.5) lies outside the first bound: the fit ends on it.
    fit = solve(lambda p: p - np.array([2.0, 0.5]), np.array([1.0, 0.8]), ([0.0, 0.0], [1.5, 1.0]))
    assert fit.x[0] == pytest.approx(1.5)
    assert fit.at_bound.tolist() == [True, False]


def test_an_estimate_on_a_bound_is_named_and_not_written(monkeypatch: pytest.MonkeyPatch) -> None:
    """tau on a bound of the first-order fit: named in the warnings and flags, the plant file gets the
    second-order valve's; with the second-order fit on a bound too, the base values."""
    import dataclasses

    from eh_bag.identify import core, valve

    real = valve.fit_valve
    on_bound = {"first": [False, True], "second": [False, False, False]}

    def fit_valve(data: RunArrays, base: dict[str, float]):  # type: ignore[no-untyped-def]
        first, second, arx = real(data, base)
        return (
            dataclasses.replace(first, at_bound=np.array(on_bound["first"])),
            dataclasses.replace(second, at_bound=np.array(on_bound["second"])),
            arx,
        )

    monkeypatch.setattr(core, "fit_valve", fit_valve)
    data = nominal_run(rig("slow valve"))
    base = load_base(None)
    result = identify_arrays(data, base)
    tau = result.estimates["tau"]
    assert tau.on_bound
    assert "on a bound" in tau.flags
    assert any(w.startswith("tau ended on a bound") for w in result.warnings), result.warnings
    assert result.value("tau") == pytest.approx(625.29 * 0.5 / (2.5676e5 * 0.25), rel=0.01)
    # Ka follows tau (one model): cn/an, not the first-order fit's 0.952.
    assert result.estimates["Ka"].trusted
    assert result.value("Ka") == pytest.approx(2.4315e5 / 2.5676e5, rel=1e-3)
    on_bound["second"] = [False, True, False]
    result = identify_arrays(data, base)
    assert result.value("tau") == base["plant"]["valve_time_constant"]
    assert result.value("bn") == base["plant"]["valve_bn"]
    assert result.value("an") == pytest.approx(2.5676e5 * 0.25, rel=0.01)


def test_a_poorly_fitting_equation_error_fit_is_named_and_not_written(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The pressure fit's residual RMS made 1000x larger (nrmse 2.2): alpha, beta, gamma keep the base."""
    import dataclasses

    from eh_bag.identify import core, pressure

    real = pressure.fit_pressure

    def fit_pressure(*args, **kwargs):  # type: ignore[no-untyped-def]
        fit = real(*args, **kwargs)
        return dataclasses.replace(fit, rms=1000.0 * fit.rms)

    monkeypatch.setattr(core, "fit_pressure", fit_pressure)
    base = load_base(None)
    result = identify_arrays(nominal_run(rig("slow valve")), base)
    assert result.fit_quality["pressure"] == "poor", result.fit
    assert result.fit_quality["mechanics"] == "good"
    assert any(w.startswith("pressure fit, eq. (5) describes its data poorly") for w in result.warnings)
    for name in ("alpha", "beta", "gamma"):
        assert result.estimates[name].poor_fit, name
        assert result.value(name) == base["plant"][name], name
    assert result.estimates["m"].trusted


# --- through the nodes, eh-bag identify as the user runs it ---------------------------------------------

ROS_DURATION = 6.0


@pytest.mark.ros
@pytest.mark.slow
def test_eh_bag_identify_on_a_bag_of_the_heavy_rig_recorded_through_the_nodes(
    tmp_path: Path, ros_domain: int
) -> None:
    plant_file = tmp_path / "heavy.yaml"
    save_yaml(rig("heavy"), plant_file)
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=ROS_DURATION,
            record=True,
            controller="bcsm-hinf",
            run_dir=tmp_path / "run",
            bag_dir=tmp_path / "bag",
            progress=False,
            domain_id=ros_domain,
            node_params={SIMULATOR.name: {"config_file": str(plant_file)}},
        )
    )
    assert result.completed, f"lockstep run did not complete; logs in {tmp_path / 'run'}"
    assert result.bag_dir is not None
    out = tmp_path / "identified.yaml"
    script = Path(sys.executable).with_name("eh-bag")
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    done = subprocess.run(
        [str(script), "--no-progress", "identify", str(result.bag_dir), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    document = json.loads(done.stdout)
    tau = document["estimates"]["tau"]
    assert tau["poor_fit"], tau
    assert not tau["trusted"], tau
    assert tau["source"].startswith("second-order"), tau
    assert tau["written"] == pytest.approx(625.29 / 2.5676e5, rel=0.02)
    assert document["fit_quality"]["valve_first_order"] == "poor"
    check = document["design_check"]
    assert check["recommended"], check
    assert check["identified"]["rms_error_m"] < check["nominal"]["rms_error_m"]
    # The plant file says so too, and the design from it tracks the true rig better than the nominal.
    text = out.read_text(encoding="utf-8")
    assert "tau: " in text
    assert "POOR FIT" in text
    assert "# recommendation: design from this plant file" in text
    assert load_simulation_config(out).plant.valve_time_constant == pytest.approx(tau["written"])
    nominal = predict(rig("heavy"))
    designed = predict(rig("heavy"), design_from=out)
    assert designed["rms_error_m"] < 0.5 * nominal["rms_error_m"]
    assert np.isfinite(designed["control_variation"])
