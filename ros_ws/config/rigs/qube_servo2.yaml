# A second rig: the Quanser QUBE-Servo 2 rotary pendulum, from its published parameters.
#
# Same layout as plant.yaml (the paper's rig), whose comments say what each key means; the
# controllers' files are shared, their magnitudes being fractions of the limits below. The arm
# is a uniform rod with its pivot at one end: J_r = m_r L_r^2 / 12 about its centre, the centre
# at L_r / 2; the pendulum likewise (J_p = m_p L_p^2 / 12, centre at L_p / 2). The QUBE senses
# with its two encoders; the IMU and the RTK antenna below are the paper's simulated sensors,
# carried over so that the same estimator runs (a real QUBE driver would publish no IMU or RTK
# samples and the estimator would run on the encoders alone).

name: qube_servo2
arm:
  mass_kg: 0.095                  # m_r
  inertia_kg_m2: 5.7197917e-5     # m_r L_r^2 / 12
  length_m: 0.085                 # L_r, pivot to pendulum joint
  com_m: 0.0425                   # L_r / 2
  viscous_friction_nms: 0.0015    # D_r
  rate_limit_rad_s: 20.0          # the arm's operating range |dtheta0| (ours)
pendulum:
  mass_kg: 0.024                  # m_p
  inertia_kg_m2: 3.3282e-5        # m_p L_p^2 / 12
  length_m: 0.129                 # L_p
  com_m: 0.0645                   # L_p / 2
  viscous_friction_nms: 0.0005    # D_p
  rate_limit_rad_s: 30.0          # the bar's operating range |dtheta1| (ours): the paper rig's
                                  # 15 rad/s over its bar's rate at the bottom after a fall from
                                  # upright (10.9 rad/s), times this bar's (21.4 rad/s)
gravity_m_s2: 9.81
pivot_height_m: 0.1

actuator:
  kind: dc_motor                  # tau = k_t (V - k_m dtheta0) / R_m
  resistance_ohm: 8.4             # R_m
  torque_constant_nm_per_a: 0.042 # k_t
  back_emf_v_s_per_rad: 0.042     # k_m
  voltage_limit_v: 10.0           # +-10 V: a stall torque of 0.05 N*m
  command_timeout_s: 0.05

simulation:
  physics_rate_hz: 1000
  control_rate_hz: 100
  lockstep_timeout_s: 2.0
  lockstep_command_delay_s: 0.002 # the graph's, as on the paper's rig

sensors:
  encoder:
    rate_hz: 100
    counts_per_rev: 2048          # 512 lines x 4 edges
    effort_noise_std_nm: 0.0005   # current-sense torque estimate: 1 % of the stall torque
  imu:                            # simulated (see above)
    rate_hz: 100
    distance_from_joint_m: 0.1
    orientation_noise_std_rad: 0.005
    gyro_noise_std_rad_s: 0.005
    gyro_bias_initial_std_rad_s: 0.005
    gyro_bias_walk_rad_s_sqrt_s: 0.0005
    accel_noise_std_m_s2: 0.05
    accel_bias_initial_std_m_s2: 0.02
    accel_bias_walk_m_s2_sqrt_s: 0.002
  rtk:                            # simulated (see above)
    rate_hz: 10
    horizontal_std_m: 0.01
    vertical_std_m: 0.015

disturbance:
  push_duration_s: 0.1
  push_force_n: 0.04              # the 6.2 push, by the paper rig's rule: half the smaller of
                                  # the two stabilisers' push margins (`furuta margins --plant
                                  # qube_servo2`: T-NMPC 0.08 N, LMPC 0.1 N), rounded down to
                                  # its force step (m1 g / 10 to one digit: 0.02 N)
