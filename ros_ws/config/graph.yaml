# Overrides of the graph's node parameters (standard ROS 2 --params-file format). Every
# parameter's default, range and description is defined once, in the settings dataclass the
# node declares it from (see `furuta params`); write a value here only to change it. The
# launcher adds the scenario's values (initial state, duration, pushes, stabiliser, reference,
# seed, faults) and, in real-time runs, shorter wall-clock timeouts on top.
plant:
  ros__parameters: {}
estimator:
  ros__parameters: {}
swing_up:
  ros__parameters: {}
tnmpc:
  ros__parameters: {}
lmpc:
  ros__parameters: {}
supervisor:
  ros__parameters: {}
recorder:
  ros__parameters: {}
