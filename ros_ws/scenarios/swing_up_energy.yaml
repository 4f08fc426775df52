description: "Beyond the paper: the energy-based swing-up (Astrom-Furuta) from rest, then T-NMPC balance"
duration_s: 12.0
initial_state: [0.0, -3.141592653589793, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes: []
seed: 1
parameters:
  swing_up: {controller: energy}
