"""The robustness studies on the model: the tube Monte Carlo on a Dask LocalCluster (the path a
user with a cluster takes), and the push margins."""
from __future__ import annotations

import numpy as np
import pytest

from control_nodes.lqr import Lqr
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from ros_ws.studies.push_margins import margin_curve, push_at_fraction
from ros_ws.studies.tube_montecarlo import tube_monte_carlo


def test_the_dask_monte_carlo_matches_the_serial_runs(plant_params):
    """Two workers on a LocalCluster, runs in chunks: every run is a function of its seed and
    index, so the distributed totals equal the serial ones, and inside W nothing is violated."""
    from ros_ws.studies.tube_montecarlo import model_monte_carlo

    results = model_monte_carlo(8, seed=11, w_scales=(1.0, 2.0), chunk=3, workers=2)
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    for scale in (1.0, 2.0):
        serial = tube_monte_carlo(c, plant_params, 8, 11, w_scale=scale)
        assert results[str(scale)] == vars(serial)
    assert results["1.0"]["runs"] == 8 and results["1.0"]["violations"] == 0


def test_margins_curve_and_the_push_rule(plant_params):
    cfg = load_tnmpc_config(plant_params)
    d = cfg.nmpc
    lqr = Lqr(plant_params, d.sample_time_s, np.diag(d.state_weights), d.input_weight,
              cfg.torque_limit_nm)
    from ros_ws.studies.push_margins import Stabiliser

    stab = Stabiliser("lqr", lqr.reset, lqr.torque, lqr.ts)
    m = margin_curve(stab, plant_params, max_force_n=0.4, step_n=0.2,
                     noise_half=cfg.estimate_half, release_rad=0.7,
                     arm_rate_limit=float(cfg.state_limits[2]), tracking=False)
    assert [p["force_n"] for p in m["curve"]] == [0.2, 0.4]
    assert all(p["survived"] for p in m["curve"]) and m["largest_push_survived_n"] == 0.4
    assert len(m["curve"][0]["runs"]) == 2                 # both directions
    margins = {"tnmpc": {"largest_push_survived_n": 1.2}, "lmpc": {"largest_push_survived_n": 1.3}}
    assert push_at_fraction(margins, 0.5) == 0.6


