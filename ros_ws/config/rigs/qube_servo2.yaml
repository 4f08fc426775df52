# A second rig: the Quanser QUBE-Servo 2 rotary pendulum, as Quanser's current files describe it.
#
# Same layout as plant.yaml (the paper's rig), whose comments say what each key means; the
# controllers' files are shared, their magnitudes being fractions of the limits below. Sources,
# named beside each value:
#   [Q2] Quanser's QUBE-Servo 2 rotary-pendulum parameter file, qube2_rotpen_param.m
#        (github.com/quanser/Quanser_Interactive_Labs_Resources,
#        spawn_models/Qube3/test/qube2_rotpen_param.m): the motor, the arm and pendulum masses
#        and lengths, and the damping "tuned heuristically to match QUBE-Servo 2 response"
#   [H]  the module attachment hub: QUBE-Servo 3 user manual, Table 2.2 (the same values appear
#        in QUBE-Servo 2 scripts)
#   [M]  the motor's rotor: Quanser's manuals for the same motor (QUBE-Servo, Aero 2)
#   [V]  QUBE-Servo 3 user manual: +-10 V recommended, +-15 V at most
#   [E]  QUBE-Servo 2 documentation: 512-line encoders, 4 edges a line
#
# Inertias are about each body's centre of mass, as in plant.yaml (the model adds the
# parallel-axis terms: J0bar = J0 + m0 r0^2 + m1 l0^2, J1bar = J1 + m1 r1^2). Quanser's file
# gives them about the pivot (J_r = m_r L_r^2 / 3, J_p = m_p L_p^2 / 3); the same bodies about
# their centres are m L^2 / 12, the centre at L / 2.
#
# The arm is the body that turns about the motor's axis: the rod (m_r = 0.095 kg, L_r =
# 0.085 m [Q2], a uniform rod from the axis), the hub (m_h = 0.0106 kg of radius r_h = 0.0111 m,
# J_h = 0.6e-6 kg*m^2 about the axis [H]; 1/2 m_h r_h^2 = 0.65e-6 agrees) and the motor's rotor
# (J_m = 4.0e-6 kg*m^2 about the axis [M]; its mass is on the axis, where it adds no inertia, and
# is left out). As one body:
#   m0 = m_r + m_h                                = 0.1056 kg
#   r0 = m_r (L_r / 2) / m0                       = 0.0382339 m (the hub's centre is on the axis)
#   J about the axis = m_r L_r^2 / 3 + J_h + J_m  = 2.2879167e-4 + 0.6e-6 + 4.0e-6
#                                                 = 2.3339167e-4 kg*m^2
#   J0 = J about the axis - m0 r0^2               = 2.3339167e-4 - 1.5436937e-4
#                                                 = 7.90223e-5 kg*m^2 (about the arm's centre)
# so J0bar = 2.3339167e-4 + m_p L_r^2 = 4.0679e-4 kg*m^2 (without the hub and rotor: 4.0219e-4).
#
# Friction is viscous only: Quanser's file has no Coulomb term, so the model takes none (a fit
# of a recorded run, `furuta identify`, reports its residual: a user sees there whether friction
# the model lacks is left over).
#
# The QUBE senses with its two encoders only: no IMU, no RTK antenna (its sensors section),
# and the estimator runs on the encoders alone.

name: qube_servo2
arm:
  mass_kg: 0.1056                 # m0 = m_r + m_h (above)
  inertia_kg_m2: 7.90223e-5       # J0 about the arm's centre: rod, hub and rotor (above)
  length_m: 0.085                 # L_r, pivot to pendulum joint [Q2]
  com_m: 0.0382339                # r0 (above)
  viscous_friction_nms: 0.001     # D_r = b_r [Q2] (Quanser's older nominal was 1.5e-3);
                                  # the motor's back-EMF adds k_t k_m / R_m = 2.1e-4 (actuator)
  rate_limit_rad_s: 20.0          # the arm's operating range |dtheta0| (ours)
pendulum:
  mass_kg: 0.024                  # m_p [Q2]
  inertia_kg_m2: 3.3282e-5        # m_p L_p^2 / 12, about its centre ([Q2]: m_p L_p^2 / 3 about
                                  # the pivot)
  length_m: 0.129                 # L_p [Q2]
  com_m: 0.0645                   # L_p / 2 [Q2]
  viscous_friction_nms: 5.0e-5    # D_p = b_p [Q2] (the older nominal 5e-4 would stop a free
                                  # swing within two periods: damping ratio 0.18, here 0.018)
  rate_limit_rad_s: 30.0          # the bar's operating range |dtheta1| (ours): the paper rig's
                                  # 15 rad/s over its bar's rate at the bottom after a fall from
                                  # upright (10.9 rad/s), times this bar's (21.4 rad/s)
