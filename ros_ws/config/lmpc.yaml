# The linear MPC baseline as the paper builds it (section 4.4, Fig. 8): a cascade of an
# unconstrained incremental MPC on the pendulum (augmented model (28), explicit gains (29)-(33),
# output y = theta1) and a loop on the arm, at the T-NMPC's sample time. Read by
# control_nodes.lmpc. `furuta lmpc-design` prints the eigenvalues behind the choices below.
#
# N = 10 and Gamma = 0.8 (per (N*m)^2, on its rig) are the paper's and are kept. The paper's arm
# loop is proportional; with y = theta1 the inner loop leaves two eigenvalues at 1 (the arm angle
# and the torque integrator, which Theta1(s)'s zero at s = 0 hides from the MPC), and no
# proportional gain moves both inside the unit circle. A derivative term is the smallest addition
# that does: u = u_mpc + K_p (theta0_ref - theta0) + K_d (dtheta0_ref - dtheta0). K_p and K_d were
# chosen by this rule on the paper's rig: of the stabilising pairs on the grid K_p in {-1, -2, -3,
# -4, -6, -8} N*m/rad, K_d in {-0.3, -0.6, -0.8, -1, -1.5} N*m*s/rad, the one that survives the
# largest push at rest on the model (as the T-NMPC's weights were tuned on its closed loop). Every
# magnitude is written as a fraction of the rig file's u_max, as tnmpc.yaml's, so another rig gets
# the same design in its own units (`furuta lmpc-design --plant NAME` prints its eigenvalues). The
# two-output variant (y = [theta0, theta1], Ts = 40 ms) is lmpc_two_output.yaml, a labelled extra.
lmpc:
  structure: cascade
  sample_time_s: 0.01
  horizon: 10
  gamma_normalised: 80.0          # Γ on (Δu / u_max)^2: the paper's 0.8 per (N*m)^2 on its rig
  output_units: deg
  output_weights: [0.0, 1.0]      # the cascade's MPC sees theta1 only
  arm_gain_per_rad: -0.1          # K_p = this x u_max per rad (-1 N*m/rad on the paper's rig)
  arm_damping_s_per_rad: -0.03    # K_d = this x u_max s/rad (-0.3 N*m*s/rad there)
  torque_limit_fraction: 1.0      # of the rig's u_max