def test_bad_study_arguments_get_one_clear_line():
    import subprocess
    import sys

    for args, expected in ((["study", "margins", "--step", "0"], "need 0 < --step"),
                           (["study", "tube-montecarlo", "--runs", "0"], "--runs >= 1"),
                           (["study", "tube-montecarlo", "--runs", "2", "--scheduler",
                             "tcp://127.0.0.1:1"], "no Dask scheduler answers at")):
        done = subprocess.run([sys.executable, "-m", "ros_ws.cli", *args], capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 1 and expected in done.stderr, done.stderr
        assert "Traceback" not in done.stderr


@pytest.mark.parametrize("delay_s", [0.002, 0.010, 0.017])
def test_the_delay_compensation_predicts_the_state_the_command_will_meet(plant_params, delay_s):
    """A fine integration of the nominal model with each command u_j acting on
    [t_j + d, t_{j+1} + d): the state predicted from z(t_k) and the commands in flight is the
    state the model reaches at t_k + d."""
    from control_nodes.delay import DelayCompensation
    from interfaces.plant_model import rk4_step

    ts, h = plant_params.control_period_s, 1e-4
    per_period = int(round(ts / h))
    lag = int(round(delay_s / h))
    commands = np.random.default_rng(5).uniform(-2.0, 2.0, 40)
    z = np.array([0.0, 0.2, 0.5, -0.3])
    fine = [z]
    for step in range(40 * per_period):
        j = (step - lag) // per_period          # the command acting on this fine step
        z = rk4_step(z, float(commands[j]) if j >= 0 else 0.0, h, plant_params)
        fine.append(z)
    comp = DelayCompensation(plant_params, ts, delay_s)
    worst = 0.0
    for k in range(30):
        predicted = comp.predict(fine[k * per_period])
        actual = fine[k * per_period + lag]
        worst = max(worst, float(np.abs(predicted - actual).max()))
        comp.record(float(commands[k]))
    assert worst < 1e-6, worst


def test_at_10_ms_of_delay_the_compensation_lowers_the_lmpc_s_deviation(plant_params):
    """The 6.2 push at rest with 10 ms of command delay, on the model: the cascade LMPC with the
    delay compensated deviates less than without (the T-NMPC, whose tube takes the delay as
    disturbance, gains nothing there: docs/margins/delay_compensation.md says so)."""
    from control_nodes.lmpc import LinearMpc, load_lmpc_design
    from control_nodes.reference import Upright
    from control_nodes.supervisor import SupervisorSettings
    from control_nodes.tnmpc import CertifiedRegion
    from ros_ws.studies.push_margins import Stabiliser, delay_compensation_sweep

    config = load_tnmpc_config(plant_params)
    lmpc, reference = LinearMpc(plant_params, load_lmpc_design(plant_params)), Upright()
    stab = Stabiliser("lmpc", lambda t, z: lmpc.reset(),
                      lambda t, z: lmpc.torque(t, z, reference), lmpc.design.sample_time_s)
    release_rate = CertifiedRegion.of(config).release_rate(SupervisorSettings().release_rate_rad_s)
    (row,) = delay_compensation_sweep(stab, plant_params, plant_params.push_force_n,
                                      float(config.state_limits[2]),
                                      SupervisorSettings().release_angle_rad, release_rate,
                                      delays_s=(0.010,))
    without, with_ = row["without"], row["with"]
    print(f"\nLMPC, 10 ms delay: max |e_theta1| {without['max_abs_e_theta1_rad']:.3f} rad "
          f"without, {with_['max_abs_e_theta1_rad']:.3f} rad with the compensation")
    assert without["kept_the_bar"] and with_["kept_the_bar"]
    assert with_["max_abs_e_theta1_rad"] < without["max_abs_e_theta1_rad"]


def test_ctrl_c_during_a_studys_controller_solves_stops_it(tmp_path):
    """CasADi hands a SIGINT that arrives during one of its calls back as a RuntimeError; a
    solve that fails is a RuntimeError too, and a study must not read the user's Ctrl-C as
    one (it would run on for minutes). 3 s into the margins' closed-loop solves: gone."""
    from support.interrupt import FURUTA, interrupt_after

    got = interrupt_after([*FURUTA, "study", "margins", "--out", str(tmp_path / "m")],
                          "margins on the rig", then_s=3.0, wait_s=20.0)
    assert got.returncode == 130, (got.returncode, got.stop_s, got.stderr[-2000:])
    assert "interrupted" in got.stderr and "Traceback" not in got.stderr, got.stderr
    assert not (tmp_path / "m" / "margins.json").exists()


def test_casadis_form_of_a_ctrl_c_is_recognised():
    """The oracle is CasADi itself: a SIGINT during a real QP call, as CasADi reports it."""
    import os
    import signal
    import threading

    import casadi as ca

    from control_nodes.interrupt import is_interrupt, raise_if_interrupt

    x = ca.SX.sym("x", 60)             # a QP long enough that a SIGINT lands inside the call
    qp = ca.qpsol("qp", "qrqp", {"x": x, "f": ca.sumsqr(x - 1), "g": ca.cumsum(x)},
                  {"print_iter": False, "print_header": False})
    failed = RuntimeError("qp: infeasible")
    assert not is_interrupt(failed)
    raise_if_interrupt(failed)                      # an ordinary failure passes through
    caught = None
    for _ in range(50):                             # a SIGINT between two calls: try again
        timer = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            while True:
                qp(lbg=0, ubg=1)
        except RuntimeError as exc:
            caught = exc
            break
        except KeyboardInterrupt:
            continue
        finally:
            timer.join()
    assert caught is not None and is_interrupt(caught), caught
    with pytest.raises(KeyboardInterrupt):
        raise_if_interrupt(caught)


def test_a_ctrl_c_during_an_ipopt_solve_stops_it_and_is_raised():
    """The oracle is CasADi: IPOPT, sent a SIGINT mid-solve, returns (a stopped solve, no
    exception); inside ``interruptible_solve`` the same SIGINT ends the solve at once and comes
    out as the KeyboardInterrupt it is."""
    import os
    import signal
    import threading
    import time

    import casadi as ca

    from control_nodes.interrupt import interruptible_solve

    x = ca.SX.sym("x", 3000)          # a chained Rosenbrock: thousands of iterations, 15 s here
    f = ca.sumsqr(10 * (x[1:] - x[:-1] ** 2)) + ca.sumsqr(1 - x[:-1])
    solver = ca.nlpsol("slow", "ipopt", {"x": x, "f": f},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                        "ipopt.max_iter": 100000, "ipopt.tol": 1e-30})
    start_point = np.where(np.arange(3000) % 2, 1.0, -1.2)

    def solve(inside: bool) -> tuple[str, float]:
        timer = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        start = time.monotonic()
        try:
            if inside:
                with interruptible_solve():
                    solver(x0=start_point)
            else:
                solver(x0=start_point)
            return "returned", time.monotonic() - start
        except KeyboardInterrupt:
            return "interrupted", time.monotonic() - start
        finally:
            timer.join()

    plain, plain_s = solve(inside=False)
    assert plain == "returned" and not solver.stats()["success"], solver.stats()["return_status"]
    assert plain_s < 5.0, plain_s                 # it was stopped, not run to its end
    inside, inside_s = solve(inside=True)
    assert inside == "interrupted" and inside_s < 2.0, (inside, inside_s)


