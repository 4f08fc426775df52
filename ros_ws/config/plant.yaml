# The Furuta pendulum plant: the single source of truth.
#
# Table 1 of the paper (SI units), the actuator, the simulation rates, the sensor noise figures and
# the disturbance defaults. interfaces.plant_params loads and validates this file; the URDF that
# PyBullet loads, the CasADi and numpy models and every controller are built from it.
#
# Every rig file has this layout (rigs/qube_servo2.yaml is a second rig); `--plant NAME_OR_PATH`
# selects one, `paper` is this file.
#
# Angles: theta0 is the arm angle about +z (counter-clockwise seen from above, REP 103);
# theta1 is the pendulum angle, 0 upright, +-pi hanging, positive when the bar tips towards the
# direction of increasing theta0.

name: paper
arm:
  mass_kg: 0.08                   # m0
  inertia_kg_m2: 3.127e-2         # J0, about the arm's centre of mass, vertical axis
  length_m: 0.15                  # l0, arm pivot to pendulum joint
  com_m: 0.1                      # r0, arm pivot to the arm's centre of mass
  viscous_friction_nms: 0.0475    # d0, N*m*s/rad
  rate_limit_rad_s: 15.0          # the arm's operating range |dtheta0| (ours: Table 1 has none)
pendulum:
  mass_kg: 0.098                  # m1
  inertia_kg_m2: 2.619e-3         # J1, about the bar's centre of mass, perpendicular to the bar
  length_m: 0.215                 # l1, joint to tip
  com_m: 0.148                    # r1, joint to the bar's centre of mass
  viscous_friction_nms: 0.00128   # d1, N*m*s/rad
  rate_limit_rad_s: 15.0          # the bar's operating range |dtheta1|: Table 2's e_dtheta1
                                  # domain [-15, 15] rad/s
gravity_m_s2: 9.8
pivot_height_m: 0.25              # height of the arm above the world origin (geometry only)

actuator:
  kind: torque                    # torque (this rig) or dc_motor (voltage-driven: see
                                  # interfaces/plant_params.py and rigs/qube_servo2.yaml)
  torque_limit_nm: 10.0           # |tau0| <= 10 N*m (Table 1)
  command_timeout_s: 0.05         # the actuator's own watchdog: zero torque without a fresh command

swing_up:                         # the swing-up laws' magnitudes that are this rig's (the laws'
                                  # shapes are in swing_up.yaml; interfaces/plant_params.py)
  torque_fraction: 0.3            # every swing-up torque within this x the command limit: 3 N*m,
                                  # the paper's choice for its rig (the fuzzy law, the energy
                                  # law, the NMPC swing-up and the minimum-time bounds)
  fuzzy:
    rate_error_domain_fraction: [-1.0, 1.0]   # e_dtheta1's domain, x pendulum.rate_limit_rad_s:
                                              # [-15, 15] rad/s (Table 2's)
    energy_guard_of_mgr: 0.211    # above this energy, x m1 g r1 (0.03 J), the fuzzy law brakes
                                  # by the energy law (a bar spinning over the top)
  energy:
    gain_of_limit_per_mgr: 0.5686 # k = this x u_max / (m1 g r1): 40 N*m/J

simulation:
  physics_rate_hz: 1000           # PyBullet step
  control_rate_hz: 100            # one lockstep period; sensors and commands are synchronised to it
  lockstep_timeout_s: 2.0         # wall-clock wait for a command before the plant steps anyway
  lockstep_command_delay_s: 0.002 # lockstep: the command for the samples at t_k acts from
                                  # t_k + this (the graph's computational delay; in real time
                                  # it is the real one). The applied delay's p50 in real time
                                  # (SCHED_FIFO, `furuta bench graph`), on the 1 ms physics grid

sensors:                          # the rig's sensors: a section each; a sensor not here is not on
                                  # the rig (no topic, no bag topic, nothing fused). The encoders
                                  # are on every rig
  encoder:                        # both joints, incremental quadrature encoders
    rate_hz: 100
    counts_per_rev: 8192          # 2048 lines x 4 edges
    effort_noise_std_nm: 0.005    # motor-current torque estimate
  imu:                            # on the pendulum bar, z along the bar, x along the arm's -radial axis
    rate_hz: 100
    distance_from_joint_m: 0.12
    orientation_noise_std_rad: 0.005      # INS attitude, per axis
    gyro_noise_std_rad_s: 0.005           # white noise per sample at rate_hz
    gyro_bias_initial_std_rad_s: 0.005
    gyro_bias_walk_rad_s_sqrt_s: 0.0005   # bias random walk, per sqrt(second)
    accel_noise_std_m_s2: 0.05
    accel_bias_initial_std_m_s2: 0.02
    accel_bias_walk_m_s2_sqrt_s: 0.002
  rtk:                            # RTK-GPS antenna on the pendulum tip, local ENU frame
    rate_hz: 10
    horizontal_std_m: 0.01
    vertical_std_m: 0.015

estimator:                        # the EKF on this rig's sensors (control_nodes.estimator)
  process_std: [1.0e-4, 1.0e-4, 0.05, 0.1]  # per period on [theta0, theta1, dtheta0, dtheta1]
                                            # (rad, rad/s)
  encoder_rates: true             # fuse the encoders' differenced rates beside their angles
                                  # (false: the angles alone, the rates from the model)
  command_delay: false            # predict with the torque as it acts: the previous command for
                                  # lockstep_command_delay_s after each period's start, then the
                                  # new one (false: the new one over the whole period, as the
                                  # paper's estimator has run; the gyro keeps its rates)
  estimate_error_half_widths: [0.002, 0.002, 0.05, 0.05]   # the estimate's error box on
                                  # [theta0, theta1, dtheta0, dtheta1] (rad, rad/s), the T-NMPC
                                  # tube's: `furuta study estimate-error --plant paper`, the
                                  # largest errors while a stabiliser is in charge in swing_up
                                  # and stabilize_tnmpc, [0.00163, 0.00164, 0.0351, 0.0342],
                                  # rounded up to 1, 2 or 5 x 10^k

disturbance:
  push_duration_s: 0.1            # default duration of a push on the pendulum tip
  push_force_n: 0.6               # the 6.2 push: half the smaller of the two stabilisers' push
                                  # margins (`furuta margins`), rounded down to 0.1 N
