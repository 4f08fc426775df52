description: "6.1 swing-up, then a push that throws the bar out of the zone: swing-up re-activates and recovers"
duration_s: 22.0
initial_state: [0.0, -3.141592653589793, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes:
  - {time_s: 8.0, force_scale: 5.0, duration_s: 0.1}    # 3 N on the paper's rig
seed: 3
