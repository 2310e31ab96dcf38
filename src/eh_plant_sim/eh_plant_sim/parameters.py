"""The simulator's parameters, declared as data: name -> (default, descriptor).

:func:`parameter_specs` is what :class:`eh_plant_sim.node.PlantSimNode` declares besides its dataclass
groups, :func:`declared_specs` everything with the groups (``sensors.*``, ``end_stops.*``,
``sensor_fault.*``); eh-bringup checks a run's values against them before start
(``eh_bringup.run_check``), ``python -m eh_bringup.node_parameters --write`` lists them. The node, the
run check and the docs read these; :func:`simulation_config` and :func:`sensor_model` turn values into
the plant's and the sensors' configuration (ParameterError naming the parameter).
"""

from __future__ import annotations

from typing import Any

from eh_msgs_py.params import ParameterError, replace
from eh_msgs_py.validation import (
    ParamSpecs,
    cpu_latency_specs,
    dataclass_specs,
    descriptor,
    lockstep_start_specs,
    node_specs,
)
from eh_plant_sim.core import EndStops, SimulationConfig, load_simulation_config
from eh_plant_sim.faults import SensorFaultConfig
from eh_plant_sim.sensors import SensorModel, load_sensor_model

COMMAND_TIMINGS = ("arrival", "next_period")
"""Real time: when a command acts (parameter ``command_timing``)."""


def simulation_config(p: dict[str, Any]) -> SimulationConfig:
    """The plant's configuration from the parameters' values ``p``; ParameterError naming the
    parameter (eh-bringup calls it too, before start)."""
    try:
        config = load_simulation_config(p["config_file"] or None)
    except (ParameterError, FileNotFoundError) as err:
        raise ParameterError(f"config_file: {err}") from None
    return replace(
        config,
        disturbance=replace(
            config.disturbance,
            load_enabled=p["load_enabled"],
            friction_enabled=p["friction_enabled"],
            load_scale=p["load_scale"],
            friction_scale=p["friction_scale"],
        ),
    )


def sensor_model(preset: str) -> SensorModel:
    """The defaults of the ``sensors.*`` parameters: the ``sensors_preset`` (empty: ideal sensors)."""
    try:
        return load_sensor_model(preset) if preset else SensorModel()
    except ParameterError as err:
        raise ParameterError(f"sensors_preset: {err}") from None


def parameter_specs() -> ParamSpecs:
    """The parameters the node declares besides its dataclass groups (:func:`declared_specs` has all):
    name -> (default, descriptor); eh-bringup checks a run's values against them before start."""
    specs: ParamSpecs = {
        **node_specs(),
        "config_file": (
            "",
            descriptor("plant YAML (empty: eh_plant_sim/config/plant.yaml)", read_only=True),
        ),
        "duration_s": (
            0.0,
            descriptor("lockstep: stop at this sim time [s] (0: run until SIGINT)", low=0.0),
        ),
        "resend_period_s": (
            0.05,
            descriptor("lockstep: re-send the sample when no command came for this long [s]", low=0.001),
        ),
        "command_timeout_s": (
            0.1,
            descriptor("realtime: centre the valve (u = 0) after this long without command [s]", low=0.0),
        ),
        "diagnostics_period_s": (0.1, descriptor("period of /diagnostics [s]", low=0.01, high=10.0)),
        "publish_spool_velocity": (True, descriptor("publish x5 in spool velocity[]")),
        "fifo_priority": (
            0,
            descriptor(
                "SCHED_FIFO priority of the executor thread if permitted (0: off): the stand-in for a "
                "hardware driver, whose cycle runs under a real-time priority",
                low=0,
                high=99,
                integer=True,
                read_only=True,
            ),
        ),
        **cpu_latency_specs(),
        "command_timing": (
            "arrival",
            descriptor(
                "realtime: a command acts from the sub-step it arrived in (arrival), or from the next "
                "period boundary, as a read-update-write driver applies it (next_period)",
                choices=COMMAND_TIMINGS,
                read_only=True,
            ),
        ),
        "publish_piston_velocity": (
            True,
            descriptor("publish x2 in joint_states velocity[] (false: empty, a rig without the sensor)"),
        ),
        "sensors_preset": (
            "",
            descriptor(
                "sensor model preset (ideal, rig, poor) or YAML file; empty: the sensors.* values",
                read_only=True,
            ),
        ),
        "load_enabled": (True, descriptor("apply the external load M(t) of Sec. IV")),
        "friction_enabled": (True, descriptor("apply the friction Fr(x2) of eq. (46)")),
        "load_scale": (
            1.0,
            descriptor("factor on the sinusoidal load amplitude [-]", low=0.0, high=100.0),
        ),
        "friction_scale": (1.0, descriptor("factor on the friction force [-]", low=0.0, high=100.0)),
    }
    specs.update(lockstep_start_specs())
    for topic in ("joint_states", "load_pressure", "spool", "clock"):
        specs[f"min_subscribers.{topic}"] = (
            1,
            descriptor(
                f"lockstep: matched subscriptions of {topic} before the first step",
                low=0,
                high=100,
                integer=True,
                read_only=True,
            ),
        )
    return specs


def declared_specs() -> ParamSpecs:
    """Every parameter the simulator declares (``sensors.*``, ``end_stops.*``, ``sensor_fault.*`` too):
    name -> (default, descriptor)."""
    return {
        **parameter_specs(),
        **dataclass_specs("sensors.", SensorModel(), read_only=True),
        **dataclass_specs("end_stops.", EndStops(), read_only=True),
        **dataclass_specs("sensor_fault.", SensorFaultConfig(), read_only=True),
    }
