"""The figure of one run, after the paper's Figs. 12–14: arm and pendulum angles and rates,
torque and mode, with the constraint lines (from the run's limits) and the T-NMPC's
tube-tightened torque bound."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from interfaces.units import wrap_angle
from ros_ws.report.extract import RunData
from ros_ws.report.limits import RunLimits
from ros_ws.report.metrics import reference_states

MODE_SHADES = {"stabilize": "0.9", "fallback": "#dde8ff", "safe": "#fdd"}


def _shade_modes(ax, run: RunData) -> None:
    start, mode = 0.0, "swing_up"
    for ev_t, ev_mode, _ in run.events + [(run.t[-1], "end", "")]:
        if mode in MODE_SHADES:
            ax.axvspan(start, ev_t, color=MODE_SHADES[mode], lw=0)
        start, mode = ev_t, ev_mode


def _limit_lines(ax, value: float) -> None:
    for s in (-1, 1):
        ax.axhline(s * value, color="g", ls=":", lw=1)


def plot_run(run: RunData, scenario: dict, limits: RunLimits, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 10), sharex=True)
    t = run.t
    axes[0].plot(t, np.degrees(run.z[:, 0]), label=r"$\theta_0$")
    zr = reference_states(scenario, limits, t)
    if zr is not None:
        axes[0].plot(t, np.degrees(zr[:, 0]), "k--", lw=1, label="reference")
    axes[0].set_ylabel("arm angle (deg)")
    axes[1].plot(t, np.degrees(wrap_angle(run.z[:, 1])), color="C1")
    _limit_lines(axes[1], math.degrees(limits.catch_angle_rad))
    axes[1].set_ylabel("pendulum angle (deg)")
    axes[2].plot(t, run.z[:, 2], color="C2")
    _limit_lines(axes[2], limits.arm_rate_limit_rad_s)
    axes[2].set_ylabel("arm rate (rad/s)")
    axes[3].plot(t, run.z[:, 3], color="C3")
    axes[3].set_ylabel("pendulum rate (rad/s)")
    axes[4].step(run.cmd_t, run.cmd, where="post", color="C4", lw=0.8, label="command")
    _limit_lines(axes[4], limits.torque_limit_nm)
    if run.tube_t:
        tt, uu = np.array(run.tube_t), np.array(run.tube_u_upper)
        axes[4].plot(tt, uu, "r--", lw=0.8, label="tube-tightened bound")
        axes[4].plot(tt, -uu, "r--", lw=0.8)
    axes[4].set_ylabel("torque (N m)")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        _shade_modes(ax, run)
        ax.grid(alpha=0.3)
        for p in scenario.get("pushes") or []:
            ax.axvline(p["time_s"], color="m", lw=1, alpha=0.6)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[4].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{scenario.get('name', '')}: {scenario.get('description', '')}\n"
                 "grey: stabiliser active, blue: fallback stabiliser, red: safe stop, "
                 "magenta: push", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
