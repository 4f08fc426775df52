"""``furuta identify BAG --plant START --out RIG.yaml [--json FIT.json]``: a rig's parameters
fitted to a recorded run (ros_ws.studies.identify), written as a rig file."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ros_ws.cli.common import add_plant, check_range, default


def identify(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from interfaces.plant_params import rig_file_or_exit
    from ros_ws.graph.artifacts import recorded_design_rig
    from ros_ws.studies.identify import identify as fit_bag
    from ros_ws.studies.identify import report_lines, write_fitted_rig

    if not 0.0 < args.hold_out < 1.0:
        raise ConfigError(f"--hold-out must be in (0, 1), got {args.hold_out:g}")
    check_range("--window", args.window, 0.02, 10.0)
    start = args.plant or recorded_design_rig(Path(args.bag))
    if start is None:
        raise ConfigError(f"{args.bag}: no params.yaml beside the bag to say its rig: give "
                          "--plant START")
    fit = fit_bag(args.bag, rig_file_or_exit(start), window_s=args.window,
                  hold_out=args.hold_out)
    print("\n".join(report_lines(fit)))
    print(f"fitted rig file: {write_fitted_rig(fit, args.out)}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(fit.as_dict(), indent=2))
        print(f"fit: {args.json}")
    return 0


def register(parser: argparse.ArgumentParser) -> None:
    from ros_ws.studies.identify import identify as fit_bag

    parser.add_argument("bag", help="a run's bag (its encoders' joint states and applied "
                        "commands; `furuta run identify --plant RIG` records one)")
    add_plant(parser, default=None, what="START: the rig file whose model is fitted and "
              "whose layout the result keeps")
    parser.add_argument("--out", required=True, metavar="RIG.yaml",
                        help="the fitted rig file to write")
    parser.add_argument("--json", default=None, metavar="FIT.json",
                        help="also the fit as JSON (values, intervals, RMS)")
    parser.add_argument("--window", type=float, default=default(fit_bag, "window_s"),
                        metavar="S", help="shooting window length in seconds (default "
                        f"{default(fit_bag, 'window_s'):g})")
    parser.add_argument("--hold-out", type=float, default=default(fit_bag, "hold_out"),
                        metavar="FRACTION", help="the last share of the bag not fitted, for "
                        f"the held-out RMS (default {default(fit_bag, 'hold_out'):g})")
    parser.set_defaults(func=identify)
