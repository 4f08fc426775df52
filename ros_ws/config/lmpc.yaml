# The linear MPC baseline as the paper builds it (section 4.4, Fig. 8): a cascade of an
# unconstrained incremental MPC on the pendulum (augmented model (28), explicit gains (29)-(33),
# output y = theta1) and a loop on the arm, at the T-NMPC's sample time. Read by
# control_nodes.lmpc. `furuta lmpc-design` prints the eigenvalues behind the choices below.
#
# N = 10 and Gamma = 0.8 are the paper's and are kept. The paper's arm loop is proportional;
# with y = theta1 the inner loop leaves two eigenvalues at 1 (the arm angle and the torque
# integrator, which Theta1(s)'s zero at s = 0 hides from the MPC), and no proportional gain
# moves both inside the unit circle. A derivative term is the smallest addition that does:
# u = u_mpc + K_p (theta0_ref - theta0) + K_d (dtheta0_ref - dtheta0). K_p and K_d were chosen
# by this rule: of the stabilising pairs on the grid K_p in {-1, -2, -3, -4, -6, -8},
# K_d in {-0.3, -0.6, -0.8, -1, -1.5}, the one that survives the largest push at rest on the
# model (as the T-NMPC's weights were tuned on its closed loop).
# The two-output variant (y = [theta0, theta1], Ts = 40 ms) is lmpc_two_output.yaml, a
# labelled extra.
lmpc:
  structure: cascade
  sample_time_s: 0.01
  horizon: 10
  gamma: 0.8
  output_units: deg
  output_weights: [0.0, 1.0]      # the cascade's MPC sees theta1 only
  arm_gain_nm_per_rad: -1.0
  arm_damping_nms: -0.3
  torque_limit_nm: 10.0
