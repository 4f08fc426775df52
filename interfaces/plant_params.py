"""The plant's parameters (Table 1 of the paper and the rig around it), read from a rig file.

A rig file (``plant.yaml`` for the paper's rig, ``rigs/<name>.yaml`` for the others) is the
single source of truth: the URDF, the models and every controller are built from it. Its
actuator is one of two kinds:

* ``torque``: the command is the arm torque, within ``torque_limit_nm`` (the paper's rig);
* ``dc_motor``: a voltage-driven DC motor, τ = k_t (V − k_m θ̇0) / R_m (armature inductance
  neglected), |V| ≤ ``voltage_limit_v``. The command is the torque demand at standstill,
  k_t V / R_m (the driver applies V = R_m τ / k_t), so its limit is the stall torque
  k_t V_max / R_m and the back-EMF is arm damping k_t k_m / R_m in every model.

A rig senses with its encoders and with what else its file's ``sensors`` section lists (an
IMU, an RTK antenna; the QUBE has its encoders only): a sensor it has not is ``None`` here
and has no topic on its graph. Its ``swing_up`` section holds the swing-up laws' magnitudes
that are the rig's (control_nodes.swing_up), its ``estimator`` section the EKF's figures and
the estimate's measured error box (`furuta study estimate-error`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from interfaces.config import Section, load_yaml
from interfaces.paths import PLANT_FILE, rig_file
from interfaces.settings import setting
from interfaces.units import of_limit

DEFAULT_PLANT_FILE = PLANT_FILE


@dataclass(frozen=True)
class PlantFileSetting:
    """The parameter every node that models the rig takes: which plant file it reads."""
    plant_file: str = setting("paper", "the rig: a shipped rig's name (paper, qube_servo2) or "
                              "its parameter file (the single source of truth for the URDF, "
                              "the models and every controller)")


@dataclass(frozen=True)
class BodyParams:
    """One rigid link: mass_kg, inertia_kg_m2 about its CoM, length_m, com_m, friction."""

    mass_kg: float
    inertia_kg_m2: float
    length_m: float
    com_m: float
    viscous_friction_nms: float


@dataclass(frozen=True)
class MotorParams:
    """A DC motor: τ = k_t (V − k_m θ̇0) / R_m with |V| ≤ voltage_limit_v."""

    resistance_ohm: float
    torque_constant_nm_per_a: float
    back_emf_v_s_per_rad: float
    voltage_limit_v: float

    @property
    def torque_per_volt(self) -> float:
        """k_t / R_m in N·m/V: the torque one volt gives at standstill."""
        return self.torque_constant_nm_per_a / self.resistance_ohm

    @property
    def back_emf_damping_nms(self) -> float:
        """k_t k_m / R_m in N·m·s/rad: the back-EMF as viscous damping on the arm."""
        return self.torque_per_volt * self.back_emf_v_s_per_rad

    @property
    def stall_torque_nm(self) -> float:
        """k_t V_max / R_m."""
        return self.torque_per_volt * self.voltage_limit_v


@dataclass(frozen=True)
class EncoderParams:
    rate_hz: float
    counts_per_rev: int
    effort_noise_std_nm: float


@dataclass(frozen=True)
class ImuParams:
    rate_hz: float
    distance_from_joint_m: float
    orientation_noise_std_rad: float
    gyro_noise_std_rad_s: float
    gyro_bias_initial_std_rad_s: float
    gyro_bias_walk_rad_s_sqrt_s: float
    accel_noise_std_m_s2: float
    accel_bias_initial_std_m_s2: float
    accel_bias_walk_m_s2_sqrt_s: float


@dataclass(frozen=True)
class RtkParams:
    rate_hz: float
    horizontal_std_m: float
    vertical_std_m: float


SENSORS = ("encoder", "imu", "rtk")    # what a rig may sense with; every rig has the encoders


@dataclass(frozen=True)
class EstimatorRigParams:
    """The EKF's figures that are the rig's (control_nodes.estimator): its process noise per
    period on [θ0, θ1, θ̇0, θ̇1], whether the encoders' differenced rates are fused beside their
    angles (without them the rates come from the model alone), and whether the prediction
    takes the torque as it acts, the previous one for ``lockstep_command_delay_s`` after each
    period's start (on a light arm a torque step misplaced by that much moves θ̇0 by tenths
    of a rad/s)."""

    process_std: tuple[float, float, float, float]
    encoder_rates: bool
    command_delay: bool


@dataclass(frozen=True)
class SwingUpRigParams:
    """The swing-up laws' magnitudes that are the rig's, not only its limits' (the laws' shapes
    are in swing_up.yaml; control_nodes.swing_up). A swing-up depends on the rig's dynamics: a
    light arm strongly coupled to its bar (the QUBE: m1 l0 r1 / J̄1 = 0.99, the paper's rig
    0.46) swings the bar's energy, measured alone, far more at the bottom, and is lifted by
    other magnitudes than a heavy one.

    * ``torque_fraction``: every swing-up torque is within u_s = this × the command limit;
    * ``rate_error_domain_fraction``: the fuzzy law's e_θ̇1 domain, × the pendulum's rate limit;
    * ``energy_guard_of_mgr``: above this energy (× m1 g r1) the fuzzy law brakes by the energy
      law;
    * ``energy_gain_of_limit_per_mgr``: the energy law's k = this × u_max / (m1 g r1), N·m/J.
    """

    torque_fraction: float
    rate_error_domain_fraction: tuple[float, float]
    energy_guard_of_mgr: float
    energy_gain_of_limit_per_mgr: float


@dataclass(frozen=True)
class PlantParams:
    """Everything the plant is; derived inertias follow paper-notes.md.

    J̄0 = J0 + m0·r0² + m1·l0² (arm and the pendulum's point mass about the vertical axis),
    J̄1 = J1 + m1·r1² (pendulum about its joint), and the coupling m1·l0·r1.

    ``torque_limit_nm`` is the command's limit (for a DC motor: its stall torque); the rates'
    limits are the rig's operating range, which the controllers' constraints and domains are
    fractions of.
    """

    arm: BodyParams
    pendulum: BodyParams
    gravity_m_s2: float
    pivot_height_m: float
    torque_limit_nm: float
    command_timeout_s: float
    arm_rate_limit_rad_s: float
    pendulum_rate_limit_rad_s: float
    physics_rate_hz: float
    control_rate_hz: float
    lockstep_timeout_s: float
    lockstep_command_delay_s: float
    encoder: EncoderParams
    imu: ImuParams | None                 # None: the rig has no IMU
    rtk: RtkParams | None                 # None: no RTK antenna
    push_duration_s: float
    push_force_n: float
    swing_up: SwingUpRigParams
    estimator: EstimatorRigParams
    # the estimate's error box, half widths on [θ0, θ1, θ̇0, θ̇1] (rad, rad/s), measured on the
    # rig (`furuta study estimate-error`): what the T-NMPC's tube takes the estimate to be within
    estimate_error_half_widths: tuple[float, float, float, float]
    source: str = "<memory>"
    name: str = "paper"
    motor: MotorParams | None = None      # None: a torque actuator

    @property
    def sensors(self) -> tuple[str, ...]:
        """The rig's sensors (of SENSORS, in that order): its file's sensors section."""
        return tuple(s for s, present in zip(SENSORS, (True, self.imu is not None,
                                                      self.rtk is not None)) if present)

    @property
    def actuator_kind(self) -> str:
        return "torque" if self.motor is None else "dc_motor"

    @property
    def back_emf_damping_nms(self) -> float:
        """The actuator's own damping on the arm (0 for a torque actuator)."""
        return 0.0 if self.motor is None else self.motor.back_emf_damping_nms

    @property
    def arm_damping_nms(self) -> float:
        """d0 + the back-EMF damping: the arm's viscous damping as every model sees it."""
        return self.arm.viscous_friction_nms + self.back_emf_damping_nms

    def shaft_torque_nm(self, command_nm: float, arm_rate_rad_s: float) -> float:
        """The torque on the arm for a (clamped) command at arm rate θ̇0: the command for a
        torque actuator; k_t (V − k_m θ̇0) / R_m with V = R_m τ / k_t for a DC motor."""
        return command_nm - self.back_emf_damping_nms * arm_rate_rad_s

    @property
    def swing_up_torque_nm(self) -> float:
        """u_s = swing_up.torque_fraction × the command limit: every swing-up law's bound."""
        return of_limit(self.swing_up.torque_fraction, self.torque_limit_nm)

    @property
    def pendulum_gravity_nm(self) -> float:
        """m1 g r1 in N·m (J): the bar's gravity torque scale, and its energy scale."""
        return self.pendulum.mass_kg * self.gravity_m_s2 * self.pendulum.com_m

    @property
    def arm_inertia_bar(self) -> float:
        """J̄0 = J0 + m0·r0² + m1·l0² in kg·m²."""
        a, p = self.arm, self.pendulum
        return a.inertia_kg_m2 + a.mass_kg * a.com_m**2 + p.mass_kg * a.length_m**2

    @property
    def pendulum_inertia_bar(self) -> float:
        """J̄1 = J1 + m1·r1² in kg·m² (pendulum about its joint)."""
        p = self.pendulum
        return p.inertia_kg_m2 + p.mass_kg * p.com_m**2

    @property
    def coupling(self) -> float:
        """m1·l0·r1 in kg·m²."""
        return self.pendulum.mass_kg * self.arm.length_m * self.pendulum.com_m

    @property
    def control_period_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def physics_steps_per_period(self) -> int:
        return round(self.physics_rate_hz / self.control_rate_hz)

    def with_motor(self, motor: MotorParams) -> PlantParams:
        """A copy driven by another DC motor; the command's limit is its stall torque."""
        from dataclasses import replace

        return replace(self, motor=motor, torque_limit_nm=motor.stall_torque_nm)

    def with_friction(self, arm_nms: float, pendulum_nms: float) -> PlantParams:
        """A copy with other viscous friction coefficients (e.g. zero, for energy checks)."""
        from dataclasses import replace

        return replace(
            self,
            arm=replace(self.arm, viscous_friction_nms=arm_nms),
            pendulum=replace(self.pendulum, viscous_friction_nms=pendulum_nms),
        )


def rig_file_or_exit(name_or_path: str) -> Path:
    """``paths.rig_file`` with its error as a ConfigError (the commands print it in one line)."""
    from interfaces.config import ConfigError

    try:
        return rig_file(name_or_path)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _actuator(act: Section) -> tuple[MotorParams | None, float]:
    """(motor, the command's limit in N·m) of the actuator section."""
    kind = act.choice("kind", ("torque", "dc_motor"))
    if kind == "torque":
        return None, act.positive("torque_limit_nm", 1000.0)
    motor = MotorParams(
        resistance_ohm=act.positive("resistance_ohm", 1e4),
        torque_constant_nm_per_a=act.positive("torque_constant_nm_per_a", 100.0),
        back_emf_v_s_per_rad=act.positive("back_emf_v_s_per_rad", 100.0),
        voltage_limit_v=act.positive("voltage_limit_v", 1000.0),
    )
    return motor, motor.stall_torque_nm


def _body(sec: Section) -> BodyParams:
    return BodyParams(
        mass_kg=sec.positive("mass_kg", 100.0),
        inertia_kg_m2=sec.positive("inertia_kg_m2", 10.0),
        length_m=sec.positive("length_m", 10.0),
        com_m=sec.number("com_m", 0.0, 10.0),
        viscous_friction_nms=sec.number("viscous_friction_nms", 0.0, 10.0),
    )


def _swing_up(sec: Section) -> SwingUpRigParams:
    fuzzy, energy = sec.section("fuzzy"), sec.section("energy")
    lo, hi = fuzzy.numbers("rate_error_domain_fraction", 2, -10.0, 10.0)
    if not lo < hi:
        raise fuzzy.error("rate_error_domain_fraction", f"= {[lo, hi]} must be increasing")
    return SwingUpRigParams(
        torque_fraction=sec.number("torque_fraction", 0.0, 1.0, lo_open=True),
        rate_error_domain_fraction=(lo, hi),
        energy_guard_of_mgr=fuzzy.number("energy_guard_of_mgr", 0.0, 10.0),
        energy_gain_of_limit_per_mgr=energy.number("gain_of_limit_per_mgr", 0.0, 1e4),
    )


def _estimator(sec: Section) -> EstimatorRigParams:
    return EstimatorRigParams(
        process_std=tuple(sec.numbers("process_std", 4, 0.0, 10.0)),
        encoder_rates=sec.boolean("encoder_rates"),
        command_delay=sec.boolean("command_delay"),
    )


def _imu(sec: Section, physics: float) -> ImuParams:
    return ImuParams(
        rate_hz=sec.number("rate_hz", 1.0, physics),
        distance_from_joint_m=sec.number("distance_from_joint_m", 0.0, 10.0),
        orientation_noise_std_rad=sec.number("orientation_noise_std_rad", 0.0, 1.0),
        gyro_noise_std_rad_s=sec.number("gyro_noise_std_rad_s", 0.0, 10.0),
        gyro_bias_initial_std_rad_s=sec.number("gyro_bias_initial_std_rad_s", 0.0, 10.0),
        gyro_bias_walk_rad_s_sqrt_s=sec.number("gyro_bias_walk_rad_s_sqrt_s", 0.0, 10.0),
        accel_noise_std_m_s2=sec.number("accel_noise_std_m_s2", 0.0, 100.0),
        accel_bias_initial_std_m_s2=sec.number("accel_bias_initial_std_m_s2", 0.0, 100.0),
        accel_bias_walk_m_s2_sqrt_s=sec.number("accel_bias_walk_m_s2_sqrt_s", 0.0, 100.0),
    )


def _rtk(sec: Section, physics: float) -> RtkParams:
    return RtkParams(
        rate_hz=sec.number("rate_hz", 0.1, physics),
        horizontal_std_m=sec.number("horizontal_std_m", 0.0, 10.0),
        vertical_std_m=sec.number("vertical_std_m", 0.0, 10.0),
    )


def _integer_divisor(source: str, name: str, rate: float, physics: float) -> None:
    from interfaces.config import ConfigError

    ratio = physics / rate
    if abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(
            f"{source}: '{name}' = {rate:g} Hz must divide simulation.physics_rate_hz "
            f"= {physics:g} Hz")


def load_plant_params(path: str | Path = DEFAULT_PLANT_FILE) -> PlantParams:
    """Load and validate a rig file, given by path or by a shipped rig's name (``paper``,
    ``qube_servo2``); raises ConfigError (file, key, allowed range) on bad input."""
    if Path(path).suffix not in (".yaml", ".yml"):
        path = rig_file_or_exit(str(path))
    source = str(path)
    root = Section(load_yaml(path), source)
    arm, pend = root.section("arm"), root.section("pendulum")
    act, sim, sens, dist = (root.section(k) for k in
                            ("actuator", "simulation", "sensors", "disturbance"))
    enc, estimator = sens.section("encoder"), root.section("estimator")
    physics = sim.number("physics_rate_hz", 100.0, 20000.0)
    motor, torque_limit = _actuator(act)
    params = PlantParams(
        arm=_body(arm),
        pendulum=_body(pend),
        gravity_m_s2=root.number("gravity_m_s2", 0.0, 30.0),
        pivot_height_m=root.number("pivot_height_m", 0.0, 10.0),
        torque_limit_nm=torque_limit,
        command_timeout_s=act.positive("command_timeout_s", 10.0),
        arm_rate_limit_rad_s=arm.positive("rate_limit_rad_s", 1000.0),
        pendulum_rate_limit_rad_s=pend.positive("rate_limit_rad_s", 1000.0),
        physics_rate_hz=physics,
        control_rate_hz=sim.number("control_rate_hz", 1.0, physics),
        lockstep_timeout_s=sim.positive("lockstep_timeout_s", 600.0),
        lockstep_command_delay_s=sim.number("lockstep_command_delay_s", 0.0, 0.1),
        encoder=EncoderParams(
            rate_hz=enc.number("rate_hz", 1.0, physics),
            counts_per_rev=enc.integer("counts_per_rev", 4, 1 << 30),
            effort_noise_std_nm=enc.number("effort_noise_std_nm", 0.0, 10.0),
        ),
        imu=_imu(sens.section("imu"), physics) if sens.has("imu") else None,
        rtk=_rtk(sens.section("rtk"), physics) if sens.has("rtk") else None,
        push_duration_s=dist.positive("push_duration_s", 60.0),
        push_force_n=dist.number("push_force_n", 0.0, 1000.0),
        swing_up=_swing_up(root.section("swing_up")),
        estimator=_estimator(estimator),
        estimate_error_half_widths=tuple(
            estimator.numbers("estimate_error_half_widths", 4, 0.0, 10.0)),
        source=source,
        name=root.raw("name", str),
        motor=motor,
    )
    root.finish()
    rates = [("simulation.control_rate_hz", params.control_rate_hz),
             ("sensors.encoder.rate_hz", params.encoder.rate_hz)]
    rates += [(f"sensors.{name}.rate_hz", sensor.rate_hz)
              for name, sensor in (("imu", params.imu), ("rtk", params.rtk)) if sensor]
    for name, rate in rates:
        _integer_divisor(source, name, rate, physics)
    return params
