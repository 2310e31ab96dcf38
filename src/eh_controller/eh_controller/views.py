"""The controller's decimated views (eh_msgs_py.views) on ROS topics: what the node calls, in one place.

The node calls :meth:`ControllerViews.step` once per control step that had a measurement (the
reference, the measurement and the command it computed), :meth:`ControllerViews.publish_state` with
each /diagnostics report and at each lifecycle transition. The envelope views cost one tuple append per
step and, every 10 ms, one reduction and three publications of pre-encoded CDR bytes (``bench views``).
Publishers are best effort (:data:`eh_msgs_py.qos.VIEW_QOS`): no reader can hold the loop back.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from eh_msgs_py import diagnostics as diag
from eh_msgs_py import views
from eh_msgs_py.conversions import seconds_to_stamp
from eh_msgs_py.qos import VIEW_QOS


class ControllerViews:
    """Publishers of view/tracking, view/valve, view/pressure (100 Hz), view/state and view/loop (10 Hz)
    of ``node``, relative names (the node's namespace)."""

    def __init__(self, node: Any) -> None:
        self._node = node
        self.decimator = views.ViewDecimator()
        self.publishers: dict[str, Any] = {
            topic.name: node.create_publisher(JointState, topic.name, VIEW_QOS)
            for topic in views.ENVELOPE_TOPICS
        }
        self.publishers[views.STATE.name] = node.create_publisher(DiagnosticArray, views.STATE.name, VIEW_QOS)
        self.publishers[views.LOOP.name] = node.create_publisher(JointState, views.LOOP.name, VIEW_QOS)
        self._loop_msg = JointState()
        self._loop_msg.name = list(views.LOOP_KEYS)

    def step(self, stamp: float, r: float, x1: float, u: float, x4: float, x3: float) -> None:
        """One control step's sample (the measurement's stamp [s]); publishes a window when it closes."""
        closed = self.decimator.add(stamp, r, x1, u, x4, x3)
        if closed is not None:
            publishers = self.publishers
            for topic, data in closed:
                publishers[topic.name].publish(data)

    def publish_state(
        self,
        stamp: float,
        level: int,
        message: str,
        states: Mapping[str, object],
        values: Mapping[str, object] | None = None,
    ) -> None:
        """view/state (``states`` as strings; ``level`` and ``message`` as /diagnostics says them) stamped
        ``stamp`` [s, ROS time], and view/loop from ``values`` (the /diagnostics values) when given."""
        status = diag.make_status(
            f"{self._node.get_name()}: view/state", level, message, dict(views.state_values(states))
        )
        self.publishers[views.STATE.name].publish(diag.make_array(stamp, [status]))
        if values is not None:
            msg = self._loop_msg
            msg.header.stamp = seconds_to_stamp(stamp)
            msg.position = views.loop_values(values)
            self.publishers[views.LOOP.name].publish(msg)

    def destroy(self) -> None:
        """Release the publishers."""
        for publisher in self.publishers.values():
            self._node.destroy_publisher(publisher)
        self.publishers.clear()
