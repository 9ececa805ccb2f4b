"""Generate our own simplified URDFs for xArm6 and Rizon4 (primitive collision geometry).

Kinematics: vendor-published joint origins (UFACTORY xArm6 DH / xarm_description;
Flexiv flexiv_description rizon4_joints_links.xacro, newest revision == MuJoCo Menagerie
flexiv_rizon4). Geometry: cylinders/boxes sized from per-link extents of the vendors' meshes
(UFACTORY xarm_description STL, Flexiv convex collision hulls; measured once, not shipped). Masses: vendor values; inertia tensors are
computed here from our primitives (uniform density per link).
"""

import math
import os
import sys

import numpy as np


def rot_z_to(d):
    """rpy (URDF fixed-axis, R = Rz Ry Rx) of a rotation taking +z onto unit vector d."""
    d = np.asarray(d, float)
    d = d / np.linalg.norm(d)
    z = np.array([0, 0, 1.0])
    v = np.cross(z, d)
    c = float(z @ d)
    if np.linalg.norm(v) < 1e-12:
        R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        R = np.eye(3) + vx + vx @ vx * (1 / (1 + c))
    return R


def rpy_from_R(R):
    # R = Rz(y) Ry(p) Rx(r)
    p = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(p)) > 1e-9:
        r = math.atan2(R[2, 1], R[2, 2])
        y = math.atan2(R[1, 0], R[0, 0])
    else:
        r = math.atan2(-R[1, 2], R[1, 1])
        y = 0.0
    return r, p, y


def fmt(v):
    return " ".join(f"{x:.10g}" if abs(x) > 1e-12 else "0" for x in v)


def cyl(p0, p1, r):
    p0 = np.asarray(p0, float)
    p1 = np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))
    return dict(
        kind="cylinder",
        center=(p0 + p1) / 2,
        R=rot_z_to(p1 - p0),
        radius=r,
        length=length,
        vol=math.pi * r * r * length,
    )


def box(center, size):
    size = np.asarray(size, float)
    return dict(
        kind="box", center=np.asarray(center, float), R=np.eye(3), size=size, vol=float(np.prod(size))
    )


def prim_inertia(p, m):
    if p["kind"] == "cylinder":
        r, h = p["radius"], p["length"]
        inertia = np.diag([m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2])
    else:
        a, b, c = p["size"]
        inertia = np.diag([m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12])
    return p["R"] @ inertia @ p["R"].T


def inertial(prims, mass):
    vols = np.array([p["vol"] for p in prims])
    ms = mass * vols / vols.sum()
    com = sum(m * p["center"] for m, p in zip(ms, prims, strict=True)) / mass
    inertia = np.zeros((3, 3))
    for m, p in zip(ms, prims, strict=True):
        d = p["center"] - com
        inertia += prim_inertia(p, m) + m * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


def geom_xml(p):
    rpy = rpy_from_R(p["R"])
    if p["kind"] == "cylinder":
        g = f'<cylinder radius="{p["radius"]:.4g}" length="{p["length"]:.4g}"/>'
    else:
        g = f'<box size="{fmt(p["size"])}"/>'
    return f'<origin xyz="{fmt(p["center"])}" rpy="{fmt(rpy)}"/>\n        <geometry>{g}</geometry>'


def link_xml(name, prims, mass, material):
    out = [f'  <link name="{name}">']
    if prims:
        com, i3 = inertial(prims, mass)
        out.append(
            f'    <inertial>\n      <origin xyz="{fmt(com)}" rpy="0 0 0"/>\n      <mass value="{mass}"/>\n'
            f'      <inertia ixx="{i3[0, 0]:.6g}" ixy="{i3[0, 1]:.6g}" ixz="{i3[0, 2]:.6g}" iyy="{i3[1, 1]:.6g}" '
            f'iyz="{i3[1, 2]:.6g}" izz="{i3[2, 2]:.6g}"/>\n    </inertial>'
        )
        for p in prims:
            out.append(
                f'    <visual>\n        {geom_xml(p)}\n        <material name="{material}"/>\n    </visual>'
            )
        for p in prims:
            out.append(f"    <collision>\n        {geom_xml(p)}\n    </collision>")
    out.append("  </link>")
    return "\n".join(out)


