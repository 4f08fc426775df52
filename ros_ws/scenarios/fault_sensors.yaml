description: "Faults: 10 % of IMU and encoder samples lost, 1 % of sensor samples with a NaN or inf field, a 200 ms sensor blackout at 4 s, a 2 +- 1 ms command delay"
duration_s: 10.0
initial_state: [0.0, 0.05, 0.0, 0.0]
stabilizer: tnmpc
reference: {type: upright}
pushes: []
seed: 7
faults:
  sensor_drop_fraction: 0.1     # IMU and encoder samples lost at random (seeded)
  sensor_nan_fraction: 0.01     # sensor samples with one field NaN or +-inf
  blackouts:                    # no sensor sample at all
    - {time_s: 4.0, duration_s: 0.2}
  command_delay_ms: 2.0         # the command for t_k takes effect at t_k + delay +- jitter
  command_jitter_ms: 1.0
parameters:                     # node parameters over ros_ws/config/graph.yaml
  supervisor: {catch_rate_rad_s: 3.0}
