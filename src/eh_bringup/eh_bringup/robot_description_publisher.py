"""``robot_description_publisher``: the rig's URDF on the ``robot_description`` topic, latched.

What robot_state_publisher does for a robot (without the transforms, which this rig does not need):
the URDF text of the parameter ``urdf_file`` (or the ``robot_description`` parameter itself) is
checked (the piston joint's limits must parse), then published once as std_msgs/String with
RELIABLE + TRANSIENT_LOCAL durability, so a controller that starts later still receives it; the
node stays up until SIGINT/SIGTERM (a latched message lives as long as its writer).

    ros2 run eh_bringup robot_description_publisher --ros-args -r __ns:=/eh -p urdf_file:=rig.urdf

``eh-bringup run --urdf FILE`` and the launch file's ``urdf:=FILE`` start it in the loop's namespace.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node
from std_msgs.msg import String

from eh_msgs_py.params import ParameterError
from eh_msgs_py.qos import ROBOT_DESCRIPTION_QOS
from eh_msgs_py.robot_description import (
    ROBOT_DESCRIPTION_TOPIC,
    parse_robot_description,
    read_robot_description,
)
from eh_msgs_py.runtime.spinning import make_executor, spin_until
from eh_msgs_py.runtime.startup import start_node

NODE_NAME = "robot_description_publisher"


class RobotDescriptionPublisher(Node):
    """Publishes the URDF once, latched; see the module docstring."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        path = str(self.declare_parameter("urdf_file", "").value)
        text = str(self.declare_parameter("robot_description", "").value)
        if path:
            text = read_robot_description(path)
        elif text:
            parse_robot_description(text)
        else:
            raise ParameterError("urdf_file: give the URDF file (or the robot_description parameter)")
        self._publisher: Any = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, ROBOT_DESCRIPTION_QOS)
        self._publisher.publish(String(data=text))
        self.get_logger().info(f"published {self._publisher.topic_name} ({len(text)} characters, latched)")


def main(args: list[str] | None = None) -> None:
    """Console script ``robot_description_publisher``."""
    node = start_node(RobotDescriptionPublisher, NODE_NAME, args)
    spin_until(node, make_executor("single"), lambda: False)
    sys.exit(0)


if __name__ == "__main__":
    main()
