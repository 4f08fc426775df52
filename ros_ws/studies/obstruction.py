"""``furuta model obstruction``: the proof that no fixed quadratic metric and no gains contract
every linearisation of the region the T-NMPC is in charge of by ρ per sample
(control_nodes.certificate_limit), written as data (``docs/certificate/``) and re-checked.

The region is the paper rig's (plant.yaml) as the shipped tnmpc.yaml bounds it; ``--table`` adds
the largest excluded rate on smaller boxes of the same rig, both sides of each bracket found
and checked (a certificate below, a metric with its gains above)."""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from control_nodes.certificate_limit import (
    DEFAULT_RHO,
    PROVEN_MARGIN,
    SUBSTEPS,
    JacobianGrid,
    applied_gain_rates,
    best_rates,
    certificate_record,
    find_certificate,
    find_metric,
    in_charge_grid,
    jacobian_tolerance,
    jacobians,
    rate_bracket,
    verify,
)
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from interfaces.plant_params import load_plant_params
from ros_ws.graph import progress

BOXES = ("full", "nominal")       # the in-charge region at ±10 % mass and inertia, at nominal
CERTIFICATE_DIR = Path("docs/certificate")
# Smaller boxes of the paper rig for --table: (|θ1|, |θ̇0|, |θ̇1|, |u|), spread, grid counts.
TABLE_BOXES = (
    ((0.0, 0.0, 0.0, 0.0), 0.0, (1, 1, 1, 1)),
    ((0.0, 0.0, 0.0, 0.0), 0.1, (1, 1, 1, 1)),
    ((0.1, 1.0, 1.0, 1.0), 0.1, (3, 3, 3, 3)),
    ((0.2, 2.0, 2.0, 2.0), 0.1, (3, 3, 3, 3)),
    ((0.35, 3.0, 3.0, 2.0), 0.0, (4, 5, 5, 5)),
    ((0.35, 3.0, 3.0, 2.0), 0.1, (4, 5, 5, 5)),
    ((0.75, 0.0, 0.0, 0.0), 0.0, (6, 1, 1, 1)),
    ((0.52, 0.0, 0.0, 10.0), 0.0, (4, 1, 1, 5)),
    ((0.52, 15.0, 0.0, 0.0), 0.0, (4, 5, 1, 1)),
)


def default_out(box: str, arm_angle: bool) -> Path:
    return CERTIFICATE_DIR / f"obstruction-{box}{'-arm-angle' if arm_angle else ''}.json"


def region_grid(box: str = "full") -> tuple[JacobianGrid, float]:
    """(the grid over the paper rig's in-charge region, the T-NMPC's sample time)."""
    if box not in BOXES:
        raise ValueError(f"unknown box '{box}' (known: {', '.join(BOXES)})")
    plant = load_plant_params()
    config = load_tnmpc_config(plant)
    grid = in_charge_grid(CertifiedRegion.of(config), config.torque_limit_nm)
    if box == "nominal":
        grid = replace(grid, mass_inertia_spread=0.0)
    return grid, config.nmpc.sample_time_s


def describe(grid: JacobianGrid) -> str:
    c = grid.counts
    spread = grid.mass_inertia_spread
    mass = (f"pendulum mass and inertia x {{{1 - spread:g}, {1 + spread:g}}} each" if spread
            else "nominal pendulum")
    return (f"theta1 in [0, {grid.theta1_max_rad:g}] rad ({c[0]}), |dtheta0| <= "
            f"{grid.dtheta0_max_rad_s:g} rad/s ({c[1]}), |dtheta1| <= {grid.dtheta1_max_rad_s:g} "
            f"rad/s ({c[2]}), |u| <= {grid.torque_max_nm:g} N*m ({c[3]}); {mass}")


def _point(p: np.ndarray) -> str:
    return (f"theta1 {p[0]:g}, dtheta0 {p[1]:g}, dtheta1 {p[2]:g}, u {p[3]:g}, mass x{p[4]:g}, "
            f"inertia x{p[5]:g}")