def test_a_ctrl_c_during_an_opti_solve_is_raised_not_read_as_a_failed_solve():
    """Opti reports the KeyboardInterrupt raised inside IPOPT as a RuntimeError of its own
    ("NonIpopt_Exception_Thrown"), which a caller reads as "no solution": inside
    ``interruptible_solve`` it comes out as the KeyboardInterrupt it is."""
    import os
    import signal
    import threading

    import casadi as ca

    from control_nodes.interrupt import interruptible_solve

    opti = ca.Opti()
    x = opti.variable(3000)
    opti.minimize(ca.sumsqr(10 * (x[1:] - x[:-1] ** 2)) + ca.sumsqr(1 - x[:-1]))
    opti.set_initial(x, np.where(np.arange(3000) % 2, 1.0, -1.2))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes",
                                                 "max_iter": 100000, "tol": 1e-30})
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            with interruptible_solve():
                opti.solve_limited()
    finally:
        timer.join()


def test_where_sigint_is_ignored_an_interruptible_solve_ignores_it_too():
    """A background job of a script starts with SIGINT ignored: a SIGINT then must not stop
    a solve (it would read as a failed one), nor reach Python."""
    import os
    import signal
    import threading

    import casadi as ca

    from control_nodes.interrupt import interruptible_solve

    opti = ca.Opti()
    x = opti.variable(400)
    opti.minimize(ca.sumsqr(10 * (x[1:] - x[:-1] ** 2)) + ca.sumsqr(1 - x[:-1]))
    opti.set_initial(x, np.where(np.arange(400) % 2, 1.0, -1.2))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    timer = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        with interruptible_solve():
            opti.solve_limited()
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    assert opti.stats()["success"], opti.stats()["return_status"]


def _build_expressions_until(x, u, sent: dict, wait_s: float) -> None:
    """CasADi expression building until a SIGINT has been out for ``wait_s``."""
    import time

    import casadi as ca

    while not (sent.get("at") and time.monotonic() - sent["at"] > wait_s):
        e = x
        for _ in range(20):
            e = ca.sin(e) + e * u + x
        ca.jacobian(e, x)


def test_a_ctrl_c_while_casadi_builds_expressions_acts_once_the_build_is_done():
    """CasADi's symbolic calls lose a SIGINT that lands inside them (measured: most of 40,
    the oracle being a plain loop of them); inside ``deferred_interrupt`` none is lost, and
    the KeyboardInterrupt comes when the block ends."""
    import os
    import signal
    import threading
    import time

    import casadi as ca

    from control_nodes.interrupt import deferred_interrupt, is_interrupt

    x, u = ca.MX.sym("x", 8), ca.MX.sym("u")

    def one(deferred: bool, delay_s: float) -> bool:
        sent: dict = {}

        def fire() -> None:
            sent["at"] = time.monotonic()
            os.kill(os.getpid(), signal.SIGINT)

        timer = threading.Timer(delay_s, fire)
        timer.start()
        try:
            if deferred:
                with deferred_interrupt():
                    _build_expressions_until(x, u, sent, 0.05)
            else:
                _build_expressions_until(x, u, sent, 0.3)
        except KeyboardInterrupt:
            return True
        except RuntimeError as exc:           # CasADi's form of it
            return is_interrupt(exc)
        else:
            return False
        finally:
            timer.join()

    delays = [0.02 + 0.001 * k for k in range(20)]
    lost_plain = sum(not one(False, d) for d in delays)
    lost_deferred = sum(not one(True, d) for d in delays)
    print(f"\nSIGINTs lost while CasADi builds expressions: {lost_plain} of 20 plain, "
          f"{lost_deferred} of 20 inside deferred_interrupt")
    assert lost_plain > 0              # the oracle: CasADi does lose them
    assert lost_deferred == 0


def test_a_sigint_in_a_block_of_safe_points_acts_at_the_next_check_and_only_there():
    """``interrupt_at_safe_points``: the SIGINT does not land where it arrives (inside an rclpy
    call it would surface as pybind11's RuntimeError), the next check raises it as a
    KeyboardInterrupt; one no check raised goes to the previous handler at the block's end."""
    import os
    import signal

    from control_nodes.interrupt import interrupt_at_safe_points

    got = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupt_at_safe_points() as check:
                check()                                  # nothing noted: nothing raised
                os.kill(os.getpid(), signal.SIGINT)
                landed = True                            # it did not raise where it arrived
                check()
        assert landed and got == []                      # raised by the check, not handed on
        with interrupt_at_safe_points():
            os.kill(os.getpid(), signal.SIGINT)
        assert got == [signal.SIGINT]                    # no check: handed on at the end
    finally:
        signal.signal(signal.SIGINT, previous)
