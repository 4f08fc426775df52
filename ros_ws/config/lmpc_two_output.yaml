# A labelled extra, not the paper's baseline (that is lmpc.yaml, the cascade): one incremental
# MPC on both outputs, unconstrained, explicit gains (29)-(33).
# Read by control_nodes.lmpc.
#
# N = 10 and Gamma = 0.8 are the paper's. The paper gives no sample time: with N = 10 at
# Ts = 10 ms the horizon (0.1 s) is shorter than the unstable time constant (1/5.39 s) and the
# unconstrained, terminal-cost-free law is unstable (spectral radius 1.05); from Ts ~ 40 ms it
# is stable. Of the stable designs tried (Ts 30-80 ms, arm weight 0.1-1, rad or deg), Ts = 40 ms
# with these weights is the one that both recovers from theta1 = 0.3 rad and rides out the
# push test; the LMPC runs at 40 ms and holds its torque between samples.
# Outputs y = [theta0, theta1] as in the paper's (25), in degrees (the paper's gains are of that
# size), weighted so the pendulum angle counts more than the arm's.
lmpc:
  structure: two_output
  sample_time_s: 0.04
  horizon: 10
  gamma_normalised: 80.0          # Γ on (Δu / u_max)^2: the paper's 0.8 per (N*m)^2 on its rig
  output_units: deg
  output_weights: [0.3, 1.0]
  torque_limit_fraction: 1.0      # of the rig's u_max
