"""Shared helpers of the tests: a probe node (:class:`RosProbe`), received-message buffers,
:func:`wait_until`. The fixtures that use them are in ``tests/conftest.py``; the rig's own integrator
(``rig_physics``), the Foxglove client and the e-stop panel are modules beside this one."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass
class Received:
    """Messages received on one topic, each with its steady-clock receive time [s]."""

    messages: list[Any] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def snapshot(self) -> tuple[list[Any], list[float]]:
        """A consistent copy of (messages, receive times)."""
        with self.lock:
            return list(self.messages), list(self.times)

    def since(self, t0: float) -> list[Any]:
        """Messages received at or after ``t0`` [s, time.monotonic()]."""
        messages, times = self.snapshot()
        return [m for m, t in zip(messages, times, strict=True) if t >= t0]


def _qualified(node_name: str) -> str:
    """A node's full name: a bare name is in the namespace eh-bringup and ros_argv push (/eh)."""
    from eh_msgs_py.topics import DEFAULT_NAMESPACE

    return node_name if node_name.startswith("/") else f"{DEFAULT_NAMESPACE}/{node_name}"


class RosProbe:
    """A test-side rclpy node on its own context and domain, spinning in a thread."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("eh_test_probe", context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self._clients: dict[str, Any] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            with self._lock:
                self._executor.spin_once(timeout_sec=0.01)

    def subscribe(self, msg_type: Any, topic: str, qos: Any) -> Received:
        """Record every message on ``topic``."""
        received = Received()

        def callback(msg: Any) -> None:
            with received.lock:
                received.messages.append(msg)
                received.times.append(time.monotonic())

        with self._lock:
            self.node.create_subscription(msg_type, topic, callback, qos)
        return received

    def publisher(self, msg_type: Any, topic: str, qos: Any) -> Any:
        """A publisher on ``topic``."""
        with self._lock:
            return self.node.create_publisher(msg_type, topic, qos)

    def call(
        self, srv_type: Any, service: str, request: Any, timeout: float = 10.0, attempts: int = 1
    ) -> Any:
        """Call ``service`` and return its response; ``attempts`` > 1 only for an idempotent request.

        One client per service, made once: a client made for each call has its first request raced
        against the discovery of its response reader. A response can still be lost that way (fresh-clone
        and CI runs of 2026-12-21: a GetState and a set_parameters answered never, after
        wait_for_service had returned): an idempotent request is sent again after ``timeout``.
        """
        with self._lock:
            client = self._clients.get(service)
            if client is None:
                client = self._clients[service] = self.node.create_client(srv_type, service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"{service} not available")
        for _ in range(attempts):
            future = client.call_async(request)
            if wait_until(future.done, timeout, poll=0.01):
                return future.result()
            client.remove_pending_request(future)
        raise TimeoutError(f"{service} did not answer ({attempts} x {timeout:g} s)")

    def set_parameters(self, node_name: str, values: dict[str, Any], timeout: float = 10.0) -> list[Any]:
        """Set parameters on a remote node through its set_parameters service; the results (a
        parameter set twice to one value is set once: sent again when the answer does not come)."""
        from rcl_interfaces.srv import SetParameters  # type: ignore[import-untyped]
        from rclpy.parameter import Parameter

        request = SetParameters.Request()
        request.parameters = [
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()
        ]
        service = f"{_qualified(node_name)}/set_parameters"
        return list(self.call(SetParameters, service, request, timeout, attempts=3).results)

    def get_parameters(self, node_name: str, names: list[str], timeout: float = 10.0) -> list[Any]:
        """Current values of remote parameters (python values)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        service = f"{_qualified(node_name)}/get_parameters"
        response = self.call(GetParameters, service, GetParameters.Request(names=names), timeout, attempts=3)
        return [parameter_value_to_python(value) for value in response.values]

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown()
        self.node.destroy_node()
        self._context.try_shutdown()


def wait_until(predicate: Callable[[], bool], timeout: float, poll: float = 0.05) -> bool:
    """Poll ``predicate`` until it holds (True) or ``timeout`` [s] passed (False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(poll)
    return predicate()
