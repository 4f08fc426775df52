"""``furuta model tube-certificate``: the contraction of the error of the nonlinear plant, proven
over a box near upright at pendulum mass and inertia × [0.9, 1.1] with the command delay in the
error's state (control_nodes.tube_certificate), and the robust invariant set it gives with the
disturbances of what runs: the nominal's mass and the estimate's error.

The box is one the proof closes on at ρ ≤ 0.99 with ``GRID_COUNTS``; the gain is the discrete
LQR of the delay-augmented error at ``GAIN_WEIGHTS``; the metric the least-conditioned one the
LMI finds at the grid's points for the first of ``TARGET_RATES`` that proves ρ ≤ 0.99. The
invariant set is then computed for the rig's estimate error box and without it, at the mass
spreads of ``SPREADS`` (each spread its own proof), with the nominal kept in the box of
``NOMINAL_FRACTIONS`` that leaves it the most room, so that what keeps the tube empty is named.
The T-NMPC's own ancillary law gets the lower bound every metric's rate must meet, on the box
and over the region the T-NMPC is in charge of (``applied_law_bounds``).
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from control_nodes.ancillary_gain import design_ancillary_gain
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from control_nodes.tube_certificate import (
    CertifiedBox,
    InvariantSet,
    contraction_metric,
    delay_lqr_gain,
    enclosures,
    enclosures_of,
    error_map_functions,
    frozen_spectral_radius,
    invariant_set,
    proven_rate,
    terminal_level,
)
from interfaces.plant_params import PlantParams

BOX = CertifiedBox(theta1_rad=0.05, dtheta0_rad_s=2.0, dtheta1_rad_s=0.5, input_nm=1.0,
                   mass_spread=0.1)
GRID_COUNTS = (5, 9, 3, 2, 2, 3, 3)          # points on θ1, θ̇0, θ̇1, a, b, σm, σJ
GAIN_WEIGHTS = ((10.0, 3.0, 1.0), 10.0)      # LQR Q on (e_θ1, e_θ̇0, e_θ̇1), R on u_co
TARGET_RATES = (0.965, 0.97, 0.975)
PROVEN_LIMIT = 0.99
SPREADS = (0.1, 0.05, 0.02, 0.01)
# the nominal's box (states and commands) as a fraction of the proof's: 1 down to 1/64, four a
# halving; its mass mismatch vanishes upright, so a smaller nominal box leaves room for E
NOMINAL_FRACTIONS = tuple(2.0 ** (-k / 4) for k in range(25))


def certify_box(plant: PlantParams, box: CertifiedBox, counts=GRID_COUNTS,
                show=lambda _: None) -> dict | None:
    """The proof on ``box``: {"gain", "P", "rate", "target", "enclosures", "nominal"} for the
    first target whose proven rate is ≤ PROVEN_LIMIT (else the best found), "nominal" the
    enclosures of ``nominal_ladder``; None if no metric was found."""
    ts = load_tnmpc_config(plant).nmpc.sample_time_s
    delay = plant.lockstep_command_delay_s
    functions = error_map_functions(plant, ts, delay)
    enc = enclosures(plant, box, counts, ts, delay, functions)
    gain = delay_lqr_gain(plant, ts, delay, *GAIN_WEIGHTS)
    best = None
    for target in TARGET_RATES:
        show(f"metric at rho {target} ...")
        p = contraction_metric(enc, gain, target)
        if p is None:
            continue
        rate = proven_rate(enc, p, gain)
        if best is None or rate < best["rate"]:
            best = {"gain": gain, "P": p, "rate": rate, "target": target, "enclosures": enc}
        if rate <= PROVEN_LIMIT:
            break
    if best is not None:
        best["nominal"] = nominal_ladder(plant, box, ts, delay, functions)
    return best


def nominal_ladder(plant: PlantParams, box: CertifiedBox, sample_time_s: float,
                   delay_s: float, functions) -> list:
    """Enclosures over the nominal boxes NOMINAL_FRACTIONS × ``box`` (states and commands, the
    same mass box), one cell each: they bound the nominal's mass mismatch there."""
    boxes = [replace(box, theta1_rad=f * box.theta1_rad, dtheta0_rad_s=f * box.dtheta0_rad_s,
                     dtheta1_rad_s=f * box.dtheta1_rad_s, input_nm=f * box.input_nm)
             for f in NOMINAL_FRACTIONS]
    return enclosures_of(plant, boxes, (2,) * 7, sample_time_s, delay_s, functions)


