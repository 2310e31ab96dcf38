"""The controller's step core (eh_controller.core.cycle) in a process without rclpy.

The per-period work of the controller node (the input latch, the watchdog, the envelope, the law,
the log row) is a core of its own; this test runs it in a fresh Python process, with the synthesized
default law (eh_controller.law.build_law: the Riccati designs (17), (26) for a 1 ms sample time), and
checks there that rclpy was never imported, that each lockstep sample gets one command stamped with
it, that those commands are the law's own (the same law stepped directly on the same measurement and
reference), that a sample already answered is recognised as such, and that a rejected message makes
the next step the safe command.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import json, math, sys

    from eh_controller.core.cycle import Cycle, CycleSettings, stamp_ns
    from eh_controller.core.envelope import EnvelopeConfig
    from eh_controller.core.estop import EStopLatch
    from eh_controller.core.plausibility import PlausibilityConfig
    from eh_controller.core.watchdog import WatchdogConfig
    from eh_controller.law import build_law
    from eh_msgs_py import conversions as conv
    from eh_msgs_py.robot_description import JointLimits
    from eh_msgs_py.samples import ReferenceSample

    class Log:
        def __init__(self):
            self.lines = []
        def info(self, message, **kwargs):
            self.lines.append(("info", message))
        def warning(self, message, **kwargs):
            self.lines.append(("warning", message))
        def error(self, message, **kwargs):
            self.lines.append(("error", message))

    class Rejections:
        def __init__(self):
            self.added = []
        def add(self, topic, rejection):
            self.added.append((topic, rejection.reason))

    PERIOD = 1e-3
    law, u_max = build_law("bcsm-hinf", "", "", PERIOD)
    twin, _ = build_law("bcsm-hinf", "", "", PERIOD)
    emitted = []
    rejections = Rejections()
    core = Cycle(
        law, u_max, CycleSettings(lockstep=True, period=PERIOD, keep_log=True),
        watchdog=WatchdogConfig(), plausibility=PlausibilityConfig(), joint_limits=JointLimits(),
        envelope=EnvelopeConfig(), estop=EStopLatch(), logger=Log(), rejections=rejections,
        emit=lambda command, m, r: emitted.append((command, m, r)), ros_now=lambda: 0.0,
    )
    core.restart(JointLimits())

    def sample(k, x1):
        t = 1.0 + k * PERIOD
        w = 2.0 * math.pi
        ref = ReferenceSample(t, 0.005 * math.sin(w * t), 0.005 * w * math.cos(w * t),
                              -0.005 * w**2 * math.sin(w * t), -0.005 * w**3 * math.cos(w * t),
                              0.005 * w**4 * math.sin(w * t))
        sensors = conv.PistonSample(t, x1, 0.0), conv.PressureSample(t, 1.0e5), conv.SpoolSample(t, 0.0, 0.0)
        return (t, ref, *sensors)

    steps, same, stamps_ok = 0, 0, 0
    x1 = 0.0
    for k in range(200):
        t, ref, piston, pressure, spool = sample(k, x1)
        core.latch.take_reference(ref)
        core.take_piston(piston, None)
        core.latch.take_pressure(pressure)
        core.latch.take_spool(spool)
        now = core.lockstep_due()
        if now is None:
            continue
        command = core.tick(now)
        steps += 1
        stamps_ok += command is not None and command.stamp == t
        _, measurement, reference = emitted[-1]
        out = twin.step(measurement, reference)
        same += out.u == command.u
        x1 += 1e-5 * command.u / u_max  # the piston moves a little with the command: a varying input
    repeat = core.answered(stamp_ns(t)) is emitted[-1][0]
    # A rejected piston message: the input is invalid, the next step is the safe command.
    k = 200
    t, ref, piston, pressure, spool = sample(k, x1)
    core.latch.take_reference(ref)
    core.take_piston(conv.Rejection("non_finite", "position is nan"), None)
    core.latch.take_pressure(pressure)
    core.latch.take_spool(spool)
    fault = core.tick(t)
    print(json.dumps({
        "rclpy": "rclpy" in sys.modules,
        "steps": steps,
        "stamps_ok": stamps_ok,
        "same": same,
        "nonzero": sum(1 for c, _, _ in emitted[:200] if c.u != 0.0),
        "repeat": repeat,
        "rejected": rejections.added,
        "fault_u": fault.u,
        "watchdog": str(core.watchdog.state),
        "log_rows": len(core.log),
    }))
    """
)


def test_the_step_runs_without_rclpy_and_gives_the_laws_commands() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rclpy"] is False
    assert result["steps"] == 200
    assert result["stamps_ok"] == 200
    assert result["same"] == 200  # the command is the law's step on the latched measurement and reference
    assert result["nonzero"] > 150  # the law engaged (not the safe command throughout)
    assert result["repeat"] is True
    assert result["rejected"] == [["joint_states", "non_finite"]]
    assert result["fault_u"] == 0.0
    assert result["watchdog"] == "fault"
    assert result["log_rows"] == 201
