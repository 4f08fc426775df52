# Swing-up controllers. Read by control_nodes.swing_up and control_nodes.nmpc_swing_up.
# The rig file's swing_up section holds what is the rig's: the swing-up limit u_s (its
# torque_fraction x u_max, u_max = actuator.torque_limit_nm or a DC motor's stall torque), the
# fuzzy law's rate domain and energy guard, and the energy law's gain. Here is the rest: every
# swing-up torque is within u_s and the table's output sets are steps of it; gains and the
# energy law's kick are in units of u_max per the rig's rate limits (arm.rate_limit_rad_s,
# pendulum.rate_limit_rad_s) or per the bar's m1 g r1 (0.1421 J on the paper's rig), energies
# in units of m1 g r1, so one file serves every rig; the paper's rig values are in the comments.
#
# Fuzzy swing-up (paper section 3, Table 2): a zero-order Takagi-Sugeno controller.
#   Inputs are errors to the upright reference (reference minus measurement, as the paper says):
#     e_theta1  = (0 - theta1) mod 2*pi   in rad, swing-up domain [pi/6, 11*pi/6]
#     e_dtheta1 = 0 - dtheta1             in rad/s
#   Membership functions are triangles with centres evenly spread over each domain and
#   shoulders (membership 1) beyond the outer centres. Rule firing strength is the product of
#   the two memberships; the torque is the weighted mean of the rule consequents (singletons).
#
# Rules: rows are e_dtheta1 sets, columns the e_theta1 sets in order. Table 2 gives seven cells
# (listed in table_2); the other fourteen complete it by the energy-balance idea behind them:
#   * the torque that pumps energy into the pendulum has the sign of  e_dtheta1 * cos(e_theta1)
#     (the arm's reaction on the bar scales with -cos(theta1)); Table 2's pumping cells
#     (P,NS)->NB and (N,PS)->PB obey it, and so does every completed pumping cell;
#   * the completion keeps Table 2's odd symmetry: (e, de) -> (2*pi - e, -de) flips the torque;
#   * pump hardest on the rising quarters (NS/PS columns), medium at the bottom (Z column);
#   * the deceleration sets (ND/PD) brake when the bar approaches the top through them
#     ((P,PD)->NS, (N,ND)->PS) and, as Table 2 says, do nothing when it moves away;
#   * acceleration sets (NA/PA): Table 2 brakes an overshoot ((P,NA)->NS, (N,PA)->PS); when
#     approaching the top there the torque is zero, so the bar enters the zone slowly;
#   * Z row (at a turning point no power can be pumped): zero, except Table 2's kick at rest at
#     the bottom (Z,Z)->N, which breaks the symmetry and starts the swing.
#
# The output sets are levels: set n gives n / output_levels of the swing-up limit u_s (the
# paper's rig: NB = -3 N*m, N = -2, NS = -1, ..., PB = 3).
#
# Not in the paper: arm_rate_gain_nms adds  -k * dtheta0  to the table's torque (then the limit).
# Table 2 has no arm input, and without it the arm spins up to 10-19 rad/s while pumping, faster
# than any stabiliser here can catch the bar from (tests/test_controllers.py). With k = 0.1 the
# bar is caught at ~2 s with the arm under 5 rad/s (k = arm_rate_gain_fraction x u_max / arm rate
# limit = 0.1 N*m*s/rad on the paper's rig).
# Also not in the paper: the energy guard (the rig file's swing_up.fuzzy.energy_guard_of_mgr).
# Table 2 has nothing for a bar spinning over the top after a hard push, and the table keeps
# pumping there; when the bar's energy exceeds the upright energy by the guard, the graph's
# swing-up brakes with the energy law below instead.
# The e_dtheta1 domain is the rig file's (swing_up.fuzzy.rate_error_domain_fraction).
fuzzy:
  arm_rate_gain_fraction: 0.15    # x u_max / arm rate limit
  angle_error_domain_rad: [0.5235987755982988, 5.759586531581287]
  angle_error_sets: [NA, ND, NS, Z, PS, PD, PA]
  rate_error_sets: [N, Z, P]
  output_levels: 3
  output_sets: {NB: -3, N: -2, NS: -1, Z: 0, PS: 1, P: 2, PB: 3}   # x u_s / output_levels
  rules:
    #   NA   ND  NS   Z    PS   PD  PA
    P: [NS,  Z,  NB,  N,   NB,  NS, Z]
    Z: [Z,   Z,  Z,   N,   Z,   Z,  Z]
    N: [Z,   PS, PB,  P,   PB,  Z,  PS]
  table_2:   # the paper's cells, kept as given: [rate set, angle set, output set]
    - [P, NA, NS]
    - [P, ND, Z]
    - [P, NS, NB]
    - [Z, Z, N]
    - [N, PS, PB]
    - [N, PD, Z]
    - [N, PA, PS]