def joint_xml(name, jtype, parent, child, xyz, rpy, axis=None, lim=None):
    s = [
        f'  <joint name="{name}" type="{jtype}">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>',
    ]
    if axis is not None:
        s.append(f'    <axis xyz="{fmt(axis)}"/>')
    if lim is not None:
        lo, hi, eff, vel = lim
        s.append(f'    <limit lower="{lo:.10g}" upper="{hi:.10g}" effort="{eff}" velocity="{vel}"/>')
    s.append("  </joint>")
    return "\n".join(s)


def robot_xml(name, header, materials, links, joints):
    mats = "\n".join(f'  <material name="{n}"><color rgba="{c}"/></material>' for n, c in materials)
    return (
        f'<?xml version="1.0"?>\n{header}\n<robot name="{name}">\n{mats}\n'
        + "\n".join(links)
        + "\n"
        + "\n".join(joints)
        + "\n</robot>\n"
    )


PI = math.pi
# ---------------------------------------------------------------- xArm6
XARM6_HEADER = """<!--
  xArm6 (UFACTORY), 6-DoF: OUR OWN SIMPLIFIED MODEL for lerobot-embodisteer.
  NOT the vendor's URDF. Generated by scripts/generate_own_urdfs.py: edit that, not this file.
  * Kinematics: UFACTORY's published xArm6 modified-DH parameters
    (d1=267, a2=289.48866 (= 284.5 / 53.5 mm offsets), a3=77.5, d4=342.5, a5=76, d6=97 mm),
    written as URDF joint origins in the same frame convention as UFACTORY's xarm_description
    (link_base, link1..link6, link_eef). Joint limits from the xArm6 data sheet:
    J1/J4/J6 +-360 deg, J2 -118..+120 deg, J3 -225..+11 deg, J5 -97..+180 deg; 180 deg/s.
  * Collision/visual geometry: cylinders and boxes sized to the real links' extents.
    No meshes. Good enough for whole-body clearance checks, not for rendering.
  * Inertials: link masses from UFACTORY's xarm_description; inertia tensors computed from
    these primitives at uniform density. Approximate.
  Flange: link_eef (= link6 frame), z out of the tool flange.
-->"""


