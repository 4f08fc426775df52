"""The weights' rule (ros_ws.studies.pareto): what it admits and picks, and that the shipped
T-NMPC design meets it on the model."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ros_ws.studies.pareto import (
    PushResponse,
    admissible,
    file_design,
    pick,
    robust_response,
    scaled_weights,
    travel_limit,
    weight_designs,
)


def _row(e, travel, kept=True, violations=0, twice=True, energy=1.0):
    return {"design": {"e": e}, "response": asdict(PushResponse(e, 1.0, travel, energy,
                                                                violations, kept, twice))}


def test_the_rule_picks_the_smallest_deviation_among_the_admissible():
    rows = [_row(0.05, 4.0), _row(0.06, 3.0, twice=False), _row(0.07, 3.0, violations=2),
            _row(0.08, 3.0, kept=False), _row(0.10, 3.0, energy=2.0), _row(0.10, 2.0)]
    assert pick(rows, np.pi)["design"] == {"e": 0.10} and \
        pick(rows, np.pi)["response"]["input_energy"] == 1.0      # ties: the smaller energy
    assert pick(rows, 5.0)["design"] == {"e": 0.05}                # no travel limit to speak of
    assert pick(rows[1:4], np.pi) is None                          # none admissible


def test_the_default_grid_holds_the_files_design_and_the_rate_axis_scales_dtheta1(plant_params):
    """The table falls back on the file's design where none is admissible: the default grid
    must hold it. A pendulum-rate scale multiplies θ̇1's weight alone."""
    from control_nodes.tnmpc import load_tnmpc_config

    assert file_design("tnmpc", plant_params) in weight_designs()
    design = {"arm_weight_scale": 0.01, "input_weight_scale": 0.1,
              "pendulum_rate_weight_scale": 4.0}
    assert design in weight_designs((1.0, 4.0)) and design not in weight_designs()
    weights, r = scaled_weights((5.0, 200.0, 0.5, 5.0), 0.01, design)
    assert np.allclose(weights, (0.05, 200.0, 0.005, 20.0)) and np.isclose(r, 0.001)
    w, _ = scaled_weights((5.0, 200.0, 0.5, 5.0), 0.01, file_design("tnmpc", plant_params))
    assert np.allclose(w, load_tnmpc_config(plant_params).nmpc.state_weights)


def test_the_shipped_tnmpc_meets_the_rule(plant_params):
    from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
    from ros_ws.studies.push_margins import Stabiliser

    config = load_tnmpc_config(plant_params)
    c = TubeNmpc(plant_params, config)
    stab = Stabiliser("tnmpc", c.reset, lambda t, z: c.step(t, z).u, c.ts)
    r = robust_response(stab, plant_params, config.estimate_half, float(config.state_limits[2]))
    print(f"\n{r}")
    assert admissible(r, travel_limit(plant_params)), r
