"""The T-NMPC's certificate as data: what condition (15) rests on, written so that anyone can
re-check it without this code (``furuta certify --json FILE``), and the re-check itself.

The record holds P, the vertex models A (L×4×4) and B (L×4×1) with their parameters, the Q and R
of (15), the gains the controller applies sampled finely over the scheduling grid, the region
the certificate covers, the supervisor's catch zone and release angle. ``check`` verifies from
the record alone that

* (15), P − (A + BK)ᵀ P (A + BK) − Q − KᵀRK ⪰ 0, holds for every sampled applied gain K at
  every vertex of the cell it is applied in (the vertices whose |θ1| brackets it, both grid
  neighbours where it sits on a grid point, every mass), and
* the supervisor hands over and keeps the T-NMPC in charge inside the region only.

Between the samples (15) holds by concavity of its margin in K (control_nodes.ancillary_gain).
"""
from __future__ import annotations

import numpy as np

from control_nodes.ancillary_gain import AncillaryGain, condition_15_margin
from control_nodes.tnmpc import CertifiedRegion, TnmpcConfig, TubeSets

SAMPLES_PER_CELL = 20


def certificate_record(config: TnmpcConfig, ancillary: AncillaryGain, sets: TubeSets,
                       catch_angle_rad: float, catch_rate_rad_s: float,
                       release_angle_rad: float, release_rate_rad_s: float,
                       samples_per_cell: int = SAMPLES_PER_CELL) -> dict:
    grid = ancillary.grid.pendulum_angle_rad
    thetas = np.unique(np.concatenate([np.linspace(a, b, samples_per_cell + 1)
                                       for a, b in zip(grid, grid[1:])]))
    region = CertifiedRegion.of(config)
    return {
        "condition": "(15): P - (A + B K)' P (A + B K) - Q - K' R K is positive semidefinite "
                     "for every applied gain K at every vertex (A, B) of its cell",
        "scope": "the vertex models, linearised at rest; not a bound for the nonlinear plant "
                 "at the region's rates",
        "P": ancillary.p.tolist(),
        "A": [a.tolist() for a, _ in ancillary.vertices],
        "B": [b.tolist() for _, b in ancillary.vertices],
        "vertices": [{"theta1_abs_rad": t, "mass_scale": m, "linearised_at": "rest"}
                     for t, m in ancillary.grid.vertices()],
        "Q": config.q_lqr.tolist(),
        "R": config.r_lqr.tolist(),
        "sample_time_s": config.nmpc.sample_time_s,
        "scheduling_grid_theta1_abs_rad": list(grid),
        "grid_gains": ancillary.grid_gains.tolist(),
        "applied_gains": [{"theta1_abs_rad": float(t), "gain": ancillary.gain(t).tolist()}
                          for t in thetas],
        "region": {"theta1_abs_rad": list(region.theta1_abs_rad),
                   "dtheta0_abs_rad_s": list(region.dtheta0_abs_rad_s),
                   "dtheta1_abs_rad_s": list(region.dtheta1_abs_rad_s),
                   "mass_scale": list(region.mass_scale)},
        "catch_zone": {"theta1_abs_rad": catch_angle_rad, "dtheta1_abs_rad_s": catch_rate_rad_s},
        "release_theta1_abs_rad": release_angle_rad,
        "release_dtheta1_abs_rad_s": release_rate_rad_s,
        "tube": {"w_half": sets.w_half.tolist(), "d_half": sets.d_half.tolist(),
                 "gain_support_nm": sets.gain_support_nm.tolist(), "v_nm": sets.v_nm,
                 "limit_half": sets.limit_half.tolist()},
    }


def bracketing_vertices(record: dict, theta1_abs_rad: float) -> list[int]:
    """Indices of the vertices of the cell(s) an applied gain at |θ1| is used in."""
    grid = record["scheduling_grid_theta1_abs_rad"]
    below = [g for g in grid if g <= theta1_abs_rad]
    above = [g for g in grid if g >= theta1_abs_rad]
    lo = below[-1] if below else grid[0]
    hi = above[0] if above else grid[-1]
    if lo == hi:                      # on a grid point: the cells on both sides
        i = grid.index(lo)
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    return [i for i, v in enumerate(record["vertices"]) if lo <= v["theta1_abs_rad"] <= hi]


def applied_gain_margins(record: dict) -> list[tuple[float, int, float]]:
    """(|θ1|, vertex index, margin of (15)) for every applied gain and bracketing vertex."""
    p, q, r = (np.array(record[k], dtype=float) for k in ("P", "Q", "R"))
    out = []
    for item in record["applied_gains"]:
        gain = np.array(item["gain"], dtype=float)
        for v in bracketing_vertices(record, item["theta1_abs_rad"]):
            a, b = np.array(record["A"][v]), np.array(record["B"][v])
            out.append((item["theta1_abs_rad"], v,
                        condition_15_margin(p, a, b, gain, q, float(r.ravel()[0]))))
    return out


def check(record: dict) -> list[str]:
    """What is wrong with the certificate ([] if it holds)."""
    problems = []
    p = np.array(record["P"], dtype=float)
    if not np.allclose(p, p.T, rtol=0.0, atol=1e-9 * np.abs(p).max()):
        problems.append("P is not symmetric")
    if np.linalg.eigvalsh(0.5 * (p + p.T)).min() <= 0.0:
        problems.append(f"P is not positive definite (smallest eigenvalue "
                        f"{np.linalg.eigvalsh(0.5 * (p + p.T)).min():.3e}): (15) then bounds "
                        "nothing")
    worst = min(applied_gain_margins(record), key=lambda x: x[2])
    if worst[2] < 0.0:
        problems.append(f"(15) fails for the gain applied at |theta1| = {worst[0]:.4f} rad at "
                        f"vertex {record['vertices'][worst[1]]}: margin {worst[2]:.3e}")
    gains = record["applied_gains"]
    sampled = (gains[0]["theta1_abs_rad"], gains[-1]["theta1_abs_rad"])
    region = record["region"]
    if sampled[0] > region["theta1_abs_rad"][0] or sampled[1] < region["theta1_abs_rad"][1]:
        problems.append(f"the applied gains are sampled over |theta1| in {list(sampled)}, not "
                        f"over the region's {region['theta1_abs_rad']}")
    zone = CertifiedRegion(tuple(region["theta1_abs_rad"]), tuple(region["dtheta0_abs_rad_s"]),
                           tuple(region["dtheta1_abs_rad_s"]), tuple(region["mass_scale"]))
    why = zone.admits_catch_zone(record["catch_zone"]["theta1_abs_rad"],
                                 record["catch_zone"]["dtheta1_abs_rad_s"],
                                 record["release_theta1_abs_rad"],
                                 record["release_dtheta1_abs_rad_s"])
    if why:
        problems.append(why)
    return problems
