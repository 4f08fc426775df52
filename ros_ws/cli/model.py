"""``furuta model {build, certify, obstruction, push-box, tube-certificate, lmpc-design,
swing-up-limit}``: what the
controllers are built from, checked on the model (no graph)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ros_ws.cli.common import action, add_plant, add_results, rig, write_results


def build(args: argparse.Namespace) -> int:
    from ros_ws.graph.build import build_artifacts

    build_artifacts(rig(args), controllers=args.controllers or None)
    return 0


def certify(args: argparse.Namespace) -> int:
    from interfaces.paths import TNMPC_FILE
    from interfaces.plant_params import load_plant_params, rig_file_or_exit
    from ros_ws.studies.certify import certify as run_certify

    code, text = run_certify(Path(args.json) if args.json else None,
                             rig_file_or_exit(rig(args)), Path(args.tnmpc_file or TNMPC_FILE))
    name = load_plant_params(rig(args)).name
    write_results(args, f"certificate-{name}", f"The T-NMPC's certificate, rig {name}", text)
    return code


def obstruction(args: argparse.Namespace) -> int:
    from ros_ws.studies.obstruction import default_out
    from ros_ws.studies.obstruction import obstruction as run_obstruction

    out = Path(args.out) if args.out else default_out(args.box, args.arm_angle)
    code, text = run_obstruction(args.box, args.rho, args.arm_angle, out, args.table)
    write_results(args, "obstruction", "No fixed metric contracts the whole in-charge region",
                  text)
    return code


def push_box(args: argparse.Namespace) -> int:
    from interfaces.plant_params import load_plant_params
    from ros_ws.graph import progress
    from ros_ws.studies.push_box import push_box_report

    text = push_box_report(load_plant_params(rig(args)), progress.show)
    print(text)
    write_results(args, "push-box", "What a fixed metric gives over the 6.2 push's box", text)
    return 0


def tube_certificate(args: argparse.Namespace) -> int:
    from interfaces.plant_params import load_plant_params
    from ros_ws.graph import progress
    from ros_ws.studies.tube_certificate import tube_certificate_report

    code, text = tube_certificate_report(load_plant_params(rig(args)),
                                         Path(args.json) if args.json else None, progress.show)
    print(text)
    write_results(args, "tube-certificate", "The error's contraction, proven over a box", text)
    return code


def lmpc_design(args: argparse.Namespace) -> int:
    from interfaces.plant_params import load_plant_params
    from ros_ws.studies.lmpc_design import lmpc_design_report

    print("\n".join(lmpc_design_report(load_plant_params(rig(args)))))
    return 0


def swing_up_limit(args: argparse.Namespace) -> int:
    from ros_ws.studies.swing_up_limit import changed_rig
    from ros_ws.studies.swing_up_limit import swing_up_limit as limit

    lines, found = limit(changed_rig(rig(args), args.pendulum_damping, args.voltage))
    print("\n".join(lines))
    return 0 if found else 1


def register(parser: argparse.ArgumentParser) -> None:
    from control_nodes.certificate_limit import DEFAULT_RHO
    from ros_ws.graph.build import CONTROLLERS
    from ros_ws.studies.obstruction import BOXES

    verbs = parser.add_subparsers(dest="action", required=True, metavar="ACTION")

    p = action(verbs, "build", "solve and compile what the controllers need (the "
                         "T-NMPC's LMI, tube and C code, the NMPC swing-up's plan and C code) "
                         "into the cache, with progress; a run does it before its nodes start")
    add_plant(p)
    p.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=None,
                   help=f"only these (default: all of {', '.join(CONTROLLERS)})")
    p.set_defaults(func=build)

    p = action(verbs, "certify", "the T-NMPC's certificate, written as data and "
                         "re-checked from it; exit 1 if it does not hold")
    p.add_argument("--json", default=None, metavar="FILE",
                   help="write what the certificate rests on, for anyone to re-check")
    add_plant(p)
    p.add_argument("--tnmpc-file", default=None, metavar="FILE",
                   help="the T-NMPC's parameter file (default: the shipped tnmpc.yaml)")
    add_results(p)
    p.set_defaults(func=certify)

    p = action(verbs, "obstruction", "the proof that no fixed quadratic metric and no gains "
                         "contract every linearisation of the T-NMPC's in-charge region by "
                         "rho per sample (a dual certificate, re-checked in float64), written "
                         "as data; exit 1 if none holds at rho")
    p.add_argument("--rho", type=float, default=None, metavar="R",
                   help="the rate to exclude (every rate up to it is excluded; default "
                   f"{DEFAULT_RHO[False]:g}, with --arm-angle {DEFAULT_RHO[True]:g})")
    p.add_argument("--box", choices=BOXES, default=BOXES[0],
                   help="full: the region at pendulum mass and inertia x 0.9 and 1.1 each; "
                   "nominal: at the rig file's (default full)")
    p.add_argument("--arm-angle", action="store_true",
                   help="the error keeps theta0 (metric and gains may use the arm's angle, as "
                   "the T-NMPC's do); without it, the error is (theta1, dtheta0, dtheta1)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the certificate there (default "
                   "docs/certificate/obstruction-BOX[-arm-angle].json)")
    p.add_argument("--table", action="store_true",
                   help="also the largest excluded rate on smaller boxes, and the rate a "
                   "metric reaches above it (a few minutes)")
    add_results(p)
    p.set_defaults(func=obstruction)

    p = action(verbs, "push-box", "the box the T-NMPC fills in the 6.2 push on the model, and "
                         "the rates a fixed metric gives over it: excluded for any gains, "
                         "reached with per-point gains, reached with one gain (a few minutes)")
    add_plant(p)
    add_results(p)
    p.set_defaults(func=push_box)

    p = action(verbs, "tube-certificate", "the error's contraction for the nonlinear model over "
                         "a box near upright at mass and inertia x [0.9, 1.1], the delay in the "
                         "error's state, proven by interval enclosures; and the invariant set it "
                         "gives (a few minutes; exit 1 if rho <= 0.99 is not proven)")
    add_plant(p)
    p.add_argument("--json", default=None, metavar="FILE", help="also write the proof's data")
    add_results(p)
    p.set_defaults(func=tube_certificate)

    p = action(verbs, "lmpc-design", "the cascade LMPC's closed-loop eigenvalues at its "
                         "sample time, and why its arm loop has a derivative term")
    add_plant(p)
    p.set_defaults(func=lmpc_design)

    p = action(verbs, "swing-up-limit", "can this rig swing up from rest: the minimum "
                         "times to upright and to the catch set, and how close the bang-bang "
                         "energy pump gets; exit 1 if no swing-up into the catch set was found")
    add_plant(p)
    p.add_argument("--pendulum-damping", type=float, default=None, metavar="NMS",
                   help="instead of the rig file's D_p (N*m*s/rad)")
    p.add_argument("--voltage", type=float, default=None, metavar="V",
                   help="a dc_motor rig's voltage limit instead of the rig file's")
    p.set_defaults(func=swing_up_limit)
