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
estimator:
  ros__parameters:
    degraded_theta1_std_rad: 0.05
    degraded_rate_std_rad_s: 0.5
    use_sim_time: true
swing_up:
  ros__parameters:
    controller: fuzzy
    use_sim_time: true
tnmpc:
  ros__parameters:
    reference: upright
    reference_amplitude_deg: 30.0
    reference_period_s: 4.0
    use_sim_time: true
lmpc:
  ros__parameters:
    reference: upright
    reference_amplitude_deg: 30.0
    reference_period_s: 4.0
    use_sim_time: true
supervisor:
  ros__parameters:
    catch_angle_rad: 0.5235987755982988
    catch_rate_rad_s: 3.0
    release_angle_rad: 0.7
    saturation_limit_nm: 9.9
    saturation_time_s: 0.3
    proposal_timeout_s: 0.5
    estimate_timeout_s: 0.5
    stabilizer: tnmpc
    use_sim_time: true
recorder:
  ros__parameters:
    chunk_size_bytes: 131072
    output: bags/reference/bag
    use_sim_time: true
