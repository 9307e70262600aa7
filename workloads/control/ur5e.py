"""A UR5e arm for Brax, built from Universal Robots' published kinematics.

Brax 0.14 ships no UR5e, so the MJCF below is generated from the UR5e's
Denavit–Hartenberg table and link masses (Universal Robots, "DH parameters for
calculations of forward and inverse kinematics"): each body carries the hinge of
joint ``i`` about its local z axis and places the next body at ``(a_i, 0, d_i)``
rotated by ``α_i`` about x — the DH transform ``Rz(θ) Tz(d) Tx(a) Rx(α)`` split
at the joint. The links are capsules between consecutive joint frames carrying
the published masses. Torque limits are the UR5e's (150 N·m for the three large
joints, 28 N·m for the wrist); each joint's damping is its torque limit / π, so
that full torque settles at the UR5e's rated joint speed of π rad/s. The arm is
gravity-compensated (gravity off), as the robot's own controller does, so the
policy only has to move it.

Brax's ``spring`` backend does not hold this fixed-base chain together (the arm
drifts with zero torque and its joint angles disagree with its link frames), so
the reach task defaults to the ``generalized`` backend, which matches the DH
kinematics to float32 precision (tests/test_control_tasks.py).
"""

from __future__ import annotations

import math

import numpy as np

# UR5e DH table (metres, radians) and link masses (kg)
DH_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
DH_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
LINK_MASS = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)
TORQUE_LIMIT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
SHOULDER = (0.0, 0.0, DH_D[0])
LINK_RADIUS = (0.06, 0.054, 0.04, 0.035, 0.035, 0.03)


def _fmt(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


RATED_SPEED = math.pi  # rad/s
# reflected rotor inertia of the harmonic drives (kg·m²): also what keeps the stiff joint
# damping stable at a 25 ms physics step (damping·dt/armature < 1)
ARMATURE = (2.0, 2.0, 2.0, 0.5, 0.5, 0.5)


def mjcf(timestep: float = 0.025) -> str:
    """The MJCF text of the arm (fixed base at the origin, end-effector site ``ee``)."""
    bodies, closing = [], []
    indent = "    "
    for i in range(6):
        offset = (DH_A[i], 0.0, DH_D[i])  # from joint i's frame to joint i+1's
        length = math.hypot(offset[0], offset[2])
        pos = "0 0 0" if i == 0 else _fmt((DH_A[i - 1], 0.0, DH_D[i - 1]))
        euler = "0 0 0" if i == 0 else _fmt((DH_ALPHA[i - 1], 0.0, 0.0))
        pad = indent * (i + 2)
        bodies.append(f'{pad}<body name="link{i + 1}" pos="{pos}" euler="{euler}">')
        bodies.append(
            f'{pad}  <joint name="{JOINT_NAMES[i]}" type="hinge" axis="0 0 1" range="-3.1416 3.1416" '
            f'damping="{TORQUE_LIMIT[i] / RATED_SPEED:.4g}" armature="{ARMATURE[i]}"/>'
        )
        if length > 0:
            bodies.append(
                f'{pad}  <geom type="capsule" fromto="0 0 0 {_fmt(offset)}" size="{LINK_RADIUS[i]}" '
                f'mass="{LINK_MASS[i]}"/>'
            )
        else:
            bodies.append(f'{pad}  <geom type="sphere" size="{LINK_RADIUS[i]}" mass="{LINK_MASS[i]}"/>')
        closing.append(f"{pad}</body>")
    site = indent * 8 + f'<site name="ee" pos="{_fmt((DH_A[5], 0.0, DH_D[5]))}" size="0.01"/>'
    motors = "\n".join(
        f'    <motor joint="{name}" gear="{limit:g}" ctrlrange="-1 1" ctrllimited="true"/>'
        for name, limit in zip(JOINT_NAMES, TORQUE_LIMIT)
    )
    return f"""<mujoco model="ur5e">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="{timestep}" gravity="0 0 0"/>
  <default>
    <joint limited="true"/>
    <geom contype="0" conaffinity="0" density="0"/>
  </default>
  <worldbody>
{chr(10).join(bodies)}
{site}
{chr(10).join(reversed(closing))}
  </worldbody>
  <actuator>
{motors}
  </actuator>
</mujoco>
"""


def forward_kinematics(q) -> np.ndarray:
    """End-effector position from the DH table (numpy), the check of the MJCF."""
    t = np.eye(4)
    for theta, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        t = t @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
        )
    return t[:3, 3]
