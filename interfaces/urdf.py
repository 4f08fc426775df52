"""URDF of the Furuta pendulum, generated from PlantParams (never a second copy of the numbers).

Frames (REP 103): ``world`` is z up; ``arm_link`` turns about world z by θ0 with its x axis along
the arm; ``pendulum_link`` is at the arm's tip and turns about the arm's −x axis by θ1, so θ1 > 0
tips the bar towards +θ0, and its z axis runs along the bar (θ1 = 0 upright).
"""
from __future__ import annotations

from pathlib import Path

from interfaces.plant_params import PlantParams

ARM_JOINT = "arm_joint"
PENDULUM_JOINT = "pendulum_joint"
# Rotational inertia of the bar about its own long axis; the model takes it as zero. A small
# positive value keeps the inertia tensor physical for the simulator.
AXIAL_INERTIA_KG_M2 = 1e-9


_STATIC_INERTIAL = ('    <inertial><mass value="0"/>'
                    '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>\n')


def _inertial(mass: float, xyz: tuple[float, float, float],
              ixx: float, iyy: float, izz: float) -> str:
    x, y, z = xyz
    return (f'    <inertial>\n      <origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass!r}"/>\n'
            f'      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>\n'
            f'    </inertial>\n')


def _cylinder_visual(length: float, radius: float, xyz: tuple[float, float, float],
                     rpy: tuple[float, float, float], rgba: str) -> str:
    return (f'    <visual>\n      <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" '
            f'rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>\n'
            f'      <geometry><cylinder length="{length!r}" radius="{radius!r}"/></geometry>\n'
            f'      <material name="c{rgba.replace(" ", "_").replace(".", "")}">'
            f'<color rgba="{rgba}"/></material>\n    </visual>\n')


def furuta_urdf(p: PlantParams) -> str:
    """The URDF text. Arm: mass m0 at r0, izz = J0. Bar: mass m1 at r1, ixx = iyy = J1."""
    arm, pend = p.arm, p.pendulum
    half_pi = 1.5707963267948966
    return (
        '<?xml version="1.0"?>\n'
        f'<!-- generated from {Path(p.source).name} by interfaces/urdf.py: do not edit -->\n'
        '<robot name="furuta_pendulum">\n'
        '  <link name="world">\n' + _STATIC_INERTIAL + '  </link>\n'
        '  <link name="base_link">\n' + _STATIC_INERTIAL
        + _cylinder_visual(p.pivot_height_m, 0.02, (0.0, 0.0, p.pivot_height_m / 2),
                           (0.0, 0.0, 0.0), "0.3 0.3 0.3 1") +
        '  </link>\n'
        '  <joint name="base_joint" type="fixed">\n'
        '    <parent link="world"/><child link="base_link"/>\n'
        '    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        '  </joint>\n'
        '  <link name="arm_link">\n'
        + _inertial(arm.mass_kg, (arm.com_m, 0.0, 0.0),
                    AXIAL_INERTIA_KG_M2, arm.inertia_kg_m2, arm.inertia_kg_m2)
        + _cylinder_visual(arm.length_m, 0.008, (arm.length_m / 2, 0.0, 0.0),
                           (0.0, half_pi, 0.0), "0.2 0.4 0.8 1") +
        '  </link>\n'
        f'  <joint name="{ARM_JOINT}" type="continuous">\n'
        '    <parent link="base_link"/><child link="arm_link"/>\n'
        f'    <origin xyz="0 0 {p.pivot_height_m!r}" rpy="0 0 0"/>\n'
        '    <axis xyz="0 0 1"/>\n'
        f'    <limit effort="{p.torque_limit_nm!r}" velocity="{p.arm_rate_limit_rad_s!r}"/>\n'
        '  </joint>\n'
        '  <link name="pendulum_link">\n'
        + _inertial(pend.mass_kg, (0.0, 0.0, pend.com_m),
                    pend.inertia_kg_m2, pend.inertia_kg_m2, AXIAL_INERTIA_KG_M2)
        + _cylinder_visual(pend.length_m, 0.005, (0.0, 0.0, pend.length_m / 2),
                           (0.0, 0.0, 0.0), "0.8 0.3 0.2 1") +
        '  </link>\n'
        f'  <joint name="{PENDULUM_JOINT}" type="continuous">\n'
        '    <parent link="arm_link"/><child link="pendulum_link"/>\n'
        f'    <origin xyz="{arm.length_m!r} 0 0" rpy="0 0 0"/>\n'
        '    <axis xyz="-1 0 0"/>\n'
        '    <limit effort="0" velocity="100"/>\n'
        '  </joint>\n'
        '</robot>\n'
    )


def write_urdf(p: PlantParams, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(furuta_urdf(p))
    return path
