"""The command line of ``eh-bringup``: ``run``, ``demo`` and ``nodes``; exit statuses."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from eh_bringup.bringup.checks import check_params
from eh_bringup.bringup.errors import ParameterError
from eh_bringup.bringup.layout import LAYOUTS, process_set
from eh_bringup.bringup.options import MODES, PROG, RunOptions
from eh_bringup.bringup.params import parse_param_assignments
from eh_bringup.bringup.run import run_stack
from eh_bringup.bringup.signals import raise_on_stop_signals, restore_handlers, stop_signal_of
from eh_bringup.bringup.summary import summarise
from eh_msgs_py import topics


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Run the EH loop as separate ROS 2 processes: reference, controller, simulator, recorder",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser, duration: float, mode: str) -> None:
        p.add_argument("--mode", choices=MODES, default=mode, help=f"time mode (default {mode})")
        p.add_argument(
            "--duration",
            type=float,
            default=duration,
            help=f"[s] sim (lockstep) or wall (realtime) time (default {duration:g})",
        )
        p.add_argument(
            "--record", action=argparse.BooleanOptionalAction, default=True, help="record a bag (default on)"
        )
        p.add_argument("--controller", help="controller kind (default: the preset's)")
        p.add_argument("--preset", help="controller preset (default: the kind's default)")
        p.add_argument(
            "--overrides", default="", help="controller overrides, a YAML mapping: '{u_max: 0.008}'"
        )
        p.add_argument(
            "--reference",
            help="reference profile (chen, hold, step, sine, multisine, excitation: the identification run "
            "of docs/identification.md)",
        )
        p.add_argument("--params-file", type=Path, help="ROS params file replacing config/<mode>.yaml")
        p.add_argument("--run-dir", type=Path, help="folder for logs (default out/runs/<date-time>)")
        p.add_argument("--bag", type=Path, help="bag folder (default bags/<date-time>; must not exist)")
        p.add_argument("--quiet", action="store_true", help="no progress lines")
        p.add_argument(
            "--layout",
            choices=LAYOUTS,
            default="composed",
            help="composed (default): the loop's nodes in one container process, with the simulator in "
            "a fixed read-update-write order each period; processes: every node a process of its own",
        )
        p.add_argument(
            "--urdf",
            type=Path,
            help="URDF of the rig: published on robot_description for the controller's limits, and the "
            "simulator's end stops (default: the joint_limits parameters, the paper's cylinder)",
        )
        p.add_argument(
            "--namespace",
            default=topics.DEFAULT_NAMESPACE,
            help=f"namespace of the loop's topics, pushed on every node (default {topics.DEFAULT_NAMESPACE})",
        )
        p.add_argument(
            "--param",
            action="append",
            default=[],
            metavar="NODE.NAME=VALUE",
            help="set one node parameter (YAML value), e.g. controller_node.stale_timeout_s=0.01",
        )

    run = sub.add_parser("run", help="run the loop")
    common(run, 10.0, "lockstep")
    run.add_argument(
        "--no-sim", dest="simulator", action="store_false", help="leave the simulator out (hardware driver)"
    )
    run.add_argument(
        "--ros2-control",
        type=Path,
        metavar="FILE",
        help="the plant is a rig that runs ros2_control (joint_state_broadcaster, forward_command_controller "
        "or a JointState command topic), mapped by the YAML FILE (docs/driver-guide.md); with --mode "
        "realtime --no-sim",
    )
    demo = sub.add_parser("demo", help="lockstep run of 10 s sim time, recorded, with its metrics")
    common(demo, 10.0, "lockstep")
    nodes = sub.add_parser(
        "nodes", help="print the processes a run starts (package executable [arguments]: the nodes in it)"
    )
    nodes.add_argument("--no-sim", dest="simulator", action="store_false")
    nodes.add_argument("--no-record", dest="record", action="store_false")
    nodes.add_argument("--layout", choices=LAYOUTS, default="composed")
    nodes.add_argument("--mode", choices=MODES, default="lockstep")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``eh-bringup``: 0 for a run that completed with metrics, 1 for one that did not,
    2 for a run refused before anything started, 128 + N when signal N stopped it."""
    args = build_parser().parse_args(argv)
    if args.command == "nodes":
        _print_nodes(args)
        return 0
    try:
        options = _run_options(args)
        check_params(options)  # before anything starts (run_stack checks again, for its other callers)
    except (ParameterError, FileNotFoundError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(
        f"[{PROG}] {args.command}: {options.mode}, {options.duration:g} s, "
        f"record={'on' if options.record else 'off'}, simulator={'on' if options.simulator else 'off'}",
        flush=True,
    )
    previous = raise_on_stop_signals()
    try:
        result = run_stack(options)
    except (ParameterError, FileNotFoundError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, RuntimeError) as err:
        signum = stop_signal_of(err)
        if signum is None:
            raise
        name = signal.Signals(signum).name
        print(f"{PROG}: {name}: every node stopped; exit status {128 + signum}", file=sys.stderr)
        return 128 + signum
    finally:
        restore_handlers(previous)
    return summarise(result, options.duration, options.mode)


def _print_nodes(args: argparse.Namespace) -> None:
    """``eh-bringup nodes``: each process a run starts (package executable [arguments]: its nodes)."""
    for proc in process_set(simulator=args.simulator, record=args.record, layout=args.layout, mode=args.mode):
        print(
            " ".join([proc.package, proc.executable, *proc.args])
            + ": "
            + ", ".join(n.name for n in proc.nodes)
        )


def _run_options(args: argparse.Namespace) -> RunOptions:
    """The options of a ``run`` or ``demo`` command line; ParameterError for a bad ``--param``."""
    return RunOptions(
        node_params=parse_param_assignments(args.param),
        mode=args.mode,
        duration=args.duration,
        record=args.record,
        simulator=getattr(args, "simulator", True),
        controller=args.controller,
        preset=args.preset,
        overrides=args.overrides,
        reference=args.reference,
        params_file=args.params_file,
        run_dir=args.run_dir,
        bag_dir=args.bag,
        progress=not args.quiet,
        layout=args.layout,
        namespace=args.namespace,
        urdf=args.urdf,
        ros2_control=getattr(args, "ros2_control", None),
    )
