description: "6.1 swing-up from rest (theta1 = -180 deg), then balance"
duration_s: 12.0
initial_state: [0.0, -3.141592653589793, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes: []
seed: 1
