"""``furuta model lmpc-design``: the cascade LMPC's closed-loop eigenvalues at its sample time,
and why its arm loop has a derivative term (control_nodes.lmpc)."""
from __future__ import annotations

import numpy as np

from control_nodes.lmpc import (
    cascade_closed_loop,
    cascade_spectral_radius,
    lmpc_gains,
    load_lmpc_design,
)
from interfaces.plant_params import PlantParams


def lmpc_design_report(plant: PlantParams) -> list[str]:
    d = load_lmpc_design(plant)
    gains = lmpc_gains(plant, d)
    lines = [f"{d.structure} LMPC: Ts = {d.sample_time_s} s, N = {d.horizon}, Gamma = {d.gamma}, "
             f"K_p = {d.arm_gain_nm_per_rad}, K_d = {d.arm_damping_nms}",
             f"K2 = {np.round(gains.k2, 4).tolist()}"]
    if d.structure != "cascade":
        lines.append(f"|eig| = {np.round(np.sort(np.abs(gains.closed_loop_eigenvalues())), 4)}")
        return lines
    eig = np.linalg.eigvals(cascade_closed_loop(gains, d.arm_gain_nm_per_rad, d.arm_damping_nms))
    lines.append(f"closed loop |eig| = {np.round(np.sort(np.abs(eig)), 4).tolist()}")
    inner = np.linalg.eigvals(cascade_closed_loop(gains, 0.0, 0.0))
    lines.append(f"inner loop alone |eig| = {np.round(np.sort(np.abs(inner)), 4).tolist()}")
    sweep = [(kp, cascade_spectral_radius(gains, kp, 0.0)) for kp in
             np.concatenate([-np.logspace(-3, 1, 9), np.logspace(-3, 1, 9)])]
    best = min(sweep, key=lambda x: x[1])
    lines.append(f"proportional arm loop only: smallest spectral radius {best[1]:.5f} (K_p = "
                 f"{best[0]:.3g}): not stable")
    return lines
