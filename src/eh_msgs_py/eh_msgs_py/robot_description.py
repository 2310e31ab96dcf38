"""The rig's robot description (URDF): the piston joint's stroke and speed limits, as ros2_control reads them.

The rig is described as ROS describes robots: a URDF whose ``piston`` joint
is prismatic (x1 along its axis, 0 at mid-stroke) with

- ``<limit lower upper velocity effort/>``: the hard end stops [m] (the
  cylinder's end caps), the largest piston speed [m/s], the largest force [N];
- ``<safety_controller soft_lower_limit soft_upper_limit k_position
  k_velocity/>``: the soft limits [m] the controller keeps the piston inside,
  and the gains of its braking command (ros2_control's safety controller:
  ``k_position`` [1/s] turns the distance beyond a soft limit into a speed
  back inside, ``k_velocity`` [command per m/s] the speed error into the
  command; for this actuator the command is the servovalve input u [-]).

The controller takes the URDF as ros2_control's controller manager does in
Jazzy: from the ``robot_description`` topic (std_msgs/String, transient local,
as robot_state_publisher publishes it; :data:`ROBOT_DESCRIPTION_TOPIC`) or a
``robot_description`` parameter; without either, :class:`JointLimits` from
parameters, whose defaults are the paper's cylinder (the shipped
``eh_bringup/urdf/eh_rig.urdf`` holds the same numbers; a test checks it).

Parsing uses the ROS URDF parser, urdfdom-py (module ``urdf_parser_py``).
Pure Python, no rclpy.
"""

from __future__ import annotations

import io
import math
from contextlib import redirect_stderr
from dataclasses import dataclass
from pathlib import Path

from eh_msgs_py.params import ParameterError, spec, validate_fields
from eh_msgs_py.topics import PISTON_JOINT

ROBOT_DESCRIPTION_TOPIC = "robot_description"
"""Relative topic name (in the loop's namespace: /eh/robot_description): std_msgs/msg/String, the URDF
text, RELIABLE + TRANSIENT_LOCAL depth 1 (:func:`eh_msgs_py.qos.robot_description_qos`)."""
ROBOT_DESCRIPTION_TYPE = "std_msgs/msg/String"


@dataclass(frozen=True)
class JointLimits:
    """Stroke and speed limits of the piston joint (SI), with the soft limits of its safety controller.

    Defaults: the paper's cylinder (Loukianov et al. 2009 publish no stroke; see the shipped URDF's
    comment for where each number comes from).
    """

    lower: float = spec(-0.075, unit="m", low=-1.0, high=1.0, description="hard lower end stop (limit lower)")
    upper: float = spec(0.075, unit="m", low=-1.0, high=1.0, description="hard upper end stop (limit upper)")
    velocity: float = spec(
        2.0, unit="m/s", low=0.0, low_inclusive=False, description="largest piston speed (limit velocity)"
    )
    effort: float = spec(3350.0, unit="N", low=0.0, description="largest piston force (limit effort)")
    soft_lower: float = spec(
        -0.070, unit="m", low=-1.0, high=1.0, description="soft lower limit (safety_controller)"
    )
    soft_upper: float = spec(
        0.070, unit="m", low=-1.0, high=1.0, description="soft upper limit (safety_controller)"
    )
    k_position: float = spec(
        20.0,
        unit="1/s",
        low=0.0,
        low_inclusive=False,
        description="safety_controller k_position: speed back inside per metre beyond the hold position",
    )
    k_velocity: float = spec(
        0.005,
        unit="1/(m/s)",
        low=0.0,
        description="safety_controller k_velocity: servovalve input per m/s of speed error while braking",
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.lower < self.upper:
            raise ParameterError(f"lower: {self.lower:g} m must be below upper {self.upper:g} m")
        if not self.lower <= self.soft_lower < self.soft_upper <= self.upper:
            raise ParameterError(
                f"soft limits: [{self.soft_lower:g}, {self.soft_upper:g}] m must lie inside the end stops "
                f"[{self.lower:g}, {self.upper:g}] m, lower below upper"
            )

    def inside_soft(self, position: float) -> bool:
        """True when ``position`` [m] lies within the soft limits (bounds included)."""
        return self.soft_lower <= position <= self.soft_upper


def parse_robot_description(xml: str, joint: str = PISTON_JOINT) -> JointLimits:
    """The limits of ``joint`` in the URDF text ``xml``; ParameterError (one line) when they are not there.

    The joint must be prismatic with a ``<limit>``; without a ``<safety_controller>`` the soft limits
    are the hard ones and the gains the defaults (ros2_control does the same: no soft limits, no
    braking before the end stop).
    """
    from urdf_parser_py.urdf import URDF  # type: ignore[import-untyped]  # noqa: PLC0415 - lxml only when parsed

    if not xml.strip():
        raise ParameterError("robot_description: empty")
    messages = io.StringIO()
    try:
        with redirect_stderr(messages):  # the parser prints notes on unknown tags to stderr
            robot = URDF.from_xml_string(xml.encode("utf-8"))
    except Exception as err:  # the parser raises lxml, assertion and value errors alike
        raise ParameterError(f"robot_description: not a valid URDF ({str(err).splitlines()[0]})") from None
    found = {j.name: j for j in robot.joints}
    if joint not in found:
        names = ", ".join(found) or "none"
        raise ParameterError(
            f"robot_description: no joint {joint!r} in robot {robot.name!r} (joints: {names})"
        )
    entry = found[joint]
    if entry.type != "prismatic":
        raise ParameterError(f"robot_description: joint {joint!r} is {entry.type}, expected prismatic")
    limit = entry.limit
    if limit is None or limit.velocity is None:
        raise ParameterError(
            f"robot_description: joint {joint!r} has no <limit lower upper velocity effort/>"
        )
    safety = entry.safety_controller
    defaults = JointLimits()
    values = {
        "lower": limit.lower,
        "upper": limit.upper,
        "velocity": limit.velocity,
        "effort": limit.effort if limit.effort is not None else defaults.effort,
        "soft_lower": safety.soft_lower_limit if safety is not None else limit.lower,
        "soft_upper": safety.soft_upper_limit if safety is not None else limit.upper,
        "k_position": safety.k_position if safety is not None and safety.k_position else defaults.k_position,
        "k_velocity": (
            safety.k_velocity if safety is not None and safety.k_velocity is not None else defaults.k_velocity
        ),
    }
    for name, value in values.items():
        if not math.isfinite(float(value)):
            raise ParameterError(f"robot_description: joint {joint!r}: {name} is {value!r}")
    try:
        return JointLimits(**{name: float(value) for name, value in values.items()})
    except ParameterError as err:
        raise ParameterError(f"robot_description: joint {joint!r}: {err}") from None


def read_robot_description(path: str | Path) -> str:
    """The URDF text of ``path``, checked (ParameterError naming the file when it cannot be used)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError(f"{path}: cannot read ({err.strerror})") from None
    try:
        parse_robot_description(text)
    except ParameterError as err:
        raise ParameterError(f"{path}: {err}") from None
    return text


__all__ = [
    "ROBOT_DESCRIPTION_TOPIC",
    "ROBOT_DESCRIPTION_TYPE",
    "JointLimits",
    "parse_robot_description",
    "read_robot_description",
]