def xarm6():
    P = {
        "link_base": [
            cyl((0, 0, 0), (0, 0, 0.155), 0.047),
            cyl((0, 0, 0), (0, 0, 0.031), 0.063),
            box((-0.069, 0, 0.031), (0.046, 0.094, 0.062)),
        ],
        "link1": [cyl((0, 0, -0.112), (0, 0, 0), 0.048), cyl((0, -0.057, 0), (0, 0.075, 0), 0.048)],
        "link2": [
            cyl((0, 0, 0.065), (0, 0, 0.119), 0.048),
            box((0, -0.08, 0.092), (0.096, 0.15, 0.054)),
            box((0, -0.14, 0.025), (0.094, 0.16, 0.134)),
            box((0.025, -0.24, 0.0), (0.09, 0.06, 0.12)),
            cyl((0.0535, -0.2845, -0.069), (0.0535, -0.2845, 0.067), 0.046),
        ],
        "link3": [
            cyl((0, 0, 0.057), (0, 0, 0.107), 0.042),
            box((0.06, 0.06, 0.082), (0.12, 0.13, 0.05)),
            cyl((0.0775, 0.041, 0.0075), (0.0775, 0.169, 0.0075), 0.047),
        ],
        "link4": [
            cyl((0, 0, -0.173), (0, 0, -0.105), 0.043),
            box((0, 0.045, -0.07), (0.076, 0.082, 0.075)),
            cyl((0, 0.005, 0), (0, 0.086, 0), 0.038),
        ],
        "link5": [
            cyl((0, 0, -0.004), (0, 0, 0.058), 0.037),
            box((0.038, 0, 0.01), (0.076, 0.072, 0.09)),
            cyl((0.076, -0.035, 0), (0.076, 0.069, 0), 0.037),
        ],
        "link6": [cyl((0, 0, -0.028), (0, 0, 0), 0.037)],
    }
    M = {
        "link_base": 2.7,
        "link1": 2.16,
        "link2": 1.71,
        "link3": 1.384,
        "link4": 1.115,
        "link5": 1.275,
        "link6": 0.1096,
    }
    links = [link_xml(n, P[n], M[n], "white" if n != "link6" else "silver") for n in P] + [
        '  <link name="link_eef"/>'
    ]
    d = math.radians
    J = [
        ("joint1", "link_base", "link1", (0, 0, 0.267), (0, 0, 0), (-2 * PI, 2 * PI, 50.0, 3.14)),
        ("joint2", "link1", "link2", (0, 0, 0), (-PI / 2, 0, 0), (d(-118), d(120), 50.0, 3.14)),
        ("joint3", "link2", "link3", (0.0535, -0.2845, 0), (0, 0, 0), (d(-225), d(11), 32.0, 3.14)),
        ("joint4", "link3", "link4", (0.0775, 0.3425, 0), (-PI / 2, 0, 0), (-2 * PI, 2 * PI, 32.0, 3.14)),
        ("joint5", "link4", "link5", (0, 0, 0), (PI / 2, 0, 0), (d(-97), d(180), 32.0, 3.14)),
        ("joint6", "link5", "link6", (0.076, 0.097, 0), (-PI / 2, 0, 0), (-2 * PI, 2 * PI, 20.0, 3.14)),
    ]
    joints = [joint_xml(n, "revolute", p, c, xyz, rpy, (0, 0, 1), lim) for n, p, c, xyz, rpy, lim in J]
    joints.append(joint_xml("joint_eef", "fixed", "link6", "link_eef", (0, 0, 0), (0, 0, 0)))
    return robot_xml(
        "xarm6", XARM6_HEADER, [("white", "1 1 1 1"), ("silver", "0.753 0.753 0.753 1")], links, joints
    )


# ---------------------------------------------------------------- Rizon4
RIZON4_HEADER = """<!--
  Flexiv Rizon 4, 7-DoF: OUR OWN SIMPLIFIED MODEL for lerobot-embodisteer.
  NOT the vendor's URDF. Generated by scripts/generate_own_urdfs.py: edit that, not this file.
  * Kinematics: joint origins and axes of Flexiv's flexiv_description rizon4_joints_links.xacro
    (Apache-2.0; newest revision, joint7 origin -0.015 0.073 0.11, identical to MuJoCo Menagerie
    flexiv_rizon4), flange 0.081 m beyond joint7 (link7_to_flange, rpy 0 0 -pi).
    Joint limits: Rizon 4 data sheet / flexiv_description (J1 +-160, J2 +-130, J3 +-170,
    J4 -107..+154, J5 +-170, J6 -80..+260, J7 +-170 deg).
  * Collision/visual geometry: cylinders sized to the real links' extents (Flexiv's convex
    collision hulls). No meshes. Good enough for whole-body clearance checks, not for rendering.
  * Inertials: link masses from flexiv_description; inertia tensors computed from these
    primitives at uniform density. Approximate.
  Flange: flange (z out of the tool flange).
-->"""