# Energy-based swing-up (Astrom & Furuta 2000), the reference to compare with:
#   E = 1/2 J1bar dtheta1^2 + m1 g r1 (cos(theta1) - 1)   (0 upright at rest)
#   tau0 = sat( k_energy (E_ref - E) sign(-dtheta1 cos(theta1)) - k_arm_rate dtheta0 ), within u_s
# (k_energy: the rig file's swing_up.energy.gain_of_limit_per_mgr)
energy:
  energy_ref_of_mgr: 0.0
  arm_rate_gain_fraction: 0.0
  kick_fraction: 0.1            # x u_max, applied when the bar hangs still (no swing to pump yet)

# NMPC swing-up (not in the paper; control_nodes.nmpc_swing_up): a tracking NMPC by RTI around
# the minimum-time plan from rest to upright (control_nodes.min_time), sampled at the control
# period. The plan uses plan_torque_fraction of the swing-up limit u_s, so the tracking law
# keeps torque to correct with (noise, +-10 % pendulum mass); u_s is a hard bound of every QP.
nmpc:
  plan_torque_fraction: 0.9
  arm_rate_margin_rad_s: 1.0        # soft bound on the predicted |dtheta0| (and the plan's):
                                    # this under the rig's arm rate limit, for the noise
  horizon: 25                       # 0.25 s
  integrator_substeps: 2
  state_weights: [2.0, 60.0, 0.2, 2.0]    # Q on the error to the plan
  input_weight: 5.0                 # on (u / u_max)^2
  slack_weight_linear: 1000.0
  slack_weight_quadratic: 10000.0
  funnel: 1.0                       # d^2 = dtheta1^2 + w_a ddtheta0^2 + w_p ddtheta1^2 above
  phase_rate_weights: [0.002, 0.03] # this: choose the plan's phase afresh
  zone_angle_rad: 0.5235987755982988   # the plan ended with |theta1| beyond this: start again

# Identification excitation (not in the paper; control_nodes.swing_up.IdentificationExcitation,
# the swing-up node's controller `identify`, run by the scenario identify for `furuta
# identify`): zero torque while the bar swings freely from the scenario's offset, then a chirp
# on the arm through the bar's resonance, then the graph's swing-up (the guarded fuzzy law),
# caught and balanced by the supervisor.
identify:
  free_swing_s: 4.0                 # about 7 swings of the QUBE's bar, 3.5 of the paper's
  chirp_s: 6.0
  chirp_ramp_s: 0.5                 # the chirp's amplitude ramps in and out over this
  chirp_torque_fraction: 0.2        # x u_s: the bar stays in its lower half on both rigs (at
                                    # 0.5 the paper's goes over the top)
  chirp_frequencies_of_natural: [0.5, 2.5]   # x the bar's natural frequency sqrt(m1 g r1 /
                                             # J1bar) / 2 pi (0.87 Hz on the paper's rig)
