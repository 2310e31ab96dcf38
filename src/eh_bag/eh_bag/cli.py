"""``eh-bag``: look at, report on, replay and recover rosbag2 MCAP bags of the EH loop.

Every user error (a missing, truncated or corrupt bag, an unknown
controller, a bad ``--set``) prints one line ``eh-bag: error: FILE: problem``
on stderr and exits with status 2; a replay ``--check`` that finds the
commands disagreeing exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from eh_bag.storage import BagError, recover_bag

PROG = "eh-bag"


def _overrides(pairs: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise BagError(f"--set {pair!r}: expected NAME=VALUE, e.g. --set u_max=0.01")
        try:
            out[name] = yaml.safe_load(text)
        except yaml.YAMLError:
            raise BagError(f"--set {pair!r}: value is not a number or YAML scalar") from None
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Analyse recorded runs of the EH tracking loop: rosbag2 bag folders with MCAP storage "
            "(metadata.yaml + NAME_0.mcap ...), as written by recorder_node."
        ),
        epilog=(
            "examples:\n"
            "  eh-bag info bags/reference\n"
            "  eh-bag report bags/reference --out out/reference\n"
            "  eh-bag replay bags/reference --check\n"
            "  eh-bag replay bags/reference --preset paper\n"
            "  eh-bag replay bags/reference --set u_max=0.008\n"
            "  eh-bag identify bags/reference --out plant.yaml --plot fit.png\n"
            "  eh-bag replay bags/reference --design-from plant.yaml\n"
            "  eh-bag recover bags/20261214-193000   # after the recorder was killed\n"
            "  eh-bag season bags/ --out out/season   # every rig's health across its runs"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on long bags")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    info = sub.add_parser("info", help="topics, types, counts, rates, duration and gaps")
    info.add_argument("bag", type=Path, help="bag folder")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")

    report = sub.add_parser(
        "report",
        help="tracking metrics, loop timing, watchdog events, figures and CSV",
        description=(
            "Tracking metrics (the definitions of eh-sim --json) over the controller's ticks, loop "
            "timing and watchdog events from /diagnostics; with --out also PNG figures (tracking, error, "
            "control action, spool and pressure), trace.csv in eh-sim's columns "
            "t,r,r_d1,r_d2,r_d3,r_d4,x1,x2,x3,x4,x5,u (x5 NaN when the spool topic has no velocity) "
            "and report.json."
        ),
    )
    report.add_argument("bag", type=Path, help="bag folder")
    report.add_argument(
        "--out", type=Path, default=None, help="output folder (default: BAG_report next to the bag)"
    )
    report.add_argument("--no-files", action="store_true", help="print only; write no figures or CSV")
    report.add_argument("--metrics-start", type=float, default=2.0, help="start of the metrics window [s]")
    report.add_argument("--json", action="store_true", help="print the report as JSON")

    replay = sub.add_parser(
        "replay",
        help="recompute the commands with the controller core and compare",
        description=(
            "Feed the recorded sensor and reference streams through the controller core "
            "(eh_controller.core.registry.make_controller) and compare the recomputed commands with the "
            "recorded ones. Without options the recorded controller and preset (from /diagnostics) are "
            "used; with another --controller, --preset or --set the differences in the commands and the "
            "predicted tracking error (closed loop with the simulation plant) are reported."
        ),
    )
    replay.add_argument("bag", type=Path, help="bag folder")
    replay.add_argument("--controller", default=None, help="controller kind (default: the recorded one)")
    replay.add_argument("--preset", default=None, help="preset (default: the recorded one)")
    replay.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a controller parameter (dotted path), repeatable",
    )
    replay.add_argument(
        "--design-from",
        type=Path,
        default=None,
        metavar="PLANT.yaml",
        help="design the replayed law for this plant file's model (eh-bag identify --out); the "
        "prediction then simulates that plant for the recorded and the replayed law",
    )
    replay.add_argument("--metrics-start", type=float, default=2.0, help="start of the metrics window [s]")
    replay.add_argument("--check", action="store_true", help="exit 1 unless the commands agree")

    identify = sub.add_parser(
        "identify",
        help="estimate the plant's parameters from a recorded run",
        description=(
            "Estimate the parameters of the paper's model (m, ks, bd, alpha, beta, gamma, the servovalve "
            "Ka, tau and an, bn, cn, the friction levels of eq. (46) and the load M(t)) from the sensor "
            "topics and the commands of a bag, by least squares on the model's equations, with 95 % "
            "intervals; warns about each parameter the run does not excite, that ends on a bound of its "
            "fit or whose fit describes its data poorly (the base value is kept, or Ka, tau come from "
            "the second-order valve). Piston area, supply pressure and the stick band come from the base "
            "plant file. Then the design check: the nominal design and the design for the identified "
            "plant are simulated on the identified plant; the identified one is recommended only when "
            "it is predicted at least as good. "
            "See docs/identification.md."
        ),
    )
    identify.add_argument("bag", type=Path, help="bag folder")
    identify.add_argument(
        "--out", type=Path, default=None, metavar="PLANT.yaml", help="write the identified plant file"
    )
    identify.add_argument(
        "--plot", type=Path, default=None, metavar="PATH", help="write the fit figure (PNG)"
    )
    identify.add_argument(
        "--base",
        type=Path,
        default=None,
        metavar="PLANT.yaml",
        help="base plant file (default: eh_plant_sim/config/plant.yaml)",
    )
    identify.add_argument("--json", action="store_true", help="print the estimates as JSON")
    identify.add_argument(
        "--controller",
        default="bcsm-hinf",
        choices=("bcsm-hinf", "bcsm-ref13"),
        help="controller whose design is checked (default bcsm-hinf; the PID has no design model)",
    )
    identify.add_argument("--preset", default=None, help="its preset (default: the kind's)")
    identify.add_argument(
        "--no-check",
        action="store_true",
        help="skip the design check (the nominal and the identified design simulated on the identified "
        "plant before the design is recommended)",
    )

    season = sub.add_parser(
        "season",
        help="the health of each rig across its bags: metrics, parameters, drift and step alarms",
        description=(
            "Find every bag under the paths, file them by the recorder's rig_id and wall-clock start, "
            "analyse each bag not yet in DIR/runs.parquet as one Dask task (streaming: metrics, watchdog "
            "counts, the plant's parameters with standard errors), then detect drifts and steps of each "
            "rig's health parameters against its own first runs (robust-z CUSUM) and write "
            "DIR/runs.parquet, DIR/alarms.json and DIR/report.md. See docs/season.md."
        ),
    )
    season.add_argument(
        "paths", type=Path, nargs="+", metavar="BAG_OR_FOLDER", help="bags or folders of bags"
    )
    season.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    season.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler, e.g. tcp://HOST:8786",
    )
    season.add_argument(
        "--workers", type=int, default=None, metavar="N", help="local cluster's workers (default: the cores)"
    )
    season.add_argument(
        "--baseline",
        type=int,
        default=None,
        metavar="K",
        help="runs of each rig forming its baseline (default 5)",
    )
    season.add_argument("--base", type=Path, default=None, metavar="PLANT.yaml", help="base plant file")
    season.add_argument("--json", action="store_true", help="print the outcome as JSON")

    recover = sub.add_parser(
        "recover",
        help="make a bag readable after the recorder was killed",
        description=(
            "Rewrite each MCAP part that lacks its summary (recorder killed, disk full) from its complete "
            "chunks and regenerate metadata.yaml from the parts' contents. At most the last flush period "
            "(0.5 s by default) of data is lost."
        ),
    )
    recover.add_argument("bag", type=Path, help="bag folder")
    return parser


def _run(args: argparse.Namespace) -> int:
    progress = not args.no_progress
    if args.command == "info":
        from eh_bag.info import bag_info, format_info  # noqa: PLC0415 - keep --help fast

        summary = bag_info(args.bag, progress=progress)
        print(json.dumps(summary, indent=2) if args.json else format_info(summary))
        return 0
    if args.command == "report":
        from eh_bag.report import format_report, make_report  # noqa: PLC0415

        out = None if args.no_files else (args.out or args.bag.parent / f"{args.bag.name}_report")
        result = make_report(args.bag, out, t_start=args.metrics_start, progress=progress)
        print(json.dumps(result.document(), indent=2) if args.json else format_report(result))
        return 0
    if args.command == "replay":
        from eh_bag.replay import format_replay, replay  # noqa: PLC0415

        overrides = _overrides(args.overrides)
        outcome = replay(
            args.bag, args.controller, args.preset, overrides, args.metrics_start, progress, args.design_from
        )
        print(format_replay(outcome))
        return 1 if args.check and not outcome.comparison.agree else 0
    if args.command == "identify":
        from eh_bag.identify import format_identification, identification_document, identify_bag  # noqa: PLC0415

        found = identify_bag(
            args.bag,
            args.base,
            args.out,
            args.plot,
            progress,
            check=not args.no_check,
            controller=args.controller,
            preset=args.preset,
        )
        print(
            json.dumps(identification_document(found), indent=2)
            if args.json
            else format_identification(found)
        )
        if args.out is not None:
            check = found.design_check
            note = (
                " (the identified plant; not recommended as design_from, see the design check)"
                if check is not None and not check.recommended
                else ""
            )
            print(f"plant file: {args.out}{note}", file=sys.stderr if args.json else sys.stdout)
        return 0
    if args.command == "season":
        from eh_bag.season import BASELINE_RUNS, format_season, run_season  # noqa: PLC0415

        if args.workers is not None and args.workers < 1:
            raise BagError(f"--workers {args.workers}: need at least 1")
        season_outcome = run_season(
            args.paths,
            args.out,
            args.scheduler,
            args.workers,
            args.base,
            args.baseline if args.baseline is not None else BASELINE_RUNS,
        )
        print(
            json.dumps(season_outcome, indent=2, default=str) if args.json else format_season(season_outcome)
        )
        return 0
    results = recover_bag(args.bag)
    for r in results:
        what = f"rewritten ({r.problem})" if r.rewritten else "intact, kept"
        print(f"{r.path}: {r.messages} messages, {what}")
    print(f"{args.bag / 'metadata.yaml'}: regenerated")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``eh-bag``."""
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except BagError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"{PROG}: error: {err.filename or getattr(args, 'bag', '')}: {err.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
