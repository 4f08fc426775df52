plant:
  ros__parameters:
    plant_file: paper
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
  ros__parameters:
    plant_file: paper
swing_up:
  ros__parameters:
    plant_file: paper
tnmpc:
  ros__parameters:
    plant_file: paper
    reference: upright
lmpc:
  ros__parameters:
    plant_file: paper
    reference: upright
supervisor:
  ros__parameters:
    plant_file: paper
    stabilizer: tnmpc
recorder:
  ros__parameters:
    plant_file: paper
    output: /tmp/refrun/bag
    sim_time: true
