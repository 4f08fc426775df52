description: "6.1 swing-up, then at t = 30 s a push that stays inside the zone: no re-activation"
duration_s: 34.0
initial_state: [0.0, -3.141592653589793, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes:
  - {time_s: 30.0, force_scale: 0.6667, duration_s: 0.1}    # 0.4 N on the paper's rig
seed: 2
