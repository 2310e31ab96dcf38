"""An operator's panel in a process of its own, for the e-stop tests (tests/system/test_ros_estop.py).

python estop_panel.py publish true|false [--hold S] [--namespace /eh]
    publish the e-stop state once on <namespace>/estop (std_msgs/Bool, the contract's QoS:
    reliable, transient local), print "published", stay alive S seconds repeating it at 5 Hz
    (a panel stays up; transient local gives its state to a late subscriber), then exit 0
python estop_panel.py reset [--node /eh/controller_node]
    call <node>/reset_estop (std_srvs/Trigger) and print one JSON line {"success": .., "message": ..}
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
import rclpy.utilities
from std_msgs.msg import Bool
from std_srvs.srv import Trigger  # type: ignore[import-untyped]

from eh_msgs_py import topics
from eh_msgs_py.qos import ESTOP_QOS


def main() -> int:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command", required=True)
    pub = sub.add_parser("publish")
    pub.add_argument("value", choices=("true", "false"))
    pub.add_argument("--hold", type=float, default=3600.0)
    pub.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    reset = sub.add_parser("reset")
    reset.add_argument("--node", default=topics.DEFAULT_NAMESPACE + "/controller_node")
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("estop_panel")
    try:
        if args.command == "publish":
            publisher = node.create_publisher(Bool, topics.ESTOP.resolve(args.namespace), ESTOP_QOS)
            msg = Bool(data=args.value == "true")
            publisher.publish(msg)
            print("published", flush=True)
            end = time.monotonic() + args.hold
            # A panel repeats its state (5 Hz here): repeats change nothing at the controller.
            while time.monotonic() < end and rclpy.utilities.ok():
                rclpy.spin_once(node, timeout_sec=0.2)
                publisher.publish(msg)
            return 0
        client = node.create_client(Trigger, f"{args.node}/reset_estop")
        if not client.wait_for_service(timeout_sec=30.0):
            print(json.dumps({"error": "no service"}), flush=True)
            return 1
        # A request right after discovery can be lost (the server's response writer not matched to this
        # client yet): ask again after 3 s, at most 10 times.
        for _ in range(10):
            future = client.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=3.0)
            if future.done():
                break
            print("no answer in 3 s, asking again", flush=True)
        if not future.done():
            print(json.dumps({"error": "no answer"}), flush=True)
            return 1
        result = future.result()
        print(json.dumps({"success": bool(result.success), "message": str(result.message)}), flush=True)
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
