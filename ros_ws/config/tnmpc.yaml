# Tube-based NMPC (paper section 4): u = u_ff + u_co + u_nm. Read by control_nodes.tnmpc.
# The paper gives no sample time, horizon, weights or bounds; these are ours. Every magnitude is
# a fraction of the rig file's limits (u_max = actuator.torque_limit_nm, or a DC motor's stall
# torque; arm.rate_limit_rad_s; pendulum.rate_limit_rad_s), so one file serves every rig; the
# input weights are on the normalised input u / u_max.
nmpc:
  sample_time_s: 0.01
  horizon: 20
  integrator_substeps: 1            # RK4 steps per shooting interval
  # Q̄, R̄: the pick of `furuta study pareto` (the arm's weights and the input's scaled over a
  # grid; of the designs that keep the bar within every constraint and the arm within half a
  # turn after the 6.2 push, and within every constraint after twice that push, the smallest
  # max |e_theta1|). The LMPC and the LQR meet the same rule; where no design of a family
  # does, it keeps its own file's
  state_weights: [0.05, 200.0, 0.005, 5.0]   # Q on [theta0, theta1, dtheta0, dtheta1]
  input_weight: 0.1                 # R on (u / u_max)^2 (0.001 per (N*m)^2 on the paper's rig)
  terminal_weight: lqr              # lqr (discrete Riccati at upright) or stage (P = Q)
  terminal_set: maximal_admissible  # Z̄_N: O_inf of the LQR law in the T_inf-tightened
                                    # constraints (control_nodes.terminal_set), or none
  qp_solver: daqp                   # daqp or qrqp (CasADi conic plugins)
  slack_weight_linear: 1000.0       # exact penalty on the state-constraint slack
  slack_weight_quadratic: 10000.0

constraints:                        # the original sets Z and U (Table 1 and ours)
  torque_limit_fraction: 1.0        # |u| <= this x u_max (Table 1's 10 N*m on the paper's rig)
  arm_rate_limit_fraction: 1.0      # |dtheta0| <= this x arm.rate_limit_rad_s; theta0 itself is
                                    # a continuous joint: Table 1's [-pi, pi] is the range it is
                                    # written in, not a stop
  # |theta1| and |dtheta1| are constrained to the certified region: the grid's last angle and
  # the tube's pendulum rate bound (inside Table 1's [-pi, pi])

ancillary:                          # the LMI (17)-(18) over the scheduling grid (ancillary_gain)
  pendulum_angle_grid_rad: [0.0, 0.15, 0.3, 0.45, 0.6, 0.75]   # |theta1| (scheduled, measured):
                                          # up to past the supervisor's release angle (0.7)
  pendulum_mass_scale_range: [0.985, 1.015]   # model mismatch (not measured)
  q_lqr: [0.01, 0.2, 0.005, 0.005]        # Q of condition (15) (per sample)
  r_lqr: 1.0                              # on (u / u_max)^2
  input_budget_fraction: 0.2              # |K e| <= this x u_max on the ellipsoid e'Pe <= 1
  design_margin: 1.0e-4                   # the LMI uses Q + margin*I: (15) for Q with room

tube:
  # W_e = the random disturbance below + the model mismatch over the certified region (|theta1|
  # up to the grid's end, |dtheta0| up to the arm-rate constraint, |dtheta1| up to the bound
  # below) and |u| <= torque limit, computed at start-up.
  disturbance_half_widths: [2.0e-5, 2.0e-5, 2.0e-3, 4.0e-3]
  pendulum_rate_bound_fraction: 0.4       # x pendulum.rate_limit_rad_s (6 rad/s on the paper's)
  # D = T_inf + the estimate's error (what the error is allowed to be without a re-centre),
  # V = max |K e| over D + a torque reserve. The estimate's error box is the rig's, measured
  # per rig (its file's estimator.estimate_error_half_widths, `furuta study estimate-error`).
  input_reserve_fraction: 0.02            # x u_max
