description: "identification run (`furuta identify`): the bar swings freely from 0.6 rad off hanging, a chirp on the arm through its resonance, then swing-up and balance"
duration_s: 15.0
initial_state: [0.0, 2.541592653589793, 0.0, 0.0]   # theta1 = pi - 0.6 rad
stabilizer: tnmpc
reference: {type: upright}
pushes: []
seed: 1
parameters:
  swing_up: {controller: identify}
