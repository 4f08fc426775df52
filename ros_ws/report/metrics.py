"""The metrics of one run, one function per claim of the paper's section 6: the swing-up (6.1),
the disturbance response (6.2), tracking (6.3), the constraints, the supervisor's modes, and
timing. Each takes the run's data, its scenario and its limits and returns a dict."""
from __future__ import annotations

import math

import numpy as np

from interfaces.units import wrap_angle
from ros_ws.report.extract import RunData
from ros_ws.report.limits import RunLimits

TRACKING_SETTLE_S = 0.5   # tracking bounds are taken after the start-up transient
STABILISING = ("stabilize", "fallback")     # modes in which a stabiliser is in charge


def _percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else None


def capture_time(run: RunData) -> float | None:
    """When the supervisor first handed over to the stabiliser."""
    stabilize = [e for e in run.events if e[1] == "stabilize"]
    return stabilize[0][0] if stabilize else None


def modes_at_samples(run: RunData) -> np.ndarray:
    """The supervisor's mode in force at each truth sample."""
    modes = np.empty(len(run.t), dtype=object)
    mode, k = "swing_up", 0
    for i, t in enumerate(run.t):
        while k < len(run.events) and run.events[k][0] <= t:
            mode = run.events[k][1]
            k += 1
        modes[i] = mode
    return modes


def swing_up_metrics(run: RunData, scenario: dict, limits: RunLimits,
                     bound: bool = True) -> dict:
    """6.1: time to the first hand-over from a hanging start, the swing reversals (sign
    changes of θ̇1), the peak arm rate and the work the motor did (∫|τ0 θ̇0| dt) before it;
    the minimum time from this start into the catch set (bound 2,
    ros_ws.studies.swing_up; None where not computed) and the swing-up's step times
    (its diagnostics windows, in charge or following)."""
    hanging = abs(abs(wrap_angle(float(scenario["initial_state"][1]))) - math.pi) < 0.5
    captured = capture_time(run)
    out = {"swing_up_time_s": captured if hanging else None, "swings": None,
           "swing_up_controller": limits.swing_up_controller, "swing_up_bound_s": None,
           "swing_up_peak_arm_rate_rad_s": None, "swing_up_work_j": None}
    if hanging and captured is not None:
        before = run.t <= captured
        rate = run.z[before, 3]
        rate = rate[np.abs(rate) > 1e-3]
        out["swings"] = int(np.count_nonzero(np.diff(np.sign(rate)) != 0))
        out["swing_up_peak_arm_rate_rad_s"] = float(np.abs(run.z[before, 2]).max())
        power = np.abs(run.applied[1:] * run.z[1:, 2])[before[1:]]
        out["swing_up_work_j"] = float(power.sum() * limits.plant.control_period_s)
    if hanging and bound:
        from control_nodes.min_time import CatchSet, swing_up_bounds

        bounds = swing_up_bounds(limits.plant, CatchSet(limits.catch_angle_rad,
                                                        limits.catch_rate_rad_s),
                                 start=[float(v) for v in scenario["initial_state"]])
        out["swing_up_bound_s"] = bounds["catch"]["time_s"]
    # its step times while in charge, as the stabiliser's: the median of its windows' medians,
    # the largest window p99
    windows = [w for w in run.swing_up_us if w[2]]
    out["swing_up_step_us_p50"] = _percentile([w[0] for w in windows], 50)
    out["swing_up_step_us_p99"] = max((w[1] for w in windows), default=None)
    return out


def reference_states(scenario: dict, limits: RunLimits, t: np.ndarray) -> np.ndarray | None:
    """z_ref(t) of the run's arm-oscillation reference (None for an upright run)."""
    if scenario["reference"]["type"] != "arm_oscillation":
        return None
    from control_nodes.reference import ArmOscillation

    ref = ArmOscillation(limits.plant, math.radians(scenario["reference"]["amplitude_deg"]),
                         scenario["reference"]["period_s"])
    return ref.at(t)[0]


HANDOVER_WINDOW_S = 0.5


def handover_metrics(run: RunData) -> dict:
    """The first hand-over to a stabiliser: the command's jump across it, and the peak |θ1| and
    |torque| in the HANDOVER_WINDOW_S after it."""
    captured = capture_time(run)
    keys = ("handover_torque_jump_nm", "handover_peak_theta1_rad", "handover_peak_torque_nm")
    if captured is None or not len(run.cmd_t):
        return dict.fromkeys(keys)
    k = int(np.searchsorted(run.cmd_t, captured - 1e-9))
    if k == 0 or k >= len(run.cmd_t):
        return dict.fromkeys(keys)
    window = (run.t >= captured) & (run.t <= captured + HANDOVER_WINDOW_S)
    commands = (run.cmd_t >= captured) & (run.cmd_t <= captured + HANDOVER_WINDOW_S)
    return {"handover_torque_jump_nm": float(abs(run.cmd[k] - run.cmd[k - 1])),
            "handover_peak_theta1_rad": float(np.abs(wrap_angle(run.z[window, 1])).max()),
            "handover_peak_torque_nm": float(np.abs(run.cmd[commands]).max())}


