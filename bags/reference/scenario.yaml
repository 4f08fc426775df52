name: reference_run
description: 'the committed reference run (bags/reference): swing-up from rest and
  balance, 6 s'
duration_s: 6.0
initial_state:
- 0.0
- -3.141592653589793
- 0.0
- 0.0
stabilizer: tnmpc
reference:
  type: upright
pushes: []
seed: 1
source: /work/main/ros_ws/scenarios/reference_run.yaml
fallback: null
faults:
  sensor_drop_fraction: 0.0
  sensor_nan_fraction: 0.0
  blackouts: []
  command_delay_ms: 0.0
  command_jitter_ms: 0.0
  kills: []
parameters: {}
plant_file: paper
design_plant_file: null
