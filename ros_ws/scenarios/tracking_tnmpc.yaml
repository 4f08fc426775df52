description: "6.3 tracking: theta0_ref = -30 deg cos(2 pi t / 4 s), bar upright (tnmpc)"
duration_s: 12.0
initial_state: [-0.5235987755982988, 0.0, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: arm_oscillation, amplitude_deg: 30.0, period_s: 4.0}
pushes: []
seed: 5