def _room(e: InvariantSet, box: CertifiedBox) -> float:
    """The nominal's room in E's tube: its box and input bound as the smallest fraction of the
    proof's (≤ 0 if empty)."""
    return float(min((e.nominal_box_half / box.state_half()).min(),
                     e.nominal_input_nm / box.input_nm))


def widest_tube(found: dict, estimate_error_half: np.ndarray) -> InvariantSet | None:
    """E whose nominal has the most room, over the nominal boxes of ``found["nominal"]`` (None
    if ρ ≥ 1; an empty one if none has room)."""
    sets = [invariant_set(found["enclosures"], found["P"], found["gain"], estimate_error_half,
                          nominal, found["rate"]) for nominal in found["nominal"]]
    if sets[0] is None:
        return None
    return max(sets, key=lambda e: _room(e, found["enclosures"].box))


REGION_COUNTS = (16, 7, 5, 3, 3, 2, 2)      # the in-charge region's grid for the applied law


def applied_law_bounds(plant: PlantParams) -> dict:
    """Lower bounds of the rate any metric proves for the T-NMPC's own ancillary law
    (control_nodes.tube_certificate.frozen_spectral_radius): on the box at ±10 % and over the
    region the T-NMPC is in charge of (its certified |θ1|, |θ̇0| and |θ̇1| bounds, every
    command within the torque limit) at ±10 %."""
    config = load_tnmpc_config(plant)
    ts, delay = config.nmpc.sample_time_s, plant.lockstep_command_delay_s
    ancillary = design_ancillary_gain(plant, config.grid, ts, config.q_lqr, config.r_lqr,
                                      config.input_budget_nm, config.design_margin)
    region = CertifiedRegion.of(config)
    in_charge = CertifiedBox(region.theta1_abs_rad[1], region.dtheta0_abs_rad_s[1],
                             region.dtheta1_abs_rad_s[1], config.torque_limit_nm,
                             BOX.mass_spread)
    out = {}
    for name, box, counts in (("box", BOX, GRID_COUNTS),
                              ("in_charge_region", in_charge, REGION_COUNTS)):
        radius, where = frozen_spectral_radius(plant, box, counts, ts, delay, ancillary.gain)
        out[name] = {"box_half": box.half_widths().tolist(), "grid_counts": list(counts),
                     "largest_frozen_spectral_radius": radius, "at_xi": where.tolist()}
    return out


def _tube_rpi(plant: PlantParams, row: dict) -> dict:
    """The issue's export form for one row's exact-state set (the module docstring's claim)."""
    e = row["invariant_sets"]["exact"]
    return {"sample_time_s": load_tnmpc_config(plant).nmpc.sample_time_s,
            "command_delay_s": plant.lockstep_command_delay_s,
            "state_order": ["e_theta1", "e_dtheta0", "e_dtheta1", "previous_ancillary_nm"],
            "mass_scale": row["mass_scale"],
            "nominal_box_half": [None, *e["nominal_box_half"]],
            "nominal_input_abs_nm": e["nominal_input_nm"],
            "estimate_error_half": [0.0, 0.0, 0.0, 0.0],
            "set": {"P": row["P"], "level": e["level"]},
            "gains": [{"theta1_abs_rad": 0.0, "gain": row["gain"]}],
            "scheduled_on": "none",
            "ancillary_limit_nm": e["ancillary_limit_nm"],
            "input_limit_nm": BOX.input_nm,
            "contraction": row["proven_rate"]}


def _terminal_set(rows: list[dict]) -> dict | None:
    """X_f of the widest proven mass box (it holds the nominal's σ = 1): invariant for the
    nonlinear nominal under its terminal law (control_nodes.tube_certificate.terminal_level)."""
    proven = [r for r in rows if r["proven_rate"] < 1.0]
    if not proven:
        return None
    row = max(proven, key=lambda r: r["mass_scale"][1])
    return {"state_order": ["theta1", "dtheta0", "dtheta1", "previous_command_nm"],
            "set": {"P": row["P"], "level": row["terminal_level"]},
            "gain": row["gain"], "input_limit_nm": BOX.input_nm,
            "contraction": row["proven_rate"],
            "claim": "x = (z, v_prev) with x'Px <= level: x+ = (G_1(z, v_prev, K x), K x) has "
                     "x+'Px+ <= contraction^2 x'Px, and |K x| <= input_limit_nm"}


