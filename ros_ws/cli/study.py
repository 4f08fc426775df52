"""``furuta study {margins, pareto, push-limit, montecarlo, tube-montecarlo, delays,
swing-up-starts, estimate-error}``: studies over many runs, on the model or in the graph."""
from __future__ import annotations

import argparse
import os

from ros_ws.cli.common import (
    action,
    add_out,
    add_plant,
    add_results,
    default,
    out_dir,
    rig,
    write_results,
)


def margins(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from interfaces.plant_params import load_plant_params
    from ros_ws.studies.margins import margins_summary, run_margins

    step, top = args.step, args.max_force
    if step is not None and not 0.0 < step <= 100.0 or top is not None and not (
            0.0 < top <= 100.0 and (step is None or step <= top)):
        raise ConfigError("need 0 < --step <= --max-force <= 100 N")
    out = out_dir(args, "margins")
    record = run_margins(out, args.max_force, args.step, plant_file=rig(args))
    text = margins_summary(record, out)
    print(text)
    name = load_plant_params(rig(args)).name
    write_results(args, f"margins-{name}", f"Push margins on the model, rig {name}", text)
    return 0


def pareto(args: argparse.Namespace) -> int:
    import sys

    from interfaces.config import ConfigError
    from interfaces.plant_params import load_plant_params
    from ros_ws.studies.pareto import pareto_table, run_pareto

    if not all(s > 0.0 for s in args.pendulum_rate_scales):
        raise ConfigError(f"--pendulum-rate-scales must be positive, got "
                          f"{args.pendulum_rate_scales}")
    plant = load_plant_params(rig(args))
    out = out_dir(args, "pareto")
    record = run_pareto(out, plant, show=lambda s: print(s, file=sys.stderr, flush=True),
                        rate_scales=tuple(args.pendulum_rate_scales))
    text = pareto_table(record) + f"\n\n![the 6.2 push, every design]({out / 'pareto.png'})"
    print(f"{text}\n\nreport: {out / 'pareto.md'}")
    if args.results:            # the figure beside the results file, linked from its section
        from pathlib import Path

        from ros_ws.studies.pareto import plot_pareto

        figure = Path(args.results).parent / f"pareto-{plant.name}.png"
        plot_pareto(record, figure)
        write_results(args, f"pareto-{plant.name}", f"The 6.2 push against arm travel, rig "
                      f"{plant.name}", pareto_table(record) + f"\n\n![every design of each "
                      f"family after the 6.2 push, the rule's picks starred]({figure.name})")
    return 0


def montecarlo(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.montecarlo import monte_carlo

    if args.samples < 1 or not 1 <= args.parallel <= 50 or args.duration < 6.0:
        raise ConfigError("--samples >= 1, --parallel in [1, 50], "
                          "--duration >= 6 s")
    out = out_dir(args, "montecarlo")
    text, _ = monte_carlo(out, args.samples, args.parallel, args.seed, duration_s=args.duration)
    print(f"{text}\n\nreport: {out / 'montecarlo.md'}")
    write_results(args, "montecarlo", "Monte Carlo of the 6.2 push, graph runs", text)
    return 0


def tube_montecarlo(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies import tube_montecarlo as study

    if args.runs < 1 or args.parallel < 1:
        raise ConfigError("--runs >= 1, --parallel >= 1")
    out = out_dir(args, "tube-montecarlo")
    workers = max(1, min(args.parallel, os.cpu_count() or 1))
    results = study.model_monte_carlo(args.runs, args.seed, args.scheduler, workers=workers)
    text = study.write(out, results, args.runs, args.seed)
    print(f"{text}\n\nreport: {out / 'tube_montecarlo.md'}")
    write_results(args, "tube-montecarlo", "The tube's Monte Carlo on the model", text)
    return 1 if results["1.0"]["violations"] else 0


def delays(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.delays import delay_study

    if not 1 <= args.parallel <= 50:
        raise ConfigError("--parallel in [1, 50]")
    out = out_dir(args, "delays")
    text, _ = delay_study(out, parallel=args.parallel, duration_s=args.duration)
    print(f"{text}\n\nreport: {out / 'delays.md'}")
    write_results(args, "delays", "Command delay, the 6.2 test, graph runs", text)
    return 0


def swing_up_starts(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.swing_up_starts import swing_up_starts as study

    if args.runs < 1 or not 1 <= args.parallel <= 50:
        raise ConfigError("--runs >= 1, --parallel in [1, 50]")
    out = out_dir(args, "swing-up-starts")
    text, summary = study(out, args.runs, args.parallel, args.seed)
    print(f"{text}\n\nreport: {out / 'swing_up_starts.md'}")
    write_results(args, "swing-up-starts", "NMPC swing-up from random starts, graph runs",
                  text)
    ok = summary["caught"] == args.runs and summary["median_s"] is not None \
        and summary["median_s"] <= 1.0
    return 0 if ok else 1


def estimate_error(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from interfaces.plant_params import load_plant_params
    from ros_ws.graph.scenario import scenario_names
    from ros_ws.studies.estimate_error import estimate_error as study

    unknown = [s for s in args.scenarios if s not in scenario_names()]
    if unknown or not args.scenarios:
        raise ConfigError(f"--scenarios: unknown scenario '{unknown[0] if unknown else ''}' "
                          f"(known: {', '.join(scenario_names())})")
    out = out_dir(args, "estimate-error")
    text, _ = study(out, rig(args), tuple(args.scenarios))
    print(f"{text}\n\nreport: {out / 'estimate_error.md'}")
    name = load_plant_params(rig(args)).name
    write_results(args, f"estimate-error-{name}", f"The estimate's error, rig {name}", text)
    return 0


def push_limit(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from interfaces.config import ConfigError
    from interfaces.plant_params import load_plant_params
    from ros_ws.studies.push_limit import main_text

    margins = Path(args.margins) if args.margins else None
    if margins is not None and not margins.is_file():
        raise ConfigError(f"--margins {margins}: no such file (furuta study margins writes "
                          "margins.json into its --out)")
    plant = load_plant_params(rig(args))
    record, stabilisers, text = main_text(plant, margins)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "push_limit.json").write_text(json.dumps(record, indent=1))
        print(f"report: {out / 'push_limit.json'}")
    if args.results:
        if stabilisers:         # the figure beside the results file, linked from its section
            from ros_ws.studies.push_limit import plot_push_limit

            figure = Path(args.results).parent / f"push-limit-{plant.name}.png"
            plot_push_limit(record, stabilisers, figure)
            text += (f"\n\n![each stabiliser's margins against the push limit]"
                     f"({figure.name})")
        write_results(args, f"push-limit-{plant.name}", f"The largest push a plan exists "
                      f"for, rig {plant.name}", text)
    return 0


def register(parser: argparse.ArgumentParser) -> None:
    from ros_ws.studies import delays as delay_module
    from ros_ws.studies import estimate_error as error_module
    from ros_ws.studies import montecarlo as mc_module
    from ros_ws.studies import pareto as pareto_module
    from ros_ws.studies import swing_up_starts as starts_module
    from ros_ws.studies import tube_montecarlo as tube_module

    verbs = parser.add_subparsers(dest="action", required=True, metavar="STUDY")

    p = action(verbs, "margins", "push margins of every stabiliser on the model "
                         "(margins.json, figures, mismatch and delay tables)")
    add_out(p, "bags/margins-<UTC>")
    p.add_argument("--max-force", type=float, default=None, metavar="N",
                   help="largest push (default 30 force steps)")
    p.add_argument("--step", type=float, default=None, metavar="N",
                   help="force step (default: the rig's m1 g / 10 to one digit: 0.1 N on the "
                   "paper's rig)")
    add_plant(p)
    add_results(p)
    p.set_defaults(func=margins)

    p = action(verbs, "pareto", "the 6.2 push on the model for a grid of designs of the T-NMPC, "
               "the LMPC and the LQR: pendulum deviation against arm travel and input energy, "
               "and the design each family's rule picks (pareto.json, .md, .png)")
    add_out(p, "bags/pareto-<UTC>")
    add_plant(p)
    p.add_argument("--pendulum-rate-scales", type=float, nargs="+", metavar="S",
                   default=list(pareto_module.PENDULUM_RATE_SCALES),
                   help="scales of the pendulum rate's weight in the T-NMPC's and the LQR's "
                        "grid (default: the file's alone, the grid the weights were picked "
                        "from)")
    add_results(p)
    p.set_defaults(func=pareto)

    p = action(verbs, "push-limit", "the largest push a plan exists for with the push known "
               "in advance (IPOPT on the model): an upper bound of every stabiliser's margin "
               "within constraints")
    p.add_argument("--out", default=None, metavar="DIR", help="write push_limit.json there")
    p.add_argument("--margins", default=None, metavar="FILE",
                   help="a margins.json (furuta study margins): each margin against the limit")
    add_plant(p)
    add_results(p)
    p.set_defaults(func=push_limit)

    f = mc_module.monte_carlo
    p = action(verbs, "montecarlo", "seeded random pushes, T-NMPC vs LMPC, many graphs "
                         "at once on separate domain ids")
    add_out(p, "bags/montecarlo-<UTC>")
    p.add_argument("--samples", type=int, default=default(f, "samples"),
                   help=f"pushes, each run by both stabilisers (default {default(f, 'samples')})")
    p.add_argument("--parallel", type=int, default=default(f, "parallel"),
                   help=f"graphs at once (default {default(f, 'parallel')})")
    p.add_argument("--seed", type=int, default=default(f, "seed"),
                   help=f"seed of the pushes (default {default(f, 'seed')})")
    p.add_argument("--duration", type=float, default=default(f, "duration_s"), metavar="S",
                   help=f"simulated seconds per run (default {default(f, 'duration_s'):g})")
    add_results(p)
    p.set_defaults(func=montecarlo)

    f = tube_module.model_monte_carlo
    p = action(verbs, "tube-montecarlo", "the tube's Monte Carlo on the model (no graph) "
                         "on Dask; exit 1 on a violation")
    add_out(p, "bags/tube-montecarlo-<UTC>")
    p.add_argument("--runs", type=int, default=tube_module.RUNS,
                   help=f"runs per disturbance level (default {tube_module.RUNS})")
    p.add_argument("--seed", type=int, default=default(f, "seed"),
                   help=f"seed (default {default(f, 'seed')})")
    p.add_argument("--parallel", type=int, default=default(f, "workers"),
                   help=f"local Dask workers (default {default(f, 'workers')})")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler (default: a local cluster of --parallel workers)")
    add_results(p)
    p.set_defaults(func=tube_montecarlo)

    f = delay_module.delay_study
    p = action(verbs, "delays", "the 6.2 test with a command delay of 2 ± 1 ms and "
                         "10 ms, T-NMPC and LMPC, graph runs")
    add_out(p, "bags/delays-<UTC>")
    p.add_argument("--parallel", type=int, default=default(f, "parallel"),
                   help=f"graphs at once (default {default(f, 'parallel')})")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated seconds per run (default: the 6.2 scenario's); a shorter "
                        "run is pushed at half its length")
    add_results(p)
    p.set_defaults(func=delays)

    p = action(verbs, "estimate-error", "the estimator's error against the truth in graph "
                         "runs on a rig, and the error box for its rig file")
    add_out(p, "bags/estimate-error-<UTC>")
    p.add_argument("--scenarios", nargs="+", default=list(error_module.SCENARIOS),
                   metavar="NAME", help="the runs (default: "
                   f"{' '.join(error_module.SCENARIOS)})")
    add_plant(p)
    add_results(p)
    p.set_defaults(func=estimate_error)

    f = starts_module.swing_up_starts
    p = action(verbs, "swing-up-starts", "the NMPC swing-up from seeded random starts "
                         "near hanging, graph runs; exit 1 unless every run is caught and the "
                         "median is at most 1 s")
    add_out(p, "bags/swing-up-starts-<UTC>")
    p.add_argument("--runs", type=int, default=default(f, "runs"),
                   help=f"starts (default {default(f, 'runs')})")
    p.add_argument("--parallel", type=int, default=default(f, "parallel"),
                   help=f"graphs at once (default {default(f, 'parallel')})")
    p.add_argument("--seed", type=int, default=default(f, "seed"),
                   help=f"seed of the starts (default {default(f, 'seed')})")
    add_results(p)
    p.set_defaults(func=swing_up_starts)
