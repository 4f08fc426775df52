"""Per-step cost of the controllers over closed-loop runs; exits 1 when a target is missed.

Runs on the model (no graph): from θ1 = 0.3 rad, then a push at 1.5 s, 3 s at Ts = 10 ms.
For the T-NMPC it times the feedback phase (estimate in, torque out) and the whole step
(feedback + preparation); the nominal RTI alone; the LMPC and the fuzzy swing-up; and, in the
same run on the same states, the same OCP solved fully by IPOPT, warm-started from its previous
solution, over the very states the T-NMPC's nominal model visited (a second pass, so neither
solver runs with the other's data in the caches).
Targets (N = 20): nominal RTI median ≤ 0.5 ms and p99 ≤ 1.5 ms; whole T-NMPC step
median ≤ 1 ms and p99 ≤ 3 ms, and its median within 1.5× the nominal RTI step's (the nominal
RTI has neither the tube nor the terminal set's rows; the median of the ratios of runs side by
side, ``paired_runs``, the step times pooled over them); T-NMPC whole step ≥ 15× faster than
IPOPT (medians); the NMPC
swing-up's whole step (re-phasing included) p99 ≤ 3 ms. The paced row (the T-NMPC asleep for
the rest of each period, as in the graph) is a comparison, not a target.
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import replace

import numpy as np

from control_nodes.codegen import compile_functions
from control_nodes.interrupt import interruptible_solve
from control_nodes.lmpc import LinearMpc, load_lmpc_design
from control_nodes.rti import NominalRti, build_rti_functions
from control_nodes.swing_up import load_swing_up
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from interfaces.plant_params import load_plant_params, rig_file_or_exit
from ros_ws.bench.verdict import verdict
from ros_ws.studies.closed_loop import TipPush, simulate_closed_loop

DURATION_S = 3.0
Z0 = [0.0, 0.3, 0.0, 0.0]
PUSH = [TipPush(1.5, 0.1, 0.5)]
PAIRS = 5                 # nominal RTI and T-NMPC runs side by side, for their ratio


def stats_us(samples_s) -> dict:
    a = np.asarray(samples_s) * 1e6
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


class Ipopt:
    """The nominal OCP solved fully by IPOPT (warm-started), same cost and bounds as the RTI."""

    def __init__(self, rti: NominalRti, plant, design, torque_limit, rate_limit) -> None:
        import casadi as ca

        from control_nodes.rti import terminal_weight
        from interfaces.plant_model import casadi_rk4

        n, horizon = 4, design.horizon
        step = casadi_rk4(plant, design.sample_time_s, design.substeps)
        x = ca.SX.sym("x", n, horizon + 1)
        u = ca.SX.sym("u", horizon)
        z0 = ca.SX.sym("z0", n)
        q = ca.diag(ca.DM(design.state_weights))
        p = ca.DM(terminal_weight(plant, design))
        cost, g = 0, [x[:, 0] - z0]
        for i in range(horizon):
            cost += ca.dot(x[:, i], q @ x[:, i]) + design.input_weight * u[i] ** 2
            g.append(step(x[:, i], u[i]) - x[:, i + 1])
        cost += ca.dot(x[:, horizon], p @ x[:, horizon])
        w = ca.vertcat(ca.reshape(x, -1, 1), u)
        self.solver = ca.nlpsol("ipopt_ocp", "ipopt", {"x": w, "p": z0, "f": 0.5 * cost,
                                                       "g": ca.vertcat(*g)},
                                {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                                "warm_start_init_point": "yes"}})
        nx = n * (horizon + 1)
        lbw = np.full(nx + horizon, -np.inf)
        ubw = np.full(nx + horizon, np.inf)
        lbw[2:nx:n], ubw[2:nx:n] = -rate_limit, rate_limit
        lbw[nx:], ubw[nx:] = -torque_limit, torque_limit
        self.bounds = dict(lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
        self.w0 = np.zeros(nx + horizon)
        self.lam = None
        self.n, self.horizon = n, horizon

    @interruptible_solve()      # IPOPT takes a Ctrl-C as "stop this solve" and returns
    def solve(self, z: np.ndarray) -> float:
        args = dict(x0=self.w0, p=z, **self.bounds)
        if self.lam is not None:
            args.update(lam_x0=self.lam[0], lam_g0=self.lam[1])
        start = time.perf_counter()
        sol = self.solver(**args)
        elapsed = time.perf_counter() - start
        w = np.asarray(sol["x"]).ravel()
        self.lam = (sol["lam_x"], sol["lam_g"])
        nx = self.n * (self.horizon + 1)
        xs = w[:nx].reshape(-1, self.n)
        us = w[nx:]
        self.w0 = np.concatenate([np.vstack([xs[1:], xs[-1:]]).ravel(),
                                  np.concatenate([us[1:], us[-1:]])])
        return elapsed


def bench_tnmpc(plant, horizon: int, with_ipopt: bool, qp_solver: str = "daqp") -> dict:
    cfg = load_tnmpc_config(plant)
    cfg = replace(cfg, nmpc=replace(cfg.nmpc, horizon=horizon, qp_solver=qp_solver))
    ctrl = TubeNmpc(plant, cfg)
    ipopt = Ipopt(ctrl.rti, plant, cfg.nmpc, cfg.torque_limit_nm,
                  cfg.state_limits[2]) if with_ipopt else None
    feedback, whole, nominal_states = [], [], []
    ctrl.reset(0.0, np.array(Z0))

    def controller(t, z):
        nominal_states.append(ctrl.z_nominal.copy())
        start = time.perf_counter()
        out = ctrl.feedback(t, z)
        mid = time.perf_counter()
        ctrl.prepare(t + ctrl.ts)
        end = time.perf_counter()
        feedback.append(mid - start)
        whole.append(end - start)
        return out.u

    traj = simulate_closed_loop(controller, plant, Z0, DURATION_S, ctrl.ts, pushes=PUSH)
    result = {"feedback": stats_us(feedback[5:]), "whole": stats_us(whole[5:]),
              "samples_s": {"feedback": feedback[5:], "whole": whole[5:]},
              "codegen": ctrl.codegen, "final_abs_theta1": float(abs(traj.z[-1, 1]))}
    if ipopt is not None:
        result["ipopt"] = stats_us([ipopt.solve(z) for z in nominal_states][5:])
    return result


def bench_nominal_rti(plant, horizon: int, qp_solver: str = "daqp") -> dict:
    cfg = load_tnmpc_config(plant)
    design = replace(cfg.nmpc, horizon=horizon, qp_solver=qp_solver)
    functions, how = compile_functions(list(build_rti_functions(plant, design).values()),
                                       f"rti_N{horizon}")
    rti = NominalRti(design, functions)
    zref, uref = np.zeros((horizon + 1, 4)), np.zeros(horizon)
    u_upper = np.full(horizon, cfg.torque_limit_nm)
    z_upper = np.tile(cfg.state_limits[list(design.constrained_states)], horizon)  # stage-major
    rti.initialize(np.array(Z0), np.zeros(horizon))
    rti.prepare(zref, uref)
    times = []

    def controller(t, z):
        start = time.perf_counter()
        u = rti.feedback(z, u_upper, z_upper)
        rti.update()
        rti.prepare(zref, uref)
        times.append(time.perf_counter() - start)
        return u

    simulate_closed_loop(controller, plant, Z0, DURATION_S, design.sample_time_s, pushes=PUSH)
    return {"step": stats_us(times[5:]), "samples_s": times[5:], "codegen": how}


def paired_runs(plant, horizon: int, pairs: int) -> tuple[dict, dict, list[float]]:
    """The nominal RTI and the T-NMPC run in turn, ``pairs`` times (the first T-NMPC run with
    IPOPT on its states): (nominal's stats, the T-NMPC's, and each pair's ratio of medians).
    The machine's speed drifts over seconds (a run's median moves by 2x here), so the ratio
    is taken between runs side by side, and its spread over the pairs is reported."""
    nominal, tnmpc, ratios = [], [], []
    for k in range(pairs):
        nominal.append(bench_nominal_rti(plant, horizon))
        tnmpc.append(bench_tnmpc(plant, horizon, with_ipopt=k == 0))
        ratios.append(tnmpc[-1]["whole"]["median"] / nominal[-1]["step"]["median"])
    pooled_tnmpc = {part: stats_us([x for run in tnmpc for x in run["samples_s"][part]])
                    for part in ("feedback", "whole")}
    pooled_tnmpc["ipopt"] = tnmpc[0]["ipopt"]
    return ({"step": stats_us([x for run in nominal for x in run["samples_s"]])},
            pooled_tnmpc, ratios)


def bench_simple(plant) -> dict:
    lmpc = LinearMpc(plant, load_lmpc_design(plant))
    fuzzy, _ = load_swing_up(plant)
    out = {}
    for name, fn in (("lmpc", lambda t, z: lmpc.torque(t, z)),
                     ("fuzzy", lambda t, z: fuzzy.torque(z))):
        times = []

        def timed(t, z, fn=fn, times=times):
            start = time.perf_counter()
            u = fn(t, z)
            times.append(time.perf_counter() - start)
            return u

        simulate_closed_loop(timed, plant, Z0 if name == "lmpc" else [0, np.pi, 0, 0],
                             DURATION_S, 0.01)
        out[name] = stats_us(times)
    return out


def bench_tnmpc_paced(plant, steps: int = 300) -> dict:
    """The T-NMPC's whole step with the rest of each period spent asleep, as in the graph
    (caches and the core go cold between steps), on the same closed loop from θ1 = 0.3."""
    from interfaces.plant_model import rk4_step

    c = TubeNmpc(plant, load_tnmpc_config(plant))
    z, t, times = np.array(Z0, dtype=float), 0.0, []
    c.reset(0.0, z)
    for _ in range(steps):
        start = time.perf_counter()
        out = c.feedback(t, z)
        c.prepare(t + c.ts)
        took = time.perf_counter() - start
        times.append(took)
        z = rk4_step(z, out.u, c.ts, plant)
        t += c.ts
        time.sleep(max(0.0, c.ts - took))
    return stats_us(times)


def bench_nmpc_swing_up(plant) -> dict:
    """The NMPC swing-up from rest to the catch zone and on for 1 s: feedback and whole step."""
    from control_nodes.nmpc_swing_up import NmpcSwingUp, load_nmpc_swing_up_config
    from interfaces.paths import SWING_UP_FILE

    law = NmpcSwingUp(plant, load_nmpc_swing_up_config(plant, SWING_UP_FILE))
    feedback, whole = [], []

    def controller(t, z):
        start = time.perf_counter()
        u = law.feedback(z)
        done = time.perf_counter()
        law.prepare()
        feedback.append(done - start)
        whole.append(time.perf_counter() - start)
        return u

    simulate_closed_loop(controller, plant, [0, np.pi, 0, 0], 1.5, 0.01)
    return {"feedback": stats_us(feedback), "whole": stats_us(whole)}


def row(name: str, s: dict) -> str:
    return f"| {name:<38} | {s['median']:9.1f} | {s['p99']:9.1f} | {s['max']:9.1f} |"


HORIZONS = (20, 40)


def add_arguments(parser) -> None:
    parser.add_argument("--horizons", type=int, nargs="+", default=list(HORIZONS),
                        metavar="N", help=f"NMPC horizons (default {' '.join(map(str, HORIZONS))})")


def bench(args) -> int:
    """args: horizons, plant (a rig name or file)."""
    warnings.simplefilter("ignore")
    plant = load_plant_params(rig_file_or_exit(args.plant))
    print("Controller step times on this machine, µs (closed loop on the model, Ts = 10 ms)\n")
    print("| step                                   |    median |       p99 |       max |")
    print("|----------------------------------------|-----------|-----------|-----------|")
    failures = []
    for horizon in args.horizons:
        print(f"| **N = {horizon}**" + " " * 31 + "|           |           |           |",
              flush=True)
        nominal, tn, over_rti_runs = paired_runs(plant, horizon, PAIRS)
        nominal_qrqp = bench_nominal_rti(plant, horizon, "qrqp")
        print(row("nominal RTI step (daqp)", nominal["step"]))
        print(row("nominal RTI step (qrqp)", nominal_qrqp["step"]))
        print(row("T-NMPC feedback phase", tn["feedback"]))
        print(row("T-NMPC whole step (tube, prep)", tn["whole"]))
        if horizon == 20:
            print(row("T-NMPC whole step, paced at Ts", bench_tnmpc_paced(plant)))
        print(row("IPOPT full solve, warm-started", tn["ipopt"]))
        ratio = tn["ipopt"]["median"] / tn["whole"]["median"]
        print(f"| T-NMPC vs IPOPT (medians)              | {ratio:8.1f}x |           |           |")
        over_rti = float(np.median(over_rti_runs))
        print(f"| T-NMPC whole vs nominal RTI (medians)  | {over_rti:8.2f}x | "
              f"{min(over_rti_runs):4.2f}–{max(over_rti_runs):4.2f}x over {PAIRS} paired runs |")
        if horizon == 20:
            checks = [("nominal RTI median <= 500 us", nominal["step"]["median"] <= 500),
                      ("nominal RTI p99 <= 1500 us", nominal["step"]["p99"] <= 1500),
                      ("T-NMPC whole median <= 1000 us", tn["whole"]["median"] <= 1000),
                      ("T-NMPC whole p99 <= 3000 us", tn["whole"]["p99"] <= 3000),
                      ("T-NMPC whole median <= 1.5x the nominal RTI's (median over pairs)",
                       over_rti <= 1.5),
                      ("T-NMPC >= 15x faster than IPOPT", ratio >= 15.0),
                      ("daqp no slower than qrqp", nominal["step"]["median"]
                       <= nominal_qrqp["step"]["median"])]
            failures += [name for name, ok in checks if not ok]
    simple = bench_simple(plant)
    print(row("LMPC step", simple["lmpc"]))
    print(row("fuzzy swing-up step", simple["fuzzy"]))
    try:
        swing = bench_nmpc_swing_up(plant)
    except RuntimeError as exc:        # a rig with no minimum-time swing-up has no NMPC one
        print(f"| NMPC swing-up: not on this rig ({exc})")
    else:
        print(row("NMPC swing-up feedback phase", swing["feedback"]))
        print(row("NMPC swing-up whole step", swing["whole"]))
        failures += [name for name, ok in (
            ("NMPC swing-up whole p99 <= 3000 us", swing["whole"]["p99"] <= 3000),) if not ok]
    print()
    return verdict(failures)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    parser.add_argument("--plant", default="paper", metavar="NAME_OR_PATH")
    return bench(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
