"""Swing-up studies on the model: the two minimum-time bounds, and NMPC swing-ups from seeded
starts near hanging with the estimate's noise and a pendulum-mass mismatch.

Bound 1: rest to upright at rest. Bound 2: rest to the supervisor's catch set (|θ1| ≤ catch
angle, |θ̇1| ≤ catch rate), the state the stabiliser takes over in. Both with the swing-up's
torque limit and the arm-rate limit (control_nodes.min_time), cached by plant and settings.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from control_nodes.analysis.closed_loop import simulate_closed_loop
from control_nodes.ancillary_gain import scaled_plant
from control_nodes.min_time import (
    CACHE,
    GUESS_DURATIONS_S,
    HANGING,
    CatchSet,
    solve_min_time,
    swing_up_limits,
)
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle

# the estimate's error on the model: per-sample white noise of the EKF's typical size
ESTIMATE_NOISE_STD = (0.002, 0.002, 0.05, 0.05)


def swing_up_bounds(plant: PlantParams, catch: CatchSet, *, start=HANGING,
                    torque_limit_nm: float | None = None,
                    arm_rate_limit_rad_s: float | None = None,
                    use_cache: bool = True) -> dict:
    """{"upright": {...}, "catch": {...}}, each {time_s, guesses, agreeing, times_s}, within
    ``swing_up_limits`` (the swing-up's torque and the rig's arm rate, unless given); time_s is
    None (and "error" says why) where no guess converged."""
    torque_limit_nm, arm_rate_limit_rad_s = swing_up_limits(plant, torque_limit_nm,
                                                            arm_rate_limit_rad_s)
    key = json.dumps({"plant": repr(asdict(plant)), "catch": asdict(catch),
                      "start": [float(v) for v in start], "tau": torque_limit_nm,
                      "rate": arm_rate_limit_rad_s, "v": 2}, sort_keys=True)
    path = CACHE / f"bounds_{hashlib.sha256(key.encode()).hexdigest()[:16]}.json"
    if use_cache and path.is_file():
        return json.loads(path.read_text())
    out = {}
    for name, target in (("upright", None), ("catch", catch)):
        try:
            r = solve_min_time(plant, target=target, start=start,
                               torque_limit_nm=torque_limit_nm,
                               arm_rate_limit_rad_s=arm_rate_limit_rad_s)
        except RuntimeError as exc:       # no guess converged: no bound to state
            out[name] = {"time_s": None, "guesses": 2 * len(GUESS_DURATIONS_S), "agreeing": 0,
                         "times_s": [], "swing_reversals": None, "t": [], "theta1": [],
                         "error": str(exc)}
            continue
        out[name] = {"time_s": r.time_s, "guesses": r.guesses, "agreeing": r.agreeing,
                     "times_s": r.times_s, "swing_reversals": r.swing_reversals,
                     "t": r.t.tolist(), "theta1": r.z[:, 1].tolist()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out))
    return out


def random_starts(count: int, seed: int) -> list[np.ndarray]:
    """Near hanging: θ0 and θ1 − π within ±0.5 rad, both rates within ±3 rad/s."""
    rng = np.random.default_rng(seed)
    return [np.array([rng.uniform(-0.5, 0.5), math.pi + rng.uniform(-0.5, 0.5),
                      rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)]) for _ in range(count)]


@dataclass
class SwingUpRun:
    start: list[float]
    mass_scale: float
    caught_s: float | None          # first sample in the catch set
    peak_arm_rate_rad_s: float
    peak_torque_nm: float


def nmpc_swing_up_run(law, plant: PlantParams, start, mass_scale: float, catch: CatchSet,
                      seed: int, duration_s: float = 3.0) -> SwingUpRun:
    """One swing-up by ``law`` (an NmpcSwingUp, restarted: its phase and guess are chosen
    afresh at the first estimate) on the model with the pendulum mass scaled, answering a
    noisy estimate, until the catch set."""
    law.restart()
    rng = np.random.default_rng(seed)
    noise = np.array(ESTIMATE_NOISE_STD)

    def controller(t, z):
        return law.torque(z + rng.normal(size=4) * noise)

    def caught(t, z):
        return abs(wrap_angle(z[1])) <= catch.angle_rad and abs(z[3]) <= catch.rate_rad_s

    traj = simulate_closed_loop(controller, scaled_plant(plant, mass_scale), start, duration_s,
                                plant.control_period_s, substeps=5, stop=caught)
    done = caught(traj.t[-1], traj.z[-1])
    return SwingUpRun([float(v) for v in start], mass_scale,
                      float(traj.t[-1]) if done else None,
                      float(np.abs(traj.z[:, 2]).max()),
                      float(np.abs(traj.applied).max()) if len(traj.applied) else 0.0)


def pump_closest_to_upright_rad(plant: PlantParams, duration_s: float = 6.0,
                                torque_limit_nm: float | None = None) -> float:
    """The phase-optimal energy pump, bang-bang at the rig's full command (or the torque given):
    u = u_max sgn(−θ̇1 cos θ1) (the sign that feeds the bar energy), from just off hanging; the
    smallest |θ1| it reaches in duration_s. Above the catch angle: no pumping law of this
    torque lifts the bar there (measured on the model, not proven)."""
    import math

    u_max = plant.torque_limit_nm if torque_limit_nm is None else torque_limit_nm

    def pump(t, z):
        drive = -z[3] * math.cos(z[1])
        return u_max * (math.copysign(1.0, drive) if abs(drive) > 1e-3 else 1.0)

    traj = simulate_closed_loop(pump, plant, [0.0, -math.pi + 0.01, 0.0, 0.0], duration_s,
                                plant.control_period_s)
    return float(np.abs(wrap_angle(traj.z[:, 1])).min())
