"""Conversions between the contract's ROS messages and the cores' dataclasses, with validation.

Every parser reads its message through attribute access only
(``msg.header.stamp.sec``, ``msg.name``, ``msg.position``, ...), so it accepts
rclpy messages and the message objects rosbags deserialises alike (the bag
tools reuse these functions). It also accepts the serialized CDR bytes of a
``raw=True`` subscription, decoded by :mod:`eh_msgs_py.cdr` (what the 1 kHz
nodes use: a third of the cost of rclpy's message objects); bytes that are
not the message are ``malformed``. A parser never raises on bad data: it returns
either the parsed sample or a :class:`Rejection` naming the reason (one of
:data:`REJECTION_REASONS`) and what was wrong. Nothing rejected is ever
passed on to a core.

What is rejected (the encodings are those of :mod:`eh_msgs_py.topics`):

- ``malformed``: a field is missing or of the wrong type, nanoseconds >= 1e9;
- ``unknown_name``: the JointState names are not exactly the contract's;
- ``wrong_length``: an array does not have one entry per name (velocity of
  the piston and of the spool may be empty; effort of the command must hold one value);
- ``non_finite``: NaN or infinity anywhere;
- ``out_of_range``: outside the physical range of :class:`SensorLimits`;
- ``future_stamp`` / ``old_stamp``: the stamp lies more than
  ``max_lead`` [s] after or ``max_age`` [s] before the receiver's clock.

The builders (``*_msg``) create rclpy messages for publishing, or refill the
message passed as ``out`` (a publisher keeps one per topic: far cheaper at
1 kHz); they are the only place where a sample becomes a message, so the
encoding lives in one file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState

from eh_msgs_py.cdr import Buffer, CdrError, decode_fluid_pressure, decode_joint_state
from eh_msgs_py.params import spec, validate_fields
from eh_msgs_py.samples import Command, Measurement, ReferenceSample
from eh_msgs_py.topics import PISTON_JOINT, REFERENCE_NAMES, SERVOVALVE_JOINT, SPOOL_JOINT

REJECTION_REASONS = (
    "malformed",
    "unknown_name",
    "wrong_length",
    "non_finite",
    "out_of_range",
    "future_stamp",
    "old_stamp",
)
"""Every reason a parser gives, in the order the checks run."""

_NANOSECONDS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class Rejection:
    """Why a message was not accepted: ``reason`` (one of REJECTION_REASONS) and a detail text."""

    reason: str
    detail: str

    def __str__(self) -> str:
        return f"{self.reason}: {self.detail}"


@dataclass(frozen=True)
class SensorLimits:
    """Physical range of every value on the contract's topics; outside it a message is rejected.

    The defaults bound the paper's actuator generously (Sec. IV: supply
    pressure 10.3 MPa, a stroke of a few centimetres, a spool travel of a few
    millimetres); a driver for another rig sets its own.
    """

    max_piston_position: float = spec(
        0.5, unit="m", low=0.0, low_inclusive=False, description="largest |x1| accepted"
    )
    max_piston_velocity: float = spec(
        10.0, unit="m/s", low=0.0, low_inclusive=False, description="largest |x2| accepted"
    )
    max_load_pressure: float = spec(
        2.0e7,
        unit="Pa",
        low=0.0,
        low_inclusive=False,
        description="largest |x3| accepted (a differential pressure cannot much exceed the supply)",
    )
    max_spool_position: float = spec(
        0.05, unit="m", low=0.0, low_inclusive=False, description="largest |x4| accepted"
    )
    max_spool_velocity: float = spec(
        100.0, unit="m/s", low=0.0, low_inclusive=False, description="largest |x5| accepted"
    )
    max_command: float = spec(
        10.0, unit="-", low=0.0, low_inclusive=False, description="largest |u| a plant accepts"
    )
    max_reference_position: float = spec(
        0.5, unit="m", low=0.0, low_inclusive=False, description="largest |r| accepted"
    )
    max_reference_derivative: float = spec(
        1.0e9,
        unit="m/s^k",
        low=0.0,
        low_inclusive=False,
        description="largest |r_dk| accepted, k = 1..4 (the Chen reference reaches 4e4 m/s^4)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class StampWindow:
    """Accepted stamps relative to the receiver's clock ``now`` [s]: [now - max_age, now + max_lead]."""

    now: float
    max_age: float
    max_lead: float

    def check(self, stamp: float) -> Rejection | None:
        """A rejection when ``stamp`` [s] lies outside the window, else None."""
        if stamp > self.now + self.max_lead:
            return Rejection("future_stamp", f"stamp {stamp:.6f} s is {stamp - self.now:.6f} s ahead")
        if stamp < self.now - self.max_age:
            return Rejection("old_stamp", f"stamp {stamp:.6f} s is {self.now - stamp:.6f} s old")
        return None


