plant:
  ros__parameters:
    lockstep_timeout_s: 2.0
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
    degraded_theta1_std_rad: 0.05
    degraded_rate_std_rad_s: 0.5
    wait_for_sensors_s: 0.5
    clock_grace_s: 0.005
swing_up:
  ros__parameters:
    controller: fuzzy
tnmpc:
  ros__parameters:
    reference: upright
    reference_amplitude_deg: 30.0
    reference_period_s: 4.0
lmpc:
  ros__parameters:
    reference: upright
    reference_amplitude_deg: 30.0
    reference_period_s: 4.0
supervisor:
  ros__parameters:
    catch_angle_rad: 0.5235987755982988
    catch_rate_rad_s: 3.0
    release_angle_rad: 0.7
    saturation_limit_nm: 9.9
    saturation_time_s: 0.3
    proposal_timeout_s: 0.5
    estimate_timeout_s: 0.5
    watchdog_period_s: 0.02
    stabilizer: tnmpc
recorder:
  ros__parameters:
    chunk_size_bytes: 131072
    output: /tmp/ref/bag
    sim_time: true