def tracking_metrics(run: RunData, scenario: dict, limits: RunLimits) -> dict:
    """6.3: arm tracking error and the pendulum's excursion after TRACKING_SETTLE_S (the start
    onto the moving reference) and over the whole run."""
    zr = reference_states(scenario, limits, run.t)
    if zr is None:
        return {"max_abs_tracking_error_deg": None}
    settled = run.t >= TRACKING_SETTLE_S
    theta1 = wrap_angle(run.z[:, 1])
    error = np.abs(run.z[:, 0] - zr[:, 0])
    return {
        "max_abs_tracking_error_deg": float(np.degrees(error[settled].max())),
        "max_abs_theta1_deg": float(np.degrees(np.abs(theta1[settled]).max())),
        "max_abs_dtheta1_deg_s": float(np.degrees(np.abs(run.z[settled, 3]).max())),
        "max_abs_tracking_error_deg_whole_run": float(np.degrees(error.max())),
        "max_abs_theta1_deg_whole_run": float(np.degrees(np.abs(theta1).max())),
        "max_abs_dtheta1_deg_s_whole_run": float(np.degrees(np.abs(run.z[:, 3]).max())),
    }


def disturbance_metrics(run: RunData, scenario: dict, limits: RunLimits) -> dict:
    """6.2: the largest pendulum error and rate from the first push (or the hand-over) on, and
    the arm's travel: its largest excursion from where it was then (a rig with a cable on the
    arm cannot ignore it)."""
    pushes = scenario.get("pushes") or []
    start = pushes[0]["time_s"] if pushes else (capture_time(run) or 0.0)
    after = run.t >= start
    e_theta1 = wrap_angle(run.z[:, 1])
    zr = reference_states(scenario, limits, run.t)
    if zr is not None:
        e_theta1 = e_theta1 - zr[:, 1]
    push = {"push_force_n": float(pushes[0]["force_n"]) if pushes else None}
    if not after.any():
        return {"max_abs_e_theta1_rad": None, "max_abs_e_dtheta1_rad_s": None,
                "arm_travel_rad": None, **push}
    arm = run.z[after, 0]
    return {"max_abs_e_theta1_rad": float(np.abs(e_theta1[after]).max()),
            "max_abs_e_dtheta1_rad_s": float(np.abs(run.z[after, 3]).max()),
            "arm_travel_rad": float(np.abs(arm - arm[0]).max()), **push}


def constraint_metrics(run: RunData, scenario: dict, limits: RunLimits) -> dict:
    """While a stabiliser is in charge: samples outside Z (the arm-rate limit; the pendulum's
    angle and rate limits, the T-NMPC's certified region), and the stabiliser's proposals above
    the actuator's torque limit for periods it was in charge of."""
    in_stab = np.isin(modes_at_samples(run), STABILISING)
    rate_violations = int(np.count_nonzero(
        in_stab & (np.abs(run.z[:, 2]) > limits.arm_rate_limit_rad_s)))
    pendulum_violations = int(np.count_nonzero(
        in_stab & ((np.abs(wrap_angle(run.z[:, 1])) > limits.pendulum_angle_limit_rad)
                   | (np.abs(run.z[:, 3]) > limits.pendulum_rate_limit_rad_s))))
    stab_times = run.t[in_stab]
    period = limits.plant.control_period_s
    over = [t for t, u in run.proposals.get(scenario["stabilizer"], [])
            if abs(u) > limits.torque_limit_nm + 1e-9
            and len(stab_times) and np.min(np.abs(stab_times - t - period)) < 1e-6]
    # the T-NMPC's own count of the final clip to the actuator limit acting (its output is
    # saturated inside the tube's budget, so the clip should never act): its last diagnostics
    clips = run.controllers.get("tnmpc", {}).get("actuator_clips")
    return {"constraint_violations": rate_violations + pendulum_violations + len(over),
            "arm_rate_violations": rate_violations, "pendulum_violations": pendulum_violations,
            "torque_requests_over_limit": len(over),
            "tnmpc_actuator_clips": int(clips) if clips is not None else None}