@dataclass(frozen=True, slots=True)
class PistonSample:
    """Piston position x1 [m] and, if measured, velocity x2 [m/s] at ``stamp`` [s] (topic joint_states).

    ``velocity`` None: the rig has no velocity sensor (empty velocity[]); the controller estimates x2.
    """

    stamp: float
    position: float
    velocity: float | None


@dataclass(frozen=True, slots=True)
class PressureSample:
    """Differential load pressure x3 [Pa] at ``stamp`` [s] (topic load_pressure)."""

    stamp: float
    load_pressure: float


@dataclass(frozen=True, slots=True)
class SpoolSample:
    """Spool position x4 [m] and, if measured, velocity x5 [m/s] at ``stamp`` [s] (topic spool)."""

    stamp: float
    position: float
    velocity: float | None


# --- stamps ------------------------------------------------------------------------------------


def stamp_to_seconds(stamp: Any) -> float:
    """Seconds [s] of a builtin_interfaces/Time-like object (``sec``, ``nanosec``)."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def seconds_to_stamp(seconds: float) -> Time:
    """A builtin_interfaces/Time for ``seconds`` >= 0 [s], rounded to the nanosecond."""
    total = round(seconds * _NANOSECONDS)
    return Time(sec=total // _NANOSECONDS, nanosec=total % _NANOSECONDS)


def _as_message(msg: Any, decode: Callable[[Buffer], Any]) -> Any:
    """``msg`` itself, or the view ``decode`` makes of its CDR bytes (a Rejection if it cannot)."""
    if not isinstance(msg, (bytes, bytearray, memoryview)):
        return msg
    try:
        return decode(msg)
    except CdrError as err:
        return Rejection("malformed", f"undecodable CDR: {err}")


def _read_stamp(msg: Any) -> float | Rejection:
    try:
        sec = msg.header.stamp.sec
        nanosec = msg.header.stamp.nanosec
    except AttributeError as err:
        return Rejection("malformed", f"no header stamp ({err})")
    if not isinstance(sec, int) or not isinstance(nanosec, int) or not 0 <= nanosec < _NANOSECONDS:
        return Rejection("malformed", f"invalid stamp sec={sec!r} nanosec={nanosec!r}")
    return sec + nanosec * 1e-9


def _finish(stamp: float, window: StampWindow | None) -> Rejection | None:
    return None if window is None else window.check(stamp)


# --- joint-state-shaped topics -----------------------------------------------------------------


def _read_joint_state(
    msg: Any, names: list[str], fields: tuple[str, ...], optional: tuple[str, ...] = ()
) -> tuple[float, dict[str, list[float]]] | Rejection:
    """Stamp and the named arrays of a JointState with exactly ``names``.

    ``fields`` must hold one value per name; ``optional`` ones may also be empty. Written for the
    1 kHz path (several messages a period): no generator expressions, no helper calls per field
    (the same checks in the same order as a plainer version, a third of its cost).
    """
    msg = _as_message(msg, decode_joint_state)
    if isinstance(msg, Rejection):
        return msg
    stamp = _read_stamp(msg)
    if isinstance(stamp, Rejection):
        return stamp
    try:
        got_names = msg.name
        if type(got_names) is not list or got_names != names:
            got_names = [str(n) for n in got_names]
    except (AttributeError, TypeError):
        return Rejection("malformed", "no name list")
    if got_names != names:
        return Rejection("unknown_name", f"names {got_names} are not {names}")
    count = len(names)
    arrays: dict[str, list[float]] = {}
    for field in fields + optional:
        try:
            raw = getattr(msg, field)
        except AttributeError:
            return Rejection("malformed", f"no field {field}")
        try:
            values = [float(v) for v in raw]
        except (TypeError, ValueError):
            return Rejection("malformed", f"{field} is not a list of numbers")
        if len(values) != count and not (values == [] and field in optional):
            return Rejection("wrong_length", f"{field} has {len(values)} values for {count} names")
        if not all(map(math.isfinite, values)):
            return Rejection("non_finite", f"{field} = {values}")
        arrays[field] = values
    return stamp, arrays


def _out_of_range(label: str, value: float, bound: float, unit: str) -> Rejection | None:
    if abs(value) > bound:
        return Rejection("out_of_range", f"|{label}| = {abs(value):g} {unit} exceeds {bound:g} {unit}")
    return None


_PISTON_NAMES = [PISTON_JOINT]
_SPOOL_NAMES = [SPOOL_JOINT]
_SERVOVALVE_NAMES = [SERVOVALVE_JOINT]
_REFERENCE_NAMES = list(REFERENCE_NAMES)
_POSITION = ("position",)
_VELOCITY = ("velocity",)
_EFFORT = ("effort",)


def parse_piston(
    msg: Any, limits: SensorLimits, window: StampWindow | None = None
) -> PistonSample | Rejection:
    """Parse a joint_states message (name ['piston'], position x1 [m], velocity x2 [m/s] or empty)."""
    read = _read_joint_state(msg, _PISTON_NAMES, _POSITION, _VELOCITY)
    if isinstance(read, Rejection):
        return read
    stamp, arrays = read
    position = arrays["position"][0]
    velocity = arrays["velocity"][0] if arrays["velocity"] else None
    bad = _out_of_range("x1", position, limits.max_piston_position, "m")
    if bad is None and velocity is not None:
        bad = _out_of_range("x2", velocity, limits.max_piston_velocity, "m/s")
    return bad or _finish(stamp, window) or PistonSample(stamp, position, velocity)


def parse_spool(msg: Any, limits: SensorLimits, window: StampWindow | None = None) -> SpoolSample | Rejection:
    """Parse a spool message (name ['spool'], position x4 [m], velocity x5 [m/s] or empty)."""
    read = _read_joint_state(msg, _SPOOL_NAMES, _POSITION, _VELOCITY)
    if isinstance(read, Rejection):
        return read
    stamp, arrays = read
    position = arrays["position"][0]
    velocity = arrays["velocity"][0] if arrays["velocity"] else None
    bad = _out_of_range("x4", position, limits.max_spool_position, "m")
    if bad is None and velocity is not None:
        bad = _out_of_range("x5", velocity, limits.max_spool_velocity, "m/s")
    return bad or _finish(stamp, window) or SpoolSample(stamp, position, velocity)


def parse_load_pressure(
    msg: Any, limits: SensorLimits, window: StampWindow | None = None
) -> PressureSample | Rejection:
    """Parse a load_pressure message (FluidPressure, fluid_pressure = x3 [Pa], differential)."""
    msg = _as_message(msg, decode_fluid_pressure)
    if isinstance(msg, Rejection):
        return msg
    stamp = _read_stamp(msg)
    if isinstance(stamp, Rejection):
        return stamp
    try:
        pressure = float(msg.fluid_pressure)
    except (AttributeError, TypeError, ValueError):
        return Rejection("malformed", "no numeric fluid_pressure")
    if not math.isfinite(pressure):
        return Rejection("non_finite", f"fluid_pressure = {pressure}")
    bad = _out_of_range("x3", pressure, limits.max_load_pressure, "Pa")
    return bad or _finish(stamp, window) or PressureSample(stamp, pressure)


def parse_command(msg: Any, limits: SensorLimits, window: StampWindow | None = None) -> Command | Rejection:
    """Parse a servovalve_command message (name ['servovalve'], effort [u])."""
    read = _read_joint_state(msg, _SERVOVALVE_NAMES, _EFFORT)
    if isinstance(read, Rejection):
        return read
    stamp, arrays = read
    u = arrays["effort"][0]
    return _out_of_range("u", u, limits.max_command, "") or _finish(stamp, window) or Command(stamp, u)


def parse_reference(
    msg: Any, limits: SensorLimits, window: StampWindow | None = None
) -> ReferenceSample | Rejection:
    """Parse a reference message (names r, r_d1..r_d4; position r [m] and derivatives [m/s^k])."""
    read = _read_joint_state(msg, _REFERENCE_NAMES, _POSITION)
    if isinstance(read, Rejection):
        return read
    stamp, arrays = read
    values = arrays["position"]
    r, d1, d2, d3, d4 = values
    bad = _out_of_range("r", r, limits.max_reference_position, "m")
    bound = limits.max_reference_derivative
    if bad is None and max(abs(d1), abs(d2), abs(d3), abs(d4)) > bound:
        k = next(k for k in range(1, 5) if abs(values[k]) > bound)
        bad = _out_of_range(f"r_d{k}", values[k], bound, "m/s^k")
    return bad or _finish(stamp, window) or ReferenceSample(stamp, r, d1, d2, d3, d4)


def combine_measurement(piston: PistonSample, pressure: PressureSample, spool: SpoolSample) -> Measurement:
    """The controller's measurement from the three sensor samples.

    Its stamp is the oldest of the three, so that staleness is judged by the
    oldest piece of data the law uses. Without a piston velocity (empty
    velocity[]) its x2 is NaN: the controller core then estimates it.
    """
    return Measurement(
        stamp=min(piston.stamp, pressure.stamp, spool.stamp),
        piston_position=piston.position,
        piston_velocity=math.nan if piston.velocity is None else piston.velocity,
        load_pressure=pressure.load_pressure,
        spool_position=spool.position,
    )


# --- builders ----------------------------------------------------------------------------------


def _set_stamp(stamp_msg: Any, seconds: float) -> None:
    stamp_msg.sec, stamp_msg.nanosec = divmod(round(seconds * _NANOSECONDS), _NANOSECONDS)


def _joint_state(
    out: JointState | None,
    stamp: float,
    names: list[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
) -> JointState:
    # Filling a message kept by the publisher costs a tenth of building one (rosidl's
    # constructors and setters dominate the cost of a 1 kHz publisher in Python). The arrays are
    # given as float tuples: rosidl's setter makes its array('d') from them (no list in between).
    msg = out if out is not None else JointState()
    if msg.name != names:
        msg.name = list(names)
    _set_stamp(msg.header.stamp, stamp)
    msg.position = position
    msg.velocity = velocity
    msg.effort = effort
    return msg


def piston_msg(sample: PistonSample, out: JointState | None = None) -> JointState:
    """joint_states message for a piston sample (filled into ``out`` when given; velocity empty when
    not measured)."""
    velocity = () if sample.velocity is None else (float(sample.velocity),)
    return _joint_state(out, sample.stamp, _PISTON_NAMES, (float(sample.position),), velocity)


def spool_msg(sample: SpoolSample, out: JointState | None = None) -> JointState:
    """spool message for a spool sample (velocity empty when not measured)."""
    velocity = () if sample.velocity is None else (float(sample.velocity),)
    return _joint_state(out, sample.stamp, _SPOOL_NAMES, (float(sample.position),), velocity)


def load_pressure_msg(
    sample: PressureSample, variance: float = 0.0, out: FluidPressure | None = None
) -> FluidPressure:
    """load_pressure message; ``variance`` [Pa^2] of the sensor, 0 when unknown."""
    msg = out if out is not None else FluidPressure()
    _set_stamp(msg.header.stamp, sample.stamp)
    msg.fluid_pressure = float(sample.load_pressure)
    msg.variance = float(variance)
    return msg


def command_msg(command: Command, out: JointState | None = None) -> JointState:
    """servovalve_command message; the stamp is that of the measurement the command answers."""
    return _joint_state(out, command.stamp, _SERVOVALVE_NAMES, effort=(float(command.u),))


def reference_msg(sample: ReferenceSample, out: JointState | None = None) -> JointState:
    """reference message: position = (r, r_d1, r_d2, r_d3, r_d4)."""
    values = (float(sample.r), float(sample.r_d1), float(sample.r_d2), float(sample.r_d3), float(sample.r_d4))
    return _joint_state(out, sample.stamp, _REFERENCE_NAMES, position=values)


def clock_msg(seconds: float, out: Clock | None = None) -> Clock:
    """/clock message for the simulation time ``seconds`` [s]."""
    msg = out if out is not None else Clock()
    _set_stamp(msg.clock, seconds)
    return msg


__all__ = [
    "REJECTION_REASONS",
    "PistonSample",
    "PressureSample",
    "Rejection",
    "SensorLimits",
    "SpoolSample",
    "StampWindow",
    "clock_msg",
    "combine_measurement",
    "command_msg",
    "load_pressure_msg",
    "parse_command",
    "parse_load_pressure",
    "parse_piston",
    "parse_reference",
    "parse_spool",
    "piston_msg",
    "reference_msg",
    "seconds_to_stamp",
    "spool_msg",
    "stamp_to_seconds",
]