def export_record(plant: PlantParams, rows: list[dict], eta: np.ndarray) -> dict:
    """Every row's proof, and ``tube_rpi``: the widest mass box whose exact-state set is not
    empty (None if none is)."""
    kept = [r for r in rows if r["invariant_sets"]["exact"] is not None
            and r["invariant_sets"]["exact"]["non_empty"]]
    widest = max(kept, key=lambda r: r["mass_scale"][1], default=None)
    return {"claim": "for every z in the nominal box, |v|, |v_prev| within the nominal input "
                     "bound, x = (e, alpha) in E, the pendulum's mass and inertia scales in "
                     "mass_scale: x+ = (G_s(z + e, v_prev + alpha, v + K x) - G_1(z, v_prev, "
                     "v), K x) is in E, G the plant over one sample with the previous command "
                     "for command_delay_s (theta0 enters nothing and is left out)",
            "box": {"theta1_abs_rad": BOX.theta1_rad, "dtheta0_abs_rad_s": BOX.dtheta0_rad_s,
                    "dtheta1_abs_rad_s": BOX.dtheta1_rad_s, "input_abs_nm": BOX.input_nm},
            "grid_counts": list(GRID_COUNTS),
            "rigs_estimate_error_half": eta.tolist(),
            "rows": rows,
            "tube_rpi": None if widest is None else _tube_rpi(plant, widest),
            "terminal_set": _terminal_set(rows)}


def estimate_error_fraction(found: dict, eta: np.ndarray, steps: int = 20) -> float:
    """The largest fraction of the estimate's error box ``eta`` with a non-empty tube
    (bisection; 0 if even the exact state gives none)."""
    lo, hi = 0.0, 1.0
    exact = widest_tube(found, np.zeros(3))
    if exact is None or not exact.non_empty:
        return 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if widest_tube(found, mid * eta).non_empty else (lo, mid)
    return lo


