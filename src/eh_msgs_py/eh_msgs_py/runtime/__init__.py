"""How the stack's processes run: what every node package's console script uses around its node.

One job per module; import from the module (this package imports nothing, so a light user such as
a test's domain lease does not load rclpy):

- :mod:`.signals`: SIGINT/SIGTERM/SIGHUP set :data:`~.signals.SHUTDOWN`; stop with the supervisor;
- :mod:`.scheduling`: SCHED_FIFO priorities, CPU affinity, and the process tuning a node applies;
- :mod:`.latency`: the CPUs' wake-up latency request (Linux PM QoS, ``/dev/cpu_dma_latency``);
- :mod:`.heap`: the garbage collector's modes and the heap freeze after start-up;
- :mod:`.environment`: ROS domain leases, loopback discovery and the project's Fast DDS profile;
- :mod:`.startup`: ``rclpy.init`` with the project's signal handling, a node's start and bring-up;
- :mod:`.spinning`: the executor choice and the spin loop;
- :mod:`.clocks`: the steady clock and ROS time;
- :mod:`.gate`: the lockstep start's wait for subscribers.

The options a benchmark measures are exactly the ones a node offers as parameters:

- ``executor``: ``events`` (rclpy.experimental.EventsExecutor, the C++
  event queue: far less Python work per callback) or ``single``
  (SingleThreadedExecutor, rclpy's default);
- ``gc_mode``: ``default``, ``freeze`` (gc.freeze() after start-up so the
  collector never rescans the long-lived objects) or ``disable``;
- ``fifo_priority``: SCHED_FIFO priority (0 = leave the scheduler alone);
  applied only when the process is permitted, otherwise logged and skipped;
- ``cpus``: CPU affinity of every thread of the process, e.g. ``"1"`` or
  ``"0,2-3"`` (empty: leave it alone); see :func:`.scheduling.set_cpu_affinity`;
- ``cpu_latency_us``: the CPUs' wake-up latency the kernel may allow while
  the process lives (Linux PM QoS, ``/dev/cpu_dma_latency``, as cyclictest
  holds it); 0 keeps idle CPUs polling instead of halting, -1 leaves the
  system's; see :func:`.latency.hold_cpu_latency`.
"""
