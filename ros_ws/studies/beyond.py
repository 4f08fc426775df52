"""The campaign's "beyond the paper" section: the fuzzy, energy and NMPC swing-ups from rest
side by side against the minimum-time bounds, the NMPC swing-up's re-catch after the 6.1 push,
and one figure of θ1(t) with the minimum-time trajectories."""
from __future__ import annotations

from pathlib import Path

import numpy as np

SWING_UPS = {"fuzzy (the paper's)": "swing_up", "energy": "swing_up_energy",
             "NMPC": "swing_up_nmpc"}
BEYOND_SCENARIOS = ("swing_up_energy", "swing_up_nmpc", "swing_up_nmpc_push_outside")


def _f(value, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def bounds_for(limits) -> dict:
    from control_nodes.min_time import CatchSet, swing_up_bounds

    return swing_up_bounds(limits.plant, CatchSet(limits.catch_angle_rad,
                                                  limits.catch_rate_rad_s))


def beyond_section(out: Path, metrics: dict[str, dict], plant_file=None) -> list[str]:
    """Markdown lines (and out/beyond.png) for the runs in ``metrics`` that it knows; a run
    that failed is listed as failed, a bound no guess reached is said to be missing."""
    from control_nodes.min_time import swing_up_limits
    from interfaces.paths import PLANT_FILE
    from ros_ws.report import run_limits

    if not all(name in metrics for name in SWING_UPS.values()):
        return []
    ran = [name for name in SWING_UPS.values() if not metrics[name].get("run_failed")]
    limits = run_limits(out / (ran[0] if ran else "swing_up_nmpc"), plant_file or PLANT_FILE)
    torque_nm = swing_up_limits(limits.plant)[0]
    b = bounds_for(limits)
    up, catch = b["upright"], b["catch"]

    def bound(r: dict) -> str:
        if r["time_s"] is None:
            return f"none found (no guess of {r['guesses']} converged)"
        return f"{r['time_s']:.3f} s ({r['agreeing']}/{r['guesses']} guesses agree within 1 %)"

    lines = ["", "## Beyond the paper: swing-up at the physical limit", "",
             f"Minimum time with |τ0| ≤ {torque_nm:.4g} N·m and |θ̇0| ≤ "
             f"{limits.arm_rate_limit_rad_s:g} rad/s (`control_nodes.min_time`, IPOPT): "
             f"**bound 1**, rest to upright at rest, {bound(up)}; **bound 2**, rest "
             f"to the catch set (|θ1| ≤ {limits.catch_angle_rad:.3f} rad, |θ̇1| ≤ "
             f"{limits.catch_rate_rad_s:g} rad/s, where the supervisor hands over), "
             f"{bound(catch)}. Each swing-up time below is to the first hand-over, so it is "
             "compared with bound 2.", "",
             "| swing-up | time to hand-over | swing reversals | × bound 2 | peak \\|θ̇0\\| "
             "before | motor work before | step µs p50/p99 | hand-over: peak \\|θ1\\|, "
             "\\|u\\| in 0.5 s |", "|---|---|---|---|---|---|---|---|"]
    for label, name in SWING_UPS.items():
        m = metrics[name]
        if m.get("run_failed"):
            lines.append(f"| {label} | run failed: {m['run_failed']} |||||||")
            continue
        t = m["swing_up_time_s"]
        ratio = _f(t / catch["time_s"]) if t is not None and catch["time_s"] else "–"
        steps = (f"{_f(m['swing_up_step_us_p50'], 0)}/{_f(m['swing_up_step_us_p99'], 0)}"
                 if label == "NMPC" else "–")
        lines.append(f"| {label} | {_f(t)} s | {m['swings']} | {ratio} | "
                     f"{_f(m['swing_up_peak_arm_rate_rad_s'], 1)} rad/s | "
                     f"{_f(m['swing_up_work_j'], 2)} J | {steps} | "
                     f"{_f(m['handover_peak_theta1_rad'])} rad, "
                     f"{_f(m['handover_peak_torque_nm'], 1)} N·m |")
    push = metrics.get("swing_up_nmpc_push_outside")
    if push is not None and push.get("run_failed"):
        lines += ["", f"NMPC swing-up after the 6.1 push out of the zone: run failed: "
                  f"{push['run_failed']}"]
    elif push is not None:
        lines += ["", f"NMPC swing-up after the 6.1 push out of the zone "
                  f"(`swing_up_nmpc_push_outside`): {push['swing_up_reactivations']} "
                  f"re-activation(s), handed over again {_f(push['swing_up_recatch_s'])} s "
                  f"later, recovered: {'yes' if push['recovered'] else 'no'}, "
                  f"{push['constraint_violations']} constraint violations."]
    lines += ["", "The step times are the swing-up node's while in charge, wall clock inside "
              "the graph (its diagnostics windows: median of the medians, largest p99). The "
              "fuzzy and energy laws are a few microseconds.", "",
              "![the three swing-ups and the minimum-time trajectories](beyond.png)"]
    plot_beyond(out, b, out / "beyond.png", [n for n in SWING_UPS.values() if n in ran])
    return lines


def plot_beyond(out: Path, bounds: dict, path: Path, runs=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from interfaces.units import wrap_angle
    from ros_ws.report import load_run

    fig, ax = plt.subplots(figsize=(8, 3.6))
    for label, name in SWING_UPS.items():
        if runs is not None and name not in runs:
            continue
        run = load_run(out / name / "bag")
        keep = run.t <= 3.0
        ax.plot(run.t[keep], np.abs(wrap_angle(run.z[keep, 1])), lw=1.2, label=label)
    for key, style, label in (("upright", "k--", "minimum time to upright at rest (bound 1)"),
                              ("catch", "k:", "minimum time into the catch set (bound 2)")):
        b = bounds[key]
        if b["time_s"] is None:
            continue
        ax.plot(b["t"], np.abs(wrap_angle(np.array(b["theta1"]))), style, lw=1.2, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|θ1| (rad), 0 upright")
    ax.set_xlim(0.0, 3.0)
    ax.legend(fontsize=8)
    ax.set_title("Swing-up from rest: the paper's fuzzy law, the energy law, the NMPC",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