def obstruction(box: str = "full", rho: float | None = None, arm_angle: bool = False,
                out: Path | None = None, table: bool = False,
                show: Callable[..., None] = progress.show) -> tuple[int, str]:
    """(exit code, what it printed): 1 if no certificate holds at rho."""

    def step(text: str, last: bool = False) -> None:
        show(f"obstruction: {text}".ljust(48), last=last)      # padded: redrawn in place

    start, cpu = time.monotonic(), time.process_time()
    lines: list[str] = []
    say = lines.append
    rho = DEFAULT_RHO[arm_angle] if rho is None else rho
    plant = load_plant_params()
    grid, ts = region_grid(box)
    states = "theta0, theta1, dtheta0, dtheta1" if arm_angle else "theta1, dtheta0, dtheta1"
    step("Jacobians")
    jac = jacobians(plant, grid, ts, arm_angle)
    say(f"grid ({box}): {describe(grid)}: {len(jac)} Jacobians of the {ts * 1e3:g} ms map "
        f"(error states {states}; {SUBSTEPS} RK4 substeps; theta1 >= 0: the mirror points "
        f"have the same Jacobians)")
    step(f"certificate at rho {rho:g}")
    cert = find_certificate(jac, grid, rho, ts, arm_angle)
    code = 0
    if cert is None:
        code = 1
        step(f"metric at rho {rho:g}", last=True)
        w = find_metric(jac, rho)
        say(f"NO CERTIFICATE at rho = {rho:g}" + (
            f": a metric exists, its best gains reach rho = {best_rates(jac, w).max():.5f}"
            if w is not None else " (and no metric was found either)"))
    else:
        margin = verify(jac, cert, rho)
        step("checks", last=True)
        finer = jacobians(plant, grid, ts, arm_angle, 2 * SUBSTEPS)
        sub, fine = jac.take(cert.indices), finer.take(cert.indices)
        weights = np.trace(cert.m, axis1=1, axis2=2)
        weights = weights / weights.sum()
        say(f"certificate at rho = {rho:g}: {len(cert.indices)} of the {len(jac)} Jacobians "
            f"carry it; margin lambda_min(S) / sum tr Z = {margin:.3e} (proven above "
            f"{PROVEN_MARGIN:g})")
        say(f"  it holds for any error up to {jacobian_tolerance(jac, cert, rho):.1e} in each "
            f"A_i; with {2 * SUBSTEPS} substeps the Jacobians differ by "
            f"{np.abs(fine.a - sub.a).max():.1e} (A) and {np.abs(fine.b - sub.b).max():.1e} (B), "
            f"and it holds on those (margin {verify(finer, cert, rho):.3e})")
        points = grid.points()
        for i, weight in sorted(zip(cert.indices, weights), key=lambda x: -x[1]):
            say(f"  weight {weight:.3f} at {_point(points[i])}")
        say(f"so no metric P and no gains K_i give ||A_i + B_i K_i||_P <= {rho:g} at every "
            "grid point, whatever the ancillary law")
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(certificate_record(cert, plant, margin), indent=1) + "\n")
            say(f"wrote {out} ({out.stat().st_size / 1024:.1f} kB)")
    if table:
        lines += [""] + bracket_table(plant, ts, step)
    say(f"took {time.monotonic() - start:.1f} s ({time.process_time() - cpu:.1f} s of CPU)")
    text = "\n".join(lines)
    print(text)
    return code, text


def applied_gain():
    """K(|θ1|) of the shipped T-NMPC (its ancillary law, as it runs)."""
    from control_nodes.tnmpc import TubeNmpc

    plant = load_plant_params()
    return TubeNmpc(plant, load_tnmpc_config(plant)).ancillary.gain


def bracket_table(plant, ts: float, show: Callable[..., None]) -> list[str]:
    """The largest excluded rate per box, reduced and with theta0 (rate_bracket), and the
    largest rate the applied gains allow (applied_gain_rates)."""
    full, _ = region_grid("full")
    gain = applied_gain()
    rows = [(JacobianGrid(*box, spread, counts)) for box, spread, counts in TABLE_BOXES] + \
        [replace(full, mass_inertia_spread=0.0), full]
    out = ["The largest rate rho proven excluded on each box (a certificate verified at it), "
           "and the lowest rate a metric with its best gains was found to reach (-: none "
           "found; a bisection of 12 steps on [0, 1.6]). Box: the largest |theta1| (rad), "
           "|dtheta0|, |dtheta1| (rad/s), |u| (N*m), the points per axis, the pendulum's mass "
           "and inertia. The applied gains: the largest spectral radius of A_i + B_i K(|theta1|) "
           "over the box with the T-NMPC's own ancillary gains, a rate no norm (ellipsoid or "
           "polytope gauge) can certify below for the law that runs.", "",
           "| box | points | mass, inertia | Jacobians | reduced: excluded up to | reduced: "
           "metric reaches | with theta0: excluded up to | with theta0: metric reaches | "
           "applied gains: no norm below |",
           "|---|---|---|---|---|---|---|---|---|"]
    start = time.monotonic()
    for k, grid in enumerate(rows):
        cells = []
        for arm_angle in (False, True):
            jac = jacobians(plant, grid, ts, arm_angle)
            bracket = rate_bracket(jac, grid, ts, arm_angle)
            cells += [_rate(bracket.excluded_rho), _rate(bracket.metric_rho)]
        cells.append(_rate(float(applied_gain_rates(jac, grid.points(), gain).max())))
        show(f"table: {k + 1}/{len(rows)} boxes ({time.monotonic() - start:.0f} s)",
             last=k + 1 == len(rows))
        box = (grid.theta1_max_rad, grid.dtheta0_max_rad_s, grid.dtheta1_max_rad_s,
               grid.torque_max_nm)
        spread = grid.mass_inertia_spread
        out.append(f"| ({', '.join(f'{x:g}' for x in box)}) | "
                   f"{' x '.join(str(c) for c in grid.counts)} | "
                   f"{f'x {1 - spread:g} and {1 + spread:g}' if spread else 'nominal'} | "
                   f"{bracket.models} | " + " | ".join(cells) + " |")
    return out


def _rate(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"