def mode_metrics(run: RunData) -> dict:
    """The supervisor's switches: re-activations of the swing-up after the first capture (and
    the time from the first one to the next hand-over), safe actions, fallbacks, and whether
    the run ends stabilised near upright."""
    captured = capture_time(run)
    modes = modes_at_samples(run)
    final_mode = modes[-1] if len(modes) else "swing_up"
    back = [e[0] for e in run.events if e[1] == "swing_up" and captured is not None
            and e[0] > captured]
    again = [e[0] for e in run.events if back and e[1] == "stabilize" and e[0] > back[0]]
    return {
        "swing_up_recatch_s": again[0] - back[0] if again else None,
        "mode_switches": len(run.events),
        "swing_up_reactivations": sum(1 for e in run.events if e[1] == "swing_up"
                                      and captured is not None and e[0] > captured),
        "safe_actions": sum(1 for e in run.events if e[1] == "safe"),
        "fallback_switches": sum(1 for e in run.events if e[1] == "fallback"),
        "recovered": bool(final_mode in STABILISING
                          and abs(wrap_angle(float(run.z[-1, 1]))) < 0.1),
    }


def timing_metrics(run: RunData, scenario: dict) -> dict:
    """The stabiliser's step times while in charge (feedback and preparation, wall and its
    thread's CPU time: percentiles over every step, from its last diagnostics; a bag without
    them: the median of its ten-step windows' medians and the largest window p99), the plant's
    sensor-to-command latency (its samples published to the command for them arriving, wall
    clock) and applied delay (the samples' stamp to the physics step the command acted from),
    missed periods, real-time factor."""
    last = run.controllers.get(scenario["stabilizer"], {})
    if "run_step_us_p99" in last:       # the node's percentiles over every step in charge
        out = {"solve_time_us_p50": float(last["run_step_us_p50"]),
               "solve_time_us_p99": float(last["run_step_us_p99"]),
               "solve_cpu_us_p50": float(last["run_step_cpu_us_p50"]),
               "solve_cpu_us_p99": float(last["run_step_cpu_us_p99"])}
    else:                               # a bag from before: windows of ten steps
        solve = run.solve_us.get(scenario["stabilizer"], [])
        out = {"solve_time_us_p50": _percentile([w[0] for w in solve], 50),
               "solve_time_us_p99": max((w[1] for w in solve), default=None),
               "solve_cpu_us_p50": None, "solve_cpu_us_p99": None}
    def plant_value(key: str):
        value = run.plant.get(key)
        return float(value) if value not in (None, "nan") else None

    for q in ("50", "99"):
        out[f"sensor_to_command_latency_ms_p{q}"] = plant_value(f"latency_ms_p{q}")
    # from a command's samples to the physics step it acted from (lockstep: the modelled delay)
    for q in ("p50", "p99", "max"):
        out[f"applied_delay_ms_{q}"] = plant_value(f"applied_delay_ms_{q}")
    out["lockstep_command_delay_ms"] = plant_value("lockstep_command_delay_ms")
    return out


def fault_counts(run: RunData) -> dict:
    """What the plant injected or rejected and what the estimator coasted over or rejected."""
    plant_keys = ("dropped", "corrupted", "blacked_out", "delayed_commands",
                  "watchdog_zeroed_periods", "rejected_nonfinite", "rejected_stamp_backwards",
                  "rejected_stamp_future", "lockstep_timeouts")
    out = {f"plant_{k}": int(run.plant[k]) for k in plant_keys if k in run.plant}
    for k in ("rejected_nonfinite", "rejected_late", "incomplete_periods", "coasted_periods",
              "degraded_episodes"):
        if k in run.estimator:
            out[f"estimator_{k}"] = int(run.estimator[k])
    return out


def compute_metrics(run: RunData, scenario: dict, limits: RunLimits) -> dict:
    metrics: dict = {"scenario": scenario.get("name", ""), "stabilizer": scenario["stabilizer"]}
    metrics.update(swing_up_metrics(run, scenario, limits))
    metrics.update(handover_metrics(run))
    metrics.update(tracking_metrics(run, scenario, limits))
    metrics.update(disturbance_metrics(run, scenario, limits))
    metrics.update(constraint_metrics(run, scenario, limits))
    metrics.update(mode_metrics(run))
    metrics.update(timing_metrics(run, scenario))
    metrics["faults"] = fault_counts(run)
    metrics["missed_periods"] = int(run.plant.get("missed_periods", 0))
    metrics["periods"] = int(run.plant.get("periods", 0))
    # the recorder kept every true-state sample the plant published (the first, and one per
    # period), as far as the plant's last status tells
    metrics["bag_complete"] = len(run.t) >= metrics["periods"] + 1
    metrics["real_time_factor"] = run.sim_s / run.wall_s if run.wall_s > 0 else None
    return metrics
