# Parameters of the graph's nodes (standard ROS 2 --params-file format). The launcher adds the
# scenario's values (initial state, duration, pushes, stabiliser, reference, seed) on top.
plant:
  ros__parameters:
    lockstep_timeout_s: 2.0          # wall clock: step anyway if no command came
estimator:
  ros__parameters:
    degraded_theta1_std_rad: 0.05
    degraded_rate_std_rad_s: 0.5
    wait_for_sensors_s: 0.5          # wall: longest wait for a period's samples (real time: 4 ms)
    clock_grace_s: 0.005             # wall: after /clock passed a period, its missing samples are lost
swing_up:
  ros__parameters:
    controller: fuzzy                # fuzzy (the paper's, energy-guarded), table_only, energy
tnmpc:
  ros__parameters: {}
lmpc:
  ros__parameters: {}
supervisor:
  ros__parameters:
    catch_angle_rad: 0.5235987755982988   # pi/6, the paper's zone
    catch_rate_rad_s: 3.0                 # "the pendulum has slowed"
    release_angle_rad: 0.7                # hysteresis: hand back beyond this
    saturation_limit_nm: 9.9
    saturation_time_s: 0.3
    proposal_timeout_s: 0.5               # wall clock (lockstep) for a missing proposal
    estimate_timeout_s: 0.5               # wall clock after /clock moved, for a missing estimate
                                          # (real-time runs: 10 ms and 15 ms, set by the launcher)
recorder:
  ros__parameters:
    chunk_size_bytes: 131072