gravity_m_s2: 9.81                # g [Q2]
pivot_height_m: 0.1

actuator:
  kind: dc_motor                  # tau = k_t (V - k_m dtheta0) / R_m
  resistance_ohm: 8.4             # R_m [Q2]
  torque_constant_nm_per_a: 0.042 # k_t [Q2]
  back_emf_v_s_per_rad: 0.042     # k_m [Q2]
  voltage_limit_v: 10.0           # +-10 V, the recommended range [V]: a stall torque of
                                  # 0.05 N*m
  command_timeout_s: 0.05

swing_up:                         # plant.yaml says what each key means
  torque_fraction: 1.0            # the whole +-10 V, as Quanser's own swing-up (setup_swingup.m
                                  # takes the torque of 10 V): with it the laws below catch the
                                  # bar in 0.6-1.2 s on the model (tests/studies/test_rigs.py)
  fuzzy:
    rate_error_domain_fraction: [-0.5, 0.5]   # [-15, 15] rad/s: over [-30, 30] the table's Z
                                              # row holds the torque near zero in the first
                                              # swings, and the bar is caught only after ~5 s
    energy_guard_of_mgr: 1.0      # this light arm, coupled to its bar twice as strongly as the
                                  # paper's (m1 l0 r1 / J1bar = 0.99 against 0.46), swings the
                                  # bar's energy, measured alone, past 0.2 m1 g r1 at the bottom
                                  # while the bar is still far from the top: the paper's guard
                                  # would brake every swing there
  energy:
    gain_of_limit_per_mgr: 5.0    # at the paper's 0.57 the energy law stalls 45 degrees short
                                  # of upright (the reaction of this light arm takes the energy
                                  # back as the bar rises); at 5 it catches the bar in 0.63 s

simulation:
  physics_rate_hz: 2000           # PyBullet's semi-implicit Euler step: this bar swings twice as
                                  # fast as the paper's (10.7 against 5.5 rad/s), and at 1 kHz
                                  # it strays from the model twice as far (tests/unit/test_model)
  control_rate_hz: 100
  lockstep_timeout_s: 2.0
  lockstep_command_delay_s: 0.002 # the graph's, as on the paper's rig

sensors:
  encoder:
    rate_hz: 100
    counts_per_rev: 2048          # 512 lines x 4 edges [E]
    effort_noise_std_nm: 0.0005   # current-sense torque estimate: 1 % of the stall torque

estimator:                        # plant.yaml says what each key means
  process_std: [1.0e-4, 1.0e-4, 0.05, 0.2]    # the bar's rate twice the paper rig's: with no
                                              # gyro an unmodelled push reaches the rates only
                                              # through the angles (the 6.2 push: the largest
                                              # dtheta1 error 0.47 rad/s, at 0.02 1.25)
  encoder_rates: false            # the angles alone: their differences are no measurement of
                                  # their own (2048 counts: 0.31 rad/s a count a period), and
                                  # fusing them as one leaves dtheta1 five times as far off
                                  # (1.15 against 0.23 rad/s at most on the fuzzy swing-up)
  command_delay: true             # the 2 ms the command waits is a torque step misplaced by
                                  # 2 ms: up to 0.7 rad/s on this light arm at a reversal of a
                                  # full command (without it dtheta0 is 0.47 rad/s off at most
                                  # on the fuzzy swing-up, with it 0.12;
                                  # tests/unit/test_rig_sensors.py)
  estimate_error_half_widths: [0.002, 0.002, 0.2, 0.5]   # plant.yaml says what it is: `furuta
                                  # study estimate-error --plant qube_servo2`, the largest
                                  # errors while a stabiliser is in charge in swing_up and
                                  # stabilize_tnmpc, [0.00175, 0.00171, 0.153, 0.469], rounded up

disturbance:
  push_duration_s: 0.1
  push_force_n: 0.04              # the 6.2 push, by the paper rig's rule: half the smaller of
                                  # the two stabilisers' push margins (`furuta margins --plant
                                  # qube_servo2`: T-NMPC 0.08 N, LMPC 0.1 N), rounded down to
                                  # its force step (m1 g / 10 to one digit: 0.02 N); margins
                                  # measured with the rig's previous figures (D_r 1.5e-3, D_p
                                  # 5e-4 N*m*s/rad, the arm without hub and rotor)
