"""``furuta model swing-up-limit``: can a rig swing up from rest at all? The minimum times to
upright and to the catch set (control_nodes.min_time), and how close the phase-optimal
bang-bang energy pump comes, at the swing-up laws' torque and at the full command."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from control_nodes.min_time import CatchSet, swing_up_bounds, swing_up_limits
from control_nodes.supervisor import SupervisorSettings, resolve_rates
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from interfaces.config import ConfigError
from interfaces.plant_params import PlantParams, load_plant_params
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import simulate_closed_loop


def pump_closest_to_upright_rad(plant: PlantParams, duration_s: float = 6.0,
                                torque_limit_nm: float | None = None) -> float:
    """The phase-optimal energy pump, bang-bang at the rig's full command (or the torque given):
    u = u_max sgn(−θ̇1 cos θ1) (the sign that feeds the bar energy), from just off hanging; the
    smallest |θ1| it reaches in duration_s. Above the catch angle: no pumping law of this
    torque lifts the bar there (measured on the model, not proven)."""


    u_max = plant.torque_limit_nm if torque_limit_nm is None else torque_limit_nm

    def pump(t, z):
        drive = -z[3] * math.cos(z[1])
        return u_max * (math.copysign(1.0, drive) if abs(drive) > 1e-3 else 1.0)

    traj = simulate_closed_loop(pump, plant, [0.0, -math.pi + 0.01, 0.0, 0.0], duration_s,
                                plant.control_period_s)
    return float(np.abs(wrap_angle(traj.z[:, 1])).min())


def changed_rig(plant_file, pendulum_damping_nms: float | None = None,
                voltage_v: float | None = None) -> PlantParams:
    """The rig with its pendulum damping or a DC motor's voltage limit replaced."""
    p = load_plant_params(plant_file)
    if pendulum_damping_nms is not None:
        if pendulum_damping_nms < 0:
            raise ConfigError("--pendulum-damping must be >= 0")
        p = replace(p, pendulum=replace(p.pendulum, viscous_friction_nms=pendulum_damping_nms))
    if voltage_v is not None:
        if p.motor is None or voltage_v <= 0:
            raise ConfigError("--voltage > 0 needs a dc_motor rig")
        p = p.with_motor(replace(p.motor, voltage_limit_v=voltage_v))
    return p


def swing_up_limit(p: PlantParams) -> tuple[list[str], bool]:
    """(report lines, whether a swing-up into the catch set was found at both torques)."""
    region = CertifiedRegion.of(load_tnmpc_config(p))
    settings = resolve_rates(SupervisorSettings(), region.release_rate(math.nan),
                             p.estimate_error_half_widths[3])
    catch = CatchSet(settings.catch_angle_rad, settings.catch_rate_rad_s)
    swing_nm, rate = swing_up_limits(p)
    lines = [f"rig {p.name}: command limit {p.torque_limit_nm:.4g} N*m, pendulum damping "
             f"{p.pendulum.viscous_friction_nms:g} N*m*s/rad; catch set |theta1| <= "
             f"{catch.angle_rad:.3f} rad, |dtheta1| <= {catch.rate_rad_s:g} rad/s"]
    found = True
    for label, torque in (("the swing-up laws' limit", swing_nm),
                          ("the full command limit", p.torque_limit_nm)):
        b = swing_up_bounds(p, catch, torque_limit_nm=torque, arm_rate_limit_rad_s=rate)
        times = ", ".join("none found" if b[k]["time_s"] is None else f"{b[k]['time_s']:.3f} s"
                          for k in ("upright", "catch"))
        pump = pump_closest_to_upright_rad(p, torque_limit_nm=torque)
        short = "" if pump <= catch.angle_rad else " (short of the catch set)"
        lines.append(f"|tau0| <= {torque:.4g} N*m ({label}): minimum time to upright, to the "
                     f"catch set: {times}; the bang-bang energy pump comes within {pump:.2f} "
                     f"rad of upright{short}")
        found = found and b["catch"]["time_s"] is not None
    return lines, found
