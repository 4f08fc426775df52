"""``furuta certify --json FILE``: the T-NMPC's certificate for the configuration a run would use
(plant file, T-NMPC file, the supervisor's zone from graph.yaml over its defaults), written as
data and re-checked from that data (control_nodes.certificate). Exit 1 if it does not hold."""
from __future__ import annotations

import json
from pathlib import Path

from control_nodes.ancillary_gain import design_ancillary_gain
from control_nodes.certificate import applied_gain_margins, certificate_record, check
from control_nodes.supervisor import SupervisorSettings
from control_nodes.tnmpc import CertifiedRegion, derive_tube_sets, load_tnmpc_config
from interfaces.paths import PLANT_FILE, TNMPC_FILE
from interfaces.plant_params import load_plant_params
from ros_ws.graph.nodes import configured_settings


def certify(out: Path | None, plant_file: Path = PLANT_FILE,
            tnmpc_file: Path = TNMPC_FILE) -> tuple[int, str]:
    """(exit code, what it printed): 1 if the certificate does not hold."""
    lines: list[str] = []
    say = lines.append
    plant = load_plant_params(plant_file)
    config = load_tnmpc_config(plant, tnmpc_file)
    ancillary = design_ancillary_gain(plant, config.grid, config.nmpc.sample_time_s,
                                      config.q_lqr, config.r_lqr, config.input_budget_nm,
                                      config.design_margin)
    sets = derive_tube_sets(plant, config, ancillary)
    zone = CertifiedRegion.of(config).resolve(configured_settings(SupervisorSettings,
                                                                  "supervisor"))
    record = certificate_record(config, ancillary, sets, zone.catch_angle_rad,
                                zone.catch_rate_rad_s, zone.release_angle_rad,
                                zone.release_rate_rad_s)
    problems = check(record)
    margins = applied_gain_margins(record)
    worst = min(m[2] for m in margins)
    region = record["region"]
    say(f"region in charge: |theta1| in {region['theta1_abs_rad']} rad, |dtheta0| in "
          f"{region['dtheta0_abs_rad_s']} rad/s, |dtheta1| in {region['dtheta1_abs_rad_s']} "
          f"rad/s, mass scale in {region['mass_scale']}")
    say("scope: (15) is proven for the vertex models, linearised at rest at the |theta1| "
        "grid and mass scales above; it is not a bound for the nonlinear plant at the "
        "region's rates (docs/design.md, 'What the certificate proves')")
    say(f"condition (15): {len(margins)} (applied gain, vertex) pairs over "
          f"{len(record['applied_gains'])} sampled gains, smallest margin {worst:.3e}")
    say(f"catch zone |theta1| <= {zone.catch_angle_rad:.4f} rad, |dtheta1| <= "
          f"{zone.catch_rate_rad_s} rad/s; release beyond {zone.release_angle_rad} rad or "
          f"{zone.release_rate_rad_s} rad/s")
    say(f"tube: D box {[round(v, 4) for v in record['tube']['d_half']]}, "
          f"V = {record['tube']['v_nm']:.3f} N*m")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(record, indent=1))
        say(f"wrote {out}")
    for p in problems:
        say(f"DOES NOT HOLD: {p}")
    text = "\n".join(lines)
    print(text)
    return (1 if problems else 0), text
