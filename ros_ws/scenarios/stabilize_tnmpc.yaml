description: "6.2 robustness: balance for 10 s, push on the pendulum top at t = 5 s (tnmpc)"
duration_s: 10.0
initial_state: [0.0, 0.0, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes:
  - {time_s: 5.0, force_scale: 1.0, duration_s: 0.1}    # x the rig's disturbance.push_force_n
seed: 4
