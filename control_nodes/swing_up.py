"""Swing-up controllers: the paper's Takagi–Sugeno fuzzy law and an energy-based reference.

Both map the state z = [θ0, θ1, θ̇0, θ̇1] to an arm torque τ0 (N·m) within the rig's swing-up
limit u_s (its file's swing_up.torque_fraction × u_max). Their tables and gains come from
ros_ws/config/swing_up.yaml and from the rig file's swing_up section (what is the rig's: u_s,
the fuzzy law's rate domain and energy guard, the energy law's gain), written as fractions of
the rig's limits (u_s, u_max, the rate limits) and of its gravity torque m1 g r1 (energies, J).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from interfaces.config import Section, load_yaml
from interfaces.paths import SWING_UP_FILE
from interfaces.plant_params import PlantParams
from interfaces.units import of_limit

DEFAULT_SWING_UP_FILE = SWING_UP_FILE
TWO_PI = 2.0 * math.pi


def triangular_memberships(x: float, centres: np.ndarray) -> np.ndarray:
    """Memberships of x in triangles centred at evenly spaced ``centres`` (shoulders outside).

    μ_i(x) = max(0, 1 − |x − c_i| / Δ) with Δ the spacing; x is clipped to [c_0, c_last], so
    the memberships always sum to 1.
    """
    spacing = centres[1] - centres[0]
    x = min(max(x, centres[0]), centres[-1])
    return np.maximum(0.0, 1.0 - np.abs(x - centres) / spacing)


@dataclass(frozen=True)
class FuzzyTable:
    angle_centres_rad: np.ndarray       # e_θ1 set centres
    rate_centres_rad_s: np.ndarray      # e_θ̇1 set centres
    consequents_nm: np.ndarray          # [rate set, angle set] -> τ0
    angle_sets: tuple[str, ...]
    rate_sets: tuple[str, ...]
    rules: dict[str, list[str]]
    torque_limit_nm: float
    arm_rate_gain_nms: float = 0.0


class FuzzySwingUp:
    """Zero-order Takagi–Sugeno swing-up (paper section 3).

    e = (0 − θ1) mod 2π, ė = −θ̇1;  τ_TS = Σ_ij μ_i(ė) μ_j(e) τ_ij / Σ_ij μ_i(ė) μ_j(e),
    τ0 = sat(τ_TS − k_a θ̇0)  (k_a: arm-rate damping, our addition; see swing_up.yaml).
    """

    def __init__(self, table: FuzzyTable) -> None:
        self.table = table

    def torque(self, z: np.ndarray) -> float:
        t = self.table
        e_angle = (-z[1]) % TWO_PI
        e_rate = -z[3]
        mu_angle = triangular_memberships(e_angle, t.angle_centres_rad)
        mu_rate = triangular_memberships(e_rate, t.rate_centres_rad_s)
        weights = np.outer(mu_rate, mu_angle)
        tau = float((weights * t.consequents_nm).sum() / weights.sum()) - t.arm_rate_gain_nms * z[2]
        return min(max(tau, -t.torque_limit_nm), t.torque_limit_nm)


@dataclass(frozen=True)
class EnergySwingUp:
    """Åström–Furuta energy pumping: τ0 = sat(k (E_ref − E) sgn(−θ̇1 cosθ1) − k_a θ̇0).

    E = ½ J̄1 θ̇1² + m1 g r1 (cosθ1 − 1) is the bar's energy, 0 upright at rest.
    """

    plant: PlantParams
    gain_nm_per_j: float
    energy_ref_j: float
    arm_rate_gain_nms: float
    kick_nm: float
    torque_limit_nm: float

    def energy(self, z: np.ndarray) -> float:
        p = self.plant
        mgr = p.pendulum.mass_kg * p.gravity_m_s2 * p.pendulum.com_m
        return 0.5 * p.pendulum_inertia_bar * z[3] ** 2 + mgr * (math.cos(z[1]) - 1.0)

    def torque(self, z: np.ndarray) -> float:
        drive = -z[3] * math.cos(z[1])
        if abs(drive) < 1e-3:      # hanging still: nothing to pump yet
            tau = self.kick_nm
        else:
            tau = (self.gain_nm_per_j * (self.energy_ref_j - self.energy(z))
                   * math.copysign(1.0, drive)
                   - self.arm_rate_gain_nms * z[2])
        return min(max(tau, -self.torque_limit_nm), self.torque_limit_nm)


@dataclass(frozen=True)
class GuardedSwingUp:
    """The fuzzy law, with an energy guard: above E > energy_guard_j it brakes by the energy law.

    Table 2 says nothing about a bar that spins over the top (after a hard push): the fuzzy law
    keeps pumping there. The energy law with E_ref = 0 removes the excess instead.
    """

    fuzzy: FuzzySwingUp
    energy: EnergySwingUp
    energy_guard_j: float

    def torque(self, z: np.ndarray) -> float:
        if self.energy.energy(z) > self.energy_guard_j:
            return self.energy.torque(z)
        return self.fuzzy.torque(z)


@dataclass(frozen=True)
class IdentificationExcitation:
    """The identification run's law (the scenario ``identify``; ``furuta identify`` fits the
    rig's parameters to what it records): three phases on the run's clock t (the estimate's
    stamp, 0 at the start).

    * t < T_free: τ0 = 0. The bar swings freely from the scenario's offset and the arm moves
      by its reaction alone: the bar's damping, its frequency √(m1 g r1 / J̄1), the coupling.
    * T_free ≤ t < T_free + T_chirp: a chirp on the arm, t' = t − T_free,
      τ0 = A w(t') sin 2π(f0 t' + ½ k t'²), k = (f1 − f0) / T_chirp, w a linear ramp over the
      first and last ramp_s (no step to start the arm spinning). f0 and f1 are fractions of
      the bar's natural frequency f_n, so the sweep crosses its resonance on every rig: the
      actuator's gain and the arm's damping, and the bar driven through the coupling. A is a
      fraction of the swing-up limit small enough that the bar stays in its lower half.
    * later: the graph's swing-up (the guarded fuzzy law), which the supervisor's catch ends,
      and the stabiliser balances the bar to the end of the run.
    """

    free_s: float
    chirp_s: float
    ramp_s: float
    amplitude_nm: float
    f0_hz: float
    f1_hz: float
    then: GuardedSwingUp

    def torque_at(self, t: float, z: np.ndarray) -> float:
        if t < self.free_s:
            return 0.0
        tc = t - self.free_s
        if tc < self.chirp_s:
            ramp = min(1.0, tc / self.ramp_s, (self.chirp_s - tc) / self.ramp_s)
            rate = (self.f1_hz - self.f0_hz) / self.chirp_s
            return self.amplitude_nm * ramp * math.sin(
                TWO_PI * (self.f0_hz * tc + 0.5 * rate * tc * tc))
        return self.then.torque(z)


def natural_frequency_hz(plant: PlantParams) -> float:
    """f_n = √(m1 g r1 / J̄1) / 2π: the bar's small swings about hanging, the arm held."""
    return math.sqrt(plant.pendulum_gravity_nm / plant.pendulum_inertia_bar) / TWO_PI


def load_identification_excitation(plant: PlantParams,
                                   path: str | Path = DEFAULT_SWING_UP_FILE
                                   ) -> IdentificationExcitation:
    """The ``identify`` section of swing_up.yaml on this rig (ConfigError names file and key)."""
    guarded = load_swing_up_laws(plant, path)[2]
    root = Section(load_yaml(path), str(path))
    for other in ("fuzzy", "energy", "nmpc"):      # read by the laws' own loaders
        root.raw(other, dict)
    sec = root.section("identify")
    chirp = sec.positive("chirp_s", 600.0)
    ramp = sec.number("chirp_ramp_s", 0.0, chirp / 2, lo_open=True)
    lo, hi = sec.numbers("chirp_frequencies_of_natural", 2, 0.01, 100.0)
    if not lo < hi:
        raise sec.error("chirp_frequencies_of_natural", f"= {[lo, hi]} must be increasing")
    f_n = natural_frequency_hz(plant)
    excitation = IdentificationExcitation(
        free_s=sec.number("free_swing_s", 0.0, 600.0), chirp_s=chirp, ramp_s=ramp,
        amplitude_nm=of_limit(sec.number("chirp_torque_fraction", 0.0, 1.0, lo_open=True),
                              plant.swing_up_torque_nm),
        f0_hz=lo * f_n, f1_hz=hi * f_n, then=guarded)
    root.finish()
    return excitation


def _fuzzy_table(sec: Section, plant: PlantParams) -> FuzzyTable:
    """The fuzzy section on this rig: the output sets are steps of the swing-up limit u_s
    (level n: n / output_levels × u_s, exact: 2/3 of 3 N·m is 2 N·m), the rate domain is the
    rig file's fraction of the pendulum's rate limit, the arm-rate gain of u_max per the arm's
    rate limit."""
    limit = plant.swing_up_torque_nm
    arm_gain = of_limit(sec.number("arm_rate_gain_fraction", 0.0, 10.0),
                        plant.torque_limit_nm) / plant.arm_rate_limit_rad_s
    a_lo, a_hi = sec.numbers("angle_error_domain_rad", 2, 0.0, TWO_PI)
    r_lo, r_hi = (of_limit(v, plant.pendulum_rate_limit_rad_s)
                  for v in plant.swing_up.rate_error_domain_fraction)
    angle_sets = tuple(sec.raw("angle_error_sets", list))
    rate_sets = tuple(sec.raw("rate_error_sets", list))
    levels = sec.integer("output_levels", 1, 1000)
    outputs = sec.raw("output_sets", dict)
    rules = sec.raw("rules", dict)
    table_2 = sec.raw("table_2", list)
    if not (a_lo < a_hi and len(angle_sets) >= 2 and len(rate_sets) >= 2):
        raise sec.error("angle_error_domain_rad", "must be increasing, with at least two sets "
                        "of each input")
    for name, value in outputs.items():
        if not isinstance(value, int) or isinstance(value, bool) or abs(value) > levels:
            raise sec.error("output_sets", f"'{name}' = {value!r} must be a whole number of "
                            f"levels within +-output_levels ({levels})")
    outputs = {name: float(Fraction(value, levels) * Fraction(limit))
               for name, value in outputs.items()}
    if set(rules) != set(rate_sets):
        raise sec.error("rules", f"needs one row per rate set {list(rate_sets)}, got {list(rules)}")
    consequents = np.zeros((len(rate_sets), len(angle_sets)))
    for i, rate_set in enumerate(rate_sets):
        row = rules[rate_set]
        if not isinstance(row, list) or len(row) != len(angle_sets) or \
                any(o not in outputs for o in row):
            raise sec.error("rules", f"row '{rate_set}' must name {len(angle_sets)} output sets "
                            f"from {sorted(outputs)}, got {row!r}")
        consequents[i] = [outputs[o] for o in row]
    for cell in table_2:
        rate_set, angle_set, out = cell
        if rules.get(rate_set, [None] * len(angle_sets))[angle_sets.index(angle_set)] != out:
            raise sec.error("rules", f"must keep Table 2's rule ({rate_set}, {angle_set}) -> {out}")
    return FuzzyTable(np.linspace(a_lo, a_hi, len(angle_sets)),
                      np.linspace(r_lo, r_hi, len(rate_sets)), consequents, angle_sets,
                      rate_sets, {k: list(v) for k, v in rules.items()}, limit, arm_gain)


def load_swing_up(plant: PlantParams, path: str | Path = DEFAULT_SWING_UP_FILE
                  ) -> tuple[FuzzySwingUp, EnergySwingUp]:
    """Both swing-up controllers from swing_up.yaml (ConfigError names file and key)."""
    fuzzy, energy, _ = load_swing_up_laws(plant, path)
    return fuzzy, energy


def load_swing_up_laws(plant: PlantParams, path: str | Path = DEFAULT_SWING_UP_FILE
                       ) -> tuple[FuzzySwingUp, EnergySwingUp, GuardedSwingUp]:
    """The fuzzy law, the energy law and the guarded fuzzy law the graph uses."""
    root = Section(load_yaml(path), str(path))
    u_max, mgr, rig = plant.torque_limit_nm, plant.pendulum_gravity_nm, plant.swing_up
    fuzzy = FuzzySwingUp(_fuzzy_table(root.section("fuzzy"), plant))
    e = root.section("energy")
    energy = EnergySwingUp(
        plant=plant,
        gain_nm_per_j=rig.energy_gain_of_limit_per_mgr * u_max / mgr,
        energy_ref_j=e.number("energy_ref_of_mgr", -10.0, 10.0) * mgr,
        arm_rate_gain_nms=of_limit(e.number("arm_rate_gain_fraction", 0.0, 100.0), u_max)
        / plant.arm_rate_limit_rad_s,
        kick_nm=of_limit(e.number("kick_fraction", -1.0, 1.0), u_max),
        torque_limit_nm=plant.swing_up_torque_nm,
    )
    guard = rig.energy_guard_of_mgr * mgr
    root.raw("nmpc", dict)           # read by control_nodes.nmpc_swing_up
    root.raw("identify", dict)       # read by load_identification_excitation
    root.finish()
    return fuzzy, energy, GuardedSwingUp(fuzzy, energy, guard)