def tube_certificate_report(plant: PlantParams, out: Path | None = None,
                            show=lambda _: None) -> tuple[int, str]:
    """(exit code, text): 1 if the contraction is not proven at ρ ≤ PROVEN_LIMIT on the box at
    ±10 %."""
    eta = np.asarray(load_tnmpc_config(plant).estimate_half, dtype=float)[1:]
    lines = [f"Box: |theta1| <= {BOX.theta1_rad} rad, |dtheta0| <= {BOX.dtheta0_rad_s} rad/s, "
             f"|dtheta1| <= {BOX.dtheta1_rad_s} rad/s, every command |u| <= {BOX.input_nm} N*m "
             f"(plant and nominal, before and after the {1000 * plant.lockstep_command_delay_s:g}"
             f" ms delay); grid " + " x ".join(map(str, GRID_COUNTS)) + " on theta1, dtheta0, "
             "dtheta1, the two commands, mass, inertia. Error x = (e_theta1, e_dtheta0, "
             "e_dtheta1, alpha), alpha the previous ancillary command; u_co = K x.", "",
             "| pendulum mass and inertia | proven rho | K (N*m per rad, rad/s, rad/s, N*m) | "
             "E half-widths, no estimate error | nominal box left | E half-widths, the "
             "rig's estimate error | nominal box left | largest fraction of the estimate error "
             "with a tube |", "|---|---|---|---|---|---|---|---|"]
    record, code = [], 0
    for spread in SPREADS:
        show(f"mass and inertia x [{1 - spread:g}, {1 + spread:g}] ...")
        box = replace(BOX, mass_spread=spread)
        found = certify_box(plant, box, show=show)
        if found is None:
            lines.append(f"| x [{1 - spread:g}, {1 + spread:g}] | no metric found | | | | | | |")
            code = code or int(spread == BOX.mass_spread)
            continue
        if spread == BOX.mass_spread and found["rate"] > PROVEN_LIMIT:
            code = 1
        cells = []
        sets = {}
        for name, error in (("exact", np.zeros(3)), ("estimate", eta)):
            e = widest_tube(found, error)
            sets[name] = e
            if e is None:
                cells += ["rho >= 1", "-"]
                continue
            left = np.r_[e.nominal_box_half, e.nominal_input_nm]
            cells += [", ".join(f"{v:.3g}" for v in e.half_widths),
                      ("empty: " if not e.non_empty else "") + ", ".join(f"{v:.3g}" for v in left)]
        fraction = estimate_error_fraction(found, eta)
        lines.append(f"| x [{1 - spread:g}, {1 + spread:g}] | {found['rate']:.4f} | "
                     + ", ".join(f"{v:.3g}" for v in found["gain"]) + " | " + " | ".join(cells)
                     + f" | {fraction:.3g} |")
        record.append({"mass_scale": [1 - spread, 1 + spread], "proven_rate": found["rate"],
                       "metric_target": found["target"], "gain": found["gain"].tolist(),
                       "estimate_error_fraction_with_a_tube": fraction,
                       "P": found["P"].tolist(),
                       "remainder": found["enclosures"].remainder.tolist(),
                       "terminal_level": terminal_level(found["enclosures"], found["P"],
                                                        found["gain"]),
                       "invariant_sets": {name: None if e is None else {
                           "level": e.level, "disturbance": e.disturbance,
                           "half_widths": e.half_widths.tolist(),
                           "ancillary_limit_nm": e.ancillary_limit_nm,
                           "nominal_box_half": e.nominal_box_half.tolist(),
                           "nominal_input_nm": e.nominal_input_nm, "non_empty": e.non_empty}
                           for name, e in sets.items()}})
    lines += ["", "E's half-widths on (e_theta1 rad, e_dtheta0 rad/s, e_dtheta1 rad/s, alpha "
              "N*m); nominal box left: where the nominal may be (theta1, dtheta0, dtheta1) and "
              "its command bound, the smaller of the box it is kept in (a fraction of the "
              "proof's, 1 down to 1/64, the one with the most room: its mass mismatch bounds "
              "E) and the box minus E, the command minus the ancillary's reach; empty where any "
              "is <= 0. The rig's estimate "
              "error: " + ", ".join(f"{v:g}" for v in eta) + " (theta1 rad, dtheta0, dtheta1 "
              "rad/s).",
              "Proven: the contraction rho of every row, for the nonlinear model over the box "
              "(interval enclosures, nothing sampled). Measured: nothing. The gain is not the one "
              "the T-NMPC applies."]
    applied = applied_law_bounds(plant)
    box_bound = applied["box"]["largest_frozen_spectral_radius"]
    region_bound = applied["in_charge_region"]["largest_frozen_spectral_radius"]
    lines.append(
        "The T-NMPC's own ancillary law (u_co = K(|theta1|) e from the LMI, e with the arm "
        "angle's error, the delay acting on its previous output): the largest spectral radius "
        f"of its frozen closed loops is {box_bound:.4f} over the box at x [0.9, 1.1] and "
        f"{region_bound:.3f} over the region it is in charge of (|theta1| <= "
        f"{applied['in_charge_region']['box_half'][0]:g} rad, |dtheta0| <= "
        f"{applied['in_charge_region']['box_half'][1]:g}, |dtheta1| <= "
        f"{applied['in_charge_region']['box_half'][2]:g} rad/s, |u| <= "
        f"{applied['in_charge_region']['box_half'][3]:g} N*m). Every metric's proven rate for "
        "that law is at least that: rho <= 0.99 is "
        + ("out of reach" if box_bound > PROVEN_LIMIT else "not excluded") + " on the box, and "
        + ("no metric contracts it over the region." if region_bound >= 1.0
           else "a contraction over the region is not excluded."))
    terminal = _terminal_set(record)
    if terminal is not None:
        p_inv = np.linalg.inv(np.array(terminal["set"]["P"]))
        half = np.sqrt(terminal["set"]["level"] * np.diag(p_inv))
        lines.append("Terminal set X_f = {x'Px <= level} under v = K x, x = (theta1, dtheta0, "
                     "dtheta1, previous command), invariant for the nonlinear nominal (proven "
                     "by the same rho): half-widths " + ", ".join(f"{v:.3g}" for v in half)
                     + ".")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({**export_record(plant, record, eta),
                                   "applied_law_lower_bounds": applied}, indent=1))
        lines.append(f"wrote {out}")
    return code, "\n".join(lines)