def rizon4():
    P = {
        "base_link": [cyl((0, 0, 0), (0, 0, 0.15), 0.08)],
        "link1": [cyl((0, 0, 0), (0, 0, 0.21), 0.062), cyl((0, -0.063, 0.21), (0, 0.062, 0.21), 0.062)],
        "link2": [cyl((0, -0.017, 0), (0, 0.089, 0), 0.061), cyl((0, 0.035, 0), (0, 0.035, 0.205), 0.054)],
        "link3": [
            cyl((0, 0, 0), (0, 0, 0.19), 0.054),
            cyl((-0.02, -0.051, 0.19), (-0.02, 0.055, 0.19), 0.052),
        ],
        "link4": [
            cyl((0, -0.027, 0), (0, 0.083, 0), 0.052),
            cyl((-0.02, 0.025, 0), (-0.02, 0.025, 0.195), 0.054),
        ],
        "link5": [cyl((0, 0, 0), (0, 0, 0.19), 0.05), cyl((0, -0.055, 0.19), (0, 0.05, 0.19), 0.05)],
        "link6": [
            cyl((0, 0, 0), (0, 0.06, 0), 0.052),
            cyl((0.01, 0.065, 0), (0.01, 0.065, 0.11), 0.06),
            cyl((-0.05, 0.073, 0.11), (0.072, 0.073, 0.11), 0.052),
        ],
        "link7": [cyl((0, 0, 0), (0, 0, 0.081), 0.05)],
    }
    M = {
        "base_link": 3.7,
        "link1": 3.7,
        "link2": 2.7,
        "link3": 2.4,
        "link4": 2.4,
        "link5": 2.4,
        "link6": 2.1,
        "link7": 0.8,
    }
    links = [link_xml(n, P[n], M[n], "light_grey") for n in P] + ['  <link name="flange"/>']
    d = math.radians
    J = [
        ("joint1", "base_link", "link1", (0, 0, 0.155), (0, 0, -PI), (d(-160), d(160), 123, 2.0944)),
        ("joint2", "link1", "link2", (0, 0.03, 0.21), (0, 0, 0), (d(-130), d(130), 123, 2.0944)),
        ("joint3", "link2", "link3", (0, 0.035, 0.205), (0, 0, 0), (d(-170), d(170), 64, 2.4435)),
        ("joint4", "link3", "link4", (-0.02, -0.03, 0.19), (0, 0, -PI), (d(-107), d(154), 64, 2.4435)),
        ("joint5", "link4", "link5", (-0.02, 0.025, 0.195), (0, 0, -PI), (d(-170), d(170), 39, 4.8869)),
        ("joint6", "link5", "link6", (0, 0.03, 0.19), (0, 0, 0), (d(-80), d(260), 39, 4.8869)),
        ("joint7", "link6", "link7", (-0.015, 0.073, 0.11), (0, -PI / 2, 0), (d(-170), d(170), 39, 4.8869)),
    ]
    AX = {
        "joint1": (0, 0, 1),
        "joint2": (0, 1, 0),
        "joint3": (0, 0, 1),
        "joint4": (0, 1, 0),
        "joint5": (0, 0, 1),
        "joint6": (0, 1, 0),
        "joint7": (0, 0, 1),
    }
    joints = [joint_xml(n, "revolute", p, c, xyz, rpy, AX[n], lim) for n, p, c, xyz, rpy, lim in J]
    joints.append(joint_xml("link7_to_flange", "fixed", "link7", "flange", (0, 0, 0.081), (0, 0, -PI)))
    return robot_xml("rizon4", RIZON4_HEADER, [("light_grey", "0.8 0.8 0.8 1")], links, joints)


if __name__ == "__main__":
    default = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "configs", "models")
    out = sys.argv[1] if len(sys.argv) > 1 else default
    for rel, text in (("xarm6/xarm6.urdf", xarm6()), ("rizon4/rizon4.urdf", rizon4())):
        with open(os.path.join(out, rel), "w") as fh:
            fh.write(text)
    print("wrote", f"{out}/xarm6/xarm6.urdf", f"{out}/rizon4/rizon4.urdf")
