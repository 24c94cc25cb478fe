"""Generate ur5_like.urdf: a 6-DOF arm with UR5 kinematics (published standard DH parameters)
and an eye-in-hand camera frame. Run `python -m uvs_plugins.sapien_sim.make_urdf` to rewrite
the shipped file; the package ships the generated file, not this script's output at import time.

Why joint origins look like this: standard DH gives T = prod_i Rz(q_i) C_i with the constant
part C_i = Tz(d_i) Tx(a_i) Rx(alpha_i). A URDF joint is origin * Rz(q), so joint i's origin is
C_(i-1) (identity for joint 1) and a fixed `flange` joint carries C_6: URDF forward kinematics
then equals the DH chain exactly. Link i's frame is the DH frame i-1 rotated by q_i.

No collision shapes: the arm never touches anything, and none means no self-collision trouble.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

D = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
A = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
ALPHA = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]
MASS = [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]
# Centres of mass in DH frame i (Universal Robots' published dynamics table for the UR5).
COM_DH = [[0, -0.02561, 0.00193], [0.2125, 0, 0.11336], [0.15, 0, 0.0265],
          [0, -0.0018, 0.01634], [0, 0.0018, 0.01634], [0, 0, -0.001159]]
RADIUS = [0.06, 0.054, 0.045, 0.04, 0.04, 0.032]  # visual radius and inertia cylinder radius
EFFORT = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]  # N m, UR5 joint torque class
LIMIT = [2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi]  # elbow: +-pi
VELOCITY = 3.15  # rad/s
CAMERA_XYZ = (0.0, -0.045, 0.035)  # camera_optical origin in the flange frame, m
GREY, BLUE, BLACK = "0.62 0.64 0.66 1", "0.18 0.32 0.52 1", "0.06 0.06 0.07 1"


def constant_part(i: int) -> np.ndarray:
    """C_i = Tz(d_i) Tx(a_i) Rx(alpha_i) of DH row i (0-based), shape (4, 4)."""
    c, s = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    return np.array([[1, 0, 0, A[i]], [0, c, -s, 0], [0, s, c, D[i]], [0, 0, 0, 1.0]])


def rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(pitch)) < 1e-9:
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking +z onto `direction` (cylinders in URDF lie along z)."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def origin(xyz, R=None) -> str:
    r, p, y = rpy_of(np.eye(3) if R is None else np.asarray(R))
    return f'<origin xyz="{xyz[0]:.12g} {xyz[1]:.12g} {xyz[2]:.12g}" rpy="{r:.17g} {p:.17g} {y:.17g}"/>'


def cylinder(p0, p1, radius: float, color: str) -> str:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))
    return (f'<visual>{origin((p0 + p1) / 2, z_to(p1 - p0))}<geometry><cylinder radius="{radius:.4g}" '
            f'length="{length:.6g}"/></geometry><material name="c"><color rgba="{color}"/></material></visual>')


def box(center, size, color: str) -> str:
    return (f'<visual>{origin(center)}<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
            f'<material name="c"><color rgba="{color}"/></material></visual>')


def inertial(mass: float, com, axis, length: float, radius: float) -> str:
    """A solid cylinder's inertia about its centre, along `axis` (plausible, not measured)."""
    R = z_to(np.asarray(axis, float))
    transverse = mass * (3 * radius**2 + length**2) / 12
    inertia = R @ np.diag([transverse, transverse, mass * radius**2 / 2]) @ R.T
    entries = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    attributes = " ".join(f'{name}="{inertia[index]:.6g}"' for name, index in entries.items())
    return f'<inertial>{origin(com)}<mass value="{mass}"/><inertia {attributes}/></inertial>'


def arm_link(i: int) -> str:
    """Link i+1 in its own frame: a housing on its joint axis, then the d and a segments of C_i."""
    C = constant_part(i)
    knee, end = np.array([0, 0, D[i]]), C[:3, 3]
    r = RADIUS[i]
    parts = [cylinder([0, 0, -r], [0, 0, r], r, BLUE)]
    if abs(D[i]) > 1e-9:
        parts.append(cylinder([0, 0, 0], knee, r * 0.8, GREY))
    if abs(A[i]) > 1e-9:
        parts.append(cylinder(knee, end, r * 0.8, GREY))
    longest = end - [0, 0, 0] if np.linalg.norm(end) > 1e-9 else np.array([0, 0, 1.0])
    com = (C @ np.array([*COM_DH[i], 1.0]))[:3]
    length = max(float(np.linalg.norm(end)), 2 * r)
    return f'<link name="link{i + 1}">{inertial(MASS[i], com, longest, length, r)}' + "".join(parts) + "</link>"


def revolute(i: int, parent: str) -> str:
    C = constant_part(i - 1) if i > 0 else np.eye(4)
    return (f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/><child link="link{i + 1}"/>'
            f'{origin(C[:3, 3], C[:3, :3])}<axis xyz="0 0 1"/>'
            f'<limit lower="{-LIMIT[i]:.17g}" upper="{LIMIT[i]:.17g}" effort="{EFFORT[i]}" velocity="{VELOCITY}"/>'
            f'<dynamics damping="0" friction="0"/></joint>')


def urdf_text() -> str:
    parts = ['<?xml version="1.0"?>',
             "<!-- generated by uvs_plugins/sapien_sim/make_urdf.py: UR5 DH kinematics, primitive visuals -->",
             '<robot name="ur5_like">',
             f'<link name="base_link">{inertial(4.0, [0, 0, 0.03], [0, 0, 1], 0.06, 0.075)}'
             f'{cylinder([0, 0, 0], [0, 0, 0.05], 0.075, GREY)}</link>']
    for i in range(6):
        parts.append(revolute(i, "base_link" if i == 0 else f"link{i}"))
        parts.append(arm_link(i))
    C6 = constant_part(5)
    cx, cy, cz = CAMERA_XYZ
    parts.append(f'<joint name="flange_joint" type="fixed"><parent link="link6"/><child link="flange"/>'
                 f'{origin(C6[:3, 3], C6[:3, :3])}</joint>')
    # The flange carries a bracket out to the camera body, which sits just behind the optical frame.
    parts.append(f'<link name="flange">{inertial(0.05, [cx / 2, cy / 2, 0.01], [0, 0, 1], 0.02, 0.02)}'
                 f'{cylinder([0, 0, -0.005], [0, 0, 0.005], 0.032, GREY)}'
                 f'{box([cx / 2, cy / 2, 0.01], [0.03, abs(cy) + 0.03, 0.02], GREY)}</link>')
    parts.append(f'<joint name="camera_joint" type="fixed"><parent link="flange"/><child link="camera_optical"/>'
                 f'{origin(CAMERA_XYZ)}</joint>')
    parts.append(f'<link name="camera_optical">{inertial(0.1, [0, 0, -0.015], [0, 0, 1], 0.03, 0.02)}'
                 f'{box([0, 0, -0.017], [0.05, 0.035, 0.03], BLACK)}</link>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def main() -> None:
    path = Path(__file__).with_name("ur5_like.urdf")
    path.write_text(urdf_text())
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
