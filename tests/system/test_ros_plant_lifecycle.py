"""The simulator node builds in configure and releases in cleanup, as the lifecycle promises."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros

SAMPLE_TOPICS = {"/joint_states", "/load_pressure", "/spool"}
"""The sample topics of a simulator without a namespace (eh-bringup sets /eh)."""


def test_the_simulator_builds_in_configure_and_releases_in_cleanup(ros_domain: int) -> None:
    import rclpy
    import rclpy.utilities
    from rclpy.lifecycle import TransitionCallbackReturn

    from eh_plant_sim.node import PlantSimNode

    rclpy.init(args=["--ros-args", "-p", "mode:=lockstep"], domain_id=ros_domain)
    node = PlantSimNode()
    try:

        def published() -> set[str]:
            return {p.topic_name for p in node.publishers} & (SAMPLE_TOPICS | {"/clock"})

        # Constructed: parameters declared and checked, nothing built.
        assert node.has_parameter("sensors.piston_position_noise")
        assert published() == set()
        assert node.diagnostics_channel() is None
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert published() == SAMPLE_TOPICS | {"/clock"}
        assert node.rig.steps == 0
        assert node.diagnostics_channel() is not None
        node.write(0.004)
        assert node.rig.steps == 1
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert published() == set()
        assert node.diagnostics_channel() is None
        # Configured again: a new rig, from its start.
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert published() == SAMPLE_TOPICS | {"/clock"}
        assert node.rig.steps == 0
        assert node.rig.u == 0.0
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()
