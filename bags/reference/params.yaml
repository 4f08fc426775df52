plant:
  ros__parameters:
    initial_state:
    - 0.0
    - -3.141592653589793
    - 0.0
    - 0.0
    duration_s: 6.0
    seed: 1
    lockstep: true
    autostart: false
    push_frame: arm_link
    sensor_drop_fraction: 0.0
    sensor_nan_fraction: 0.0
    command_delay_s: 0.0
    command_jitter_s: 0.0
estimator:
  ros__parameters: {}
swing_up:
  ros__parameters: {}
tnmpc:
  ros__parameters:
    reference: upright
lmpc:
  ros__parameters:
    reference: upright
supervisor:
  ros__parameters:
    stabilizer: tnmpc
recorder:
  ros__parameters:
    output: bags/reference/bag
    sim_time: true
