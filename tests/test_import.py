"""``Robot.from_urdf`` / ``Robot.from_mjcf``: robots read from model files.

The files are written here, the way other tools write them (a CAD exporter's URDF with meshes
and fixed sensor links, a hand-written MJCF in degrees with default classes), not by this
project's exporter. Their dynamics are checked against the simulators that read the same text:
Pinocchio (``buildModelFromXML``: it folds fixed joints the same way; ``crba``, ``rnea``,
``aba``, frame Jacobians) and MuJoCo (``mj_forward``: ``qM``, ``qfrc_bias``, ``qacc``). Then the
round trips through ``to_urdf`` / ``to_mjcf``, and every refusal, matched by its message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

import brachiation as br

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

EPS_FRICTION = 0.01  # the core's FRICTION_SMOOTHING, rad/s


# --- a tiny model description, and writers in other tools' styles ---------------------------


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's ``Rz(y)·Ry(p)·Rx(r)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass
class J:
    """A revolute joint."""

    name: str
    axis: tuple
    lower: float = -2.5
    upper: float = 2.5
    effort: float = 0.0  # > 0: actuated
    velocity: float = 8.0
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0
    gear: float = 1.0  # MJCF motor gear (the torque limit is gear · ctrl bound)


@dataclass
class B:
    """A body: its pose in the parent's frame at q = 0, its joint (None: fixed) and inertial."""

    name: str
    parent: str
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    joint: J | None = None
    mass: float | None = None
    com: tuple = (0.0, 0.0, 0.0)
    com_rpy: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # ixx iyy izz ixy ixz iyz
    mesh: str | None = None
    children: list = field(default_factory=list)


def f(x: float) -> str:
    return repr(float(x))


def v3(v) -> str:
    return " ".join(f(x) for x in v)


def write_urdf(bodies: list[B], name="arm", root="base_link", transmissions=True) -> str:
    """URDF as a CAD exporter writes it: a base link, meshes, materials, ROS transmissions."""
    out = ['<?xml version="1.0" encoding="utf-8"?>', "<!-- exported from CAD -->"]
    out.append(f'<robot name="{name}" xmlns:drake="http://drake.mit.edu">')
    out.append('  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>')
    out.append(
        f'  <link name="{root}"><visual><geometry><box size="0.1 0.1 0.05"/></geometry>'
        "</visual></link>"
    )
    for b in bodies:
        out.append(f'  <link name="{b.name}">')
        if b.mass is not None:
            ixx, iyy, izz, ixy, ixz, iyz = b.inertia
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{v3(b.com)}" rpy="{v3(b.com_rpy)}"/>')
            out.append(f'      <mass value="{f(b.mass)}"/>')
            out.append(
                f'      <inertia ixx="{f(ixx)}" ixy="{f(ixy)}" ixz="{f(ixz)}" iyy="{f(iyy)}" '
                f'iyz="{f(iyz)}" izz="{f(izz)}"/>'
            )
            out.append("    </inertial>")
        if b.mesh:
            for tag in ("visual", "collision"):
                out.append(f'    <{tag}><origin xyz="0 0 0" rpy="0 0 0"/><geometry>')
                out.append(
                    f'      <mesh filename="package://arm/meshes/{b.mesh}.stl" '
                    'scale="0.001 0.001 0.001"/>'
                )
                out.append(f'    </geometry><material name="grey"/></{tag}>')
        out.append("  </link>")
        j = b.joint
        jname = j.name if j else f"{b.name}_fixed"
        out.append(f'  <joint name="{jname}" type="{"revolute" if j else "fixed"}">')
        out.append(f'    <parent link="{b.parent}"/>')
        out.append(f'    <child link="{b.name}"/>')
        out.append(f'    <origin xyz="{v3(b.xyz)}" rpy="{v3(b.rpy)}"/>')
        if j:
            out.append(f'    <axis xyz="{v3(j.axis)}"/>')
            out.append(
                f'    <limit lower="{f(j.lower)}" upper="{f(j.upper)}" effort="{f(j.effort)}" '
                f'velocity="{f(j.velocity)}"/>'
            )
            out.append(f'    <dynamics damping="{f(j.damping)}" friction="{f(j.friction)}"/>')
        out.append("  </joint>")
    if transmissions:
        for b in bodies:
            j = b.joint
            if j and j.effort > 0:
                out.append(f'  <transmission name="{j.name}_trans">')
                out.append("    <type>transmission_interface/SimpleTransmission</type>")
                out.append(f'    <joint name="{j.name}">')
                out.append(
                    "      <hardwareInterface>hardware_interface/EffortJointInterface"
                    "</hardwareInterface>"
                )
                out.append("    </joint>")
                out.append(f'    <actuator name="{j.name}_motor">')
                out.append("      <mechanicalReduction>1</mechanicalReduction>")
                if j.armature:
                    out.append(f'      <drake:rotor_inertia value="{f(j.armature / 4)}"/>')
                    out.append('      <drake:gear_ratio value="2"/>')
                out.append("    </actuator>")
                out.append("  </transmission>")
    out.append("</robot>")
    return "\n".join(out)


def orientation(rpy, orient: str) -> str:
    """A body's orientation attribute, in one of MJCF's five ways (angles in degrees)."""
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_matrix(rpy_matrix(rpy))
    if orient == "XYZ":  # eulerseq="XYZ": fixed axes, URDF's rpy
        return f'euler="{v3(np.degrees(rpy))}"'
    if orient == "xyz":  # MuJoCo's default: rotating axes (scipy's upper case)
        return f'euler="{v3(rot.as_euler("XYZ", degrees=True))}"'
    if orient == "quat":
        x, y, z, w = rot.as_quat()
        return f'quat="{v3((w, x, y, z))}"'
    if orient == "axisangle":
        rv = rot.as_rotvec()
        angle = np.linalg.norm(rv)
        axis = rv / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
        return f'axisangle="{v3(axis)} {f(np.degrees(angle))}"'
    m = rot.as_matrix()
    return f'xyaxes="{v3(m[:, 0] * 2)} {v3(m[:, 1] + 0.3 * m[:, 0])}"'  # not orthonormal


def write_mjcf(
    bodies: list[B], gravity=(0, 0, -9.81), frictionloss=True, sites=(), orient="XYZ"
) -> str:
    """MJCF as written by hand: degrees, ``eulerseq="XYZ"`` (URDF's rpy), a default class
    for the arm's joints (damping, armature, axis) taken through ``childclass``, explicit
    inertials (``fullinertia`` rotated into the body, or ``diaginertia`` with ``euler``),
    motors with gears, and visual geoms that carry no mass."""
    deg = 180.0 / math.pi
    default_axis = bodies[[b.joint is not None for b in bodies].index(True)].joint.axis
    out = ['<mujoco model="arm">']
    seq = ' eulerseq="XYZ"' if orient == "XYZ" else ""
    out.append(f'  <compiler angle="degree"{seq} inertiafromgeom="false"/>')
    out.append(
        f'  <option gravity="{v3(gravity)}" timestep="0.002"><flag contact="disable"/></option>'
    )
    out.append("  <default>")
    out.append('    <geom type="capsule" size="0.02" rgba="0.7 0.7 0.7 1"/>')
    out.append('    <default class="arm">')
    out.append(f'      <joint type="hinge" axis="{v3(default_axis)}" damping="0" armature="0"/>')
    out.append('      <default class="wrist"><joint damping="0.0"/></default>')
    out.append("    </default>")
    out.append("  </default>")
    out.append("  <worldbody>")
    out.append('    <light pos="0 0 3"/>')
    out.append('    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -1"/>')
    names = {b.name: b for b in bodies}

    def emit(b: B, indent: str, top: bool):
        cls = ' childclass="arm"' if top else ""
        out.append(
            f'{indent}<body name="{b.name}" pos="{v3(b.xyz)}" {orientation(b.rpy, orient)}{cls}>'
        )
        j = b.joint
        if j:
            attrs = f'name="{j.name}" range="{f(j.lower * deg)} {f(j.upper * deg)}"'
            if tuple(j.axis) != tuple(default_axis):
                attrs += f' axis="{v3(j.axis)}"'
            if j.damping:
                attrs += f' damping="{f(j.damping)}"'
            if j.armature:
                attrs += f' armature="{f(j.armature)}"'
            if j.friction and frictionloss:
                attrs += f' frictionloss="{f(j.friction)}"'
            if j.name.startswith("wrist"):
                attrs += ' class="wrist"'
            out.append(f"{indent}  <joint {attrs}/>")
        if b.mass is not None:
            ixx, iyy, izz, ixy, ixz, iyz = b.inertia
            if ixy == ixz == iyz == 0.0:
                out.append(
                    f'{indent}  <inertial pos="{v3(b.com)}" '
                    f'euler="{v3(np.array(b.com_rpy) * deg)}" '
                    f'mass="{f(b.mass)}" diaginertia="{f(ixx)} {f(iyy)} {f(izz)}"/>'
                )
            else:
                r = rpy_matrix(b.com_rpy)
                i_loc = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
                m = r @ i_loc @ r.T
                full = [m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]
                out.append(
                    f'{indent}  <inertial pos="{v3(b.com)}" mass="{f(b.mass)}" '
                    f'fullinertia="{v3(full)}"/>'
                )
        if b.mesh:
            out.append(
                f'{indent}  <geom type="sphere" size="0.03" contype="0" conaffinity="0" mass="0"/>'
            )
        for s_name, s_body, s_pos in sites:
            if s_body == b.name:
                out.append(f'{indent}  <site name="{s_name}" pos="{v3(s_pos)}"/>')
        for c in bodies:
            if c.parent == b.name:
                emit(c, indent + "  ", False)
        out.append(f"{indent}</body>")

    for b in bodies:
        if b.parent not in names:
            emit(b, "    ", True)
    out.append("  </worldbody>")
    out.append("  <actuator>")
    for b in bodies:
        j = b.joint
        if j and j.effort > 0:
            c = j.effort / j.gear
            out.append(
                f'    <motor name="{j.name}_motor" joint="{j.name}" gear="{f(j.gear)}" '
                f'ctrlrange="{f(-c)} {f(c)}"/>'
            )
    out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out)


HALF_PI = math.pi / 2
MIDDLE_RPY = (0.2, HALF_PI, 0.0)
LOWER_RPY = (0.0, 0.0, -0.4)


def arm3() -> list[B]:
    """A 3-link arm hanging from a bar along the world's x: joint axes along x (it swings in
    the y–z plane, gravity −z), joints turned by rpy (one about y, its axis compensating), off-
    axis COMs with rotated full inertias, an IMU and a battery on fixed links, a hook at the
    end (the gripper), meshes everywhere."""
    return [
        B("mount", "base_link", xyz=(0.1, 0.2, 1.5), rpy=(0.0, 0.0, 0.0)),
        B(
            "upper",
            "mount",
            xyz=(0.0, 0.0, 0.0),
            rpy=(0.3, 0.0, 0.0),
            joint=J("shoulder", (1, 0, 0), lower=-3.0, upper=3.0, velocity=12.0, damping=0.03),
            mass=1.2,
            com=(0.012, 0.004, -0.15),
            com_rpy=(0.1, 0.2, 0.3),
            inertia=(0.011, 0.012, 0.003, 0.0004, 0.0003, 0.0002),
            mesh="upper",
        ),
        B(
            "imu",
            "upper",
            xyz=(0.02, 0.01, -0.05),
            rpy=(0.0, 0.4, 1.0),
            mass=0.05,
            com=(0.001, 0.0, 0.002),
            inertia=(1e-5, 2e-5, 2e-5, 0, 0, 0),
        ),
        B(
            "middle",
            "upper",
            xyz=(0.03, 0.0, -0.32),
            rpy=MIDDLE_RPY,
            joint=J(
                "elbow",
                tuple(rpy_matrix(MIDDLE_RPY).T @ [1, 0, 0]),
                effort=8.0,
                velocity=6.0,
                damping=0.05,
                armature=0.002,
                gear=2.0,
            ),
            mass=0.9,
            com=(0.11, 0.01, 0.005),
            inertia=(0.002, 0.008, 0.0085, 0.0, 0.0, 0.0),
            com_rpy=(0.0, 0.0, 0.25),
            mesh="middle",
        ),
        B(
            "battery",
            "middle",
            xyz=(0.1, -0.02, 0.03),
            mass=0.3,
            com=(0.0, 0.0, 0.01),
            inertia=(2e-4, 1e-4, 2.5e-4, 0.0, 0.0, 0.0),
        ),
        B(
            "lower",
            "middle",
            xyz=(0.25, 0.0, 0.0),
            rpy=LOWER_RPY,
            joint=J(
                "wrist",
                tuple(rpy_matrix(LOWER_RPY).T @ rpy_matrix(MIDDLE_RPY).T @ [1, 0, 0]),
                lower=-2.0,
                upper=2.2,
                effort=3.0,
                velocity=10.0,
                armature=0.001,
            ),
            mass=0.5,
            com=(0.1, -0.01, 0.0),
            inertia=(0.0004, 0.002, 0.0021, 0.0, 0.0, 0.0001),
            mesh="lower",
        ),
        B(
            "hook",
            "lower",
            xyz=(0.22, 0.01, 0.0),
            mass=0.08,
            com=(0.01, 0.0, 0.0),
            inertia=(2e-5, 2e-5, 3e-5, 0, 0, 0),
            mesh="hook",
        ),
    ]


def arm2() -> list[B]:
    """A 2-link robot swinging in the x–z plane (axes along y, as most arms are drawn), the
    grip offset from the base, a fixed hook with no mass of its own at the end."""
    return [
        B(
            "link1",
            "base_link",
            xyz=(0.0, 0.0, 2.0),
            rpy=(0.0, 0.0, 0.0),
            joint=J("j1", (0, 1, 0), lower=-3.0, upper=3.0, damping=0.044),
            mass=1.1,
            com=(0.0, 0.003, -0.2),
            inertia=(0.02, 0.0205, 0.001, 0.0, 0.0, 0.0),
        ),
        B(
            "link2",
            "link1",
            xyz=(0.0, 0.0, -0.4),
            rpy=(0.0, 0.0, 0.0),
            joint=J("j2", (0, 1, 0), effort=6.0, damping=0.06, armature=0.003),
            mass=0.7,
            com=(0.01, 0.0, -0.18),
            inertia=(0.01, 0.0105, 0.0008, 0.0, 0.0, 0.0),
            mesh="link2",
        ),
        B("hand", "link2", xyz=(0.0, 0.0, -0.38)),
    ]


ROBOTS = {"arm2": (arm2, "hand", (0, 1, 0)), "arm3": (arm3, "hook", (1, 0, 0))}


def plane_axes(n, gravity=(0.0, 0.0, -9.81)):
    n = np.asarray(n, float) / np.linalg.norm(n)
    g = np.asarray(gravity, float)
    gp = g - n * (g @ n)
    ey = -gp / np.linalg.norm(gp)
    return np.cross(ey, n), ey


def states(robot, k=12, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        lo, hi = np.asarray(robot.q_min), np.asarray(robot.q_max)
        q = rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))
        yield q, rng.uniform(-3, 3, robot.n), rng.uniform(-1, 1, robot.n_actuated)


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def actuation(robot) -> np.ndarray:
    """B (n, nu): the actuated joints' columns of the identity."""
    return np.eye(robot.n)[:, [i for i, a in enumerate(robot.actuated) if a]]


def friction_force(robot, qd):
    return -np.asarray(robot.damping) * qd - np.asarray(robot.friction) * np.tanh(qd / EPS_FRICTION)


# --- against Pinocchio ---------------------------------------------------------------------


def pin_q(model, q):
    """Pinocchio's configuration of the joint angles (continuous joints are (cos, sin))."""
    out = pin.neutral(model)
    for jm in model.joints[1:]:
        a = q[jm.idx_v]
        if jm.nq == 2:
            out[jm.idx_q : jm.idx_q + 2] = (math.cos(a), math.sin(a))
        else:
            out[jm.idx_q] = a
    return out


@pytest.mark.parametrize("which", ["arm2", "arm3"])
def test_urdf_matches_pinocchio(which):
    make, tip, axis = ROBOTS[which]
    bodies = make()
    text = write_urdf(bodies)
    robot = br.Robot.from_urdf(text, tip=tip)
    model = pin.buildModelFromXML(text)
    assert model.nv == robot.n
    # URDF cannot carry a passive joint's armature; Drake's rotor inertia is read by us only.
    arm = [b.joint.armature for b in bodies if b.joint]
    model.armature = np.array(arm)
    data = model.createData()
    fid = model.getFrameId(tip)
    pin.forwardKinematics(model, data, pin.neutral(model))
    origin = data.oMi[1].translation.copy()
    ex, ey = plane_axes(axis)
    proj = np.vstack([ex, ey])
    worst = {"M": 0.0, "bias": 0.0, "fd": 0.0, "tip": 0.0, "jac": 0.0}
    for q, qd, tau in states(robot):
        qp = pin_q(model, q)
        m = pin.crba(model, data, qp)
        m = np.triu(m) + np.triu(m, 1).T
        worst["M"] = max(worst["M"], rel(robot.mass_matrix(q), m))
        worst["bias"] = max(
            worst["bias"], rel(robot.bias(q, qd), pin.rnea(model, data, qp, qd, np.zeros(robot.n)))
        )
        gen = actuation(robot) @ tau + friction_force(robot, qd)
        worst["fd"] = max(
            worst["fd"], rel(robot.forward_dynamics(q, qd, tau), pin.aba(model, data, qp, qd, gen))
        )
        pin.framesForwardKinematics(model, data, qp)
        p = data.oMf[fid].translation
        worst["tip"] = max(worst["tip"], rel(robot.tip(q), proj @ (p - origin)))
        jac = pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        worst["jac"] = max(worst["jac"], rel(robot.tip_jacobian(q), proj @ jac))
    print(which, "pinocchio", worst)
    assert max(worst.values()) <= 1e-9, worst


# --- against MuJoCo ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("which", "orient"),
    [
        ("arm2", "XYZ"),
        ("arm3", "XYZ"),
        ("arm3", "xyz"),
        ("arm3", "quat"),
        ("arm3", "axisangle"),
        ("arm3", "xyaxes"),
    ],
)
def test_mjcf_matches_mujoco(which, orient):
    make, tip, axis = ROBOTS[which]
    bodies = make()
    # MuJoCo's frictionloss is a constraint (it sticks), the core's Coulomb law is smooth:
    # the comparison leaves it out (it is read: test_mjcf_reads_joint_properties).
    text = write_mjcf(bodies, frictionloss=False, orient=orient)
    robot = br.Robot.from_mjcf(text, tip=tip)
    model = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(model)
    assert model.nv == robot.n
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip)
    mujoco.mj_forward(model, data)
    origin = data.xanchor[0].copy()
    ex, ey = plane_axes(axis)
    proj = np.vstack([ex, ey])
    gears = np.array([b.joint.gear for b in bodies if b.joint and b.joint.effort > 0])
    worst = {"M": 0.0, "bias": 0.0, "qacc": 0.0, "tip": 0.0, "jac": 0.0}
    for q, qd, tau in states(robot, seed=1):
        data.qpos[:] = q
        data.qvel[:] = qd
        data.ctrl[:] = tau / gears
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        worst["M"] = max(worst["M"], rel(robot.mass_matrix(q), m))
        worst["bias"] = max(worst["bias"], rel(robot.bias(q, qd), data.qfrc_bias))
        worst["qacc"] = max(worst["qacc"], rel(robot.forward_dynamics(q, qd, tau), data.qacc))
        worst["tip"] = max(worst["tip"], rel(robot.tip(q), proj @ (data.xpos[bid] - origin)))
        jp = np.zeros((3, model.nv))
        mujoco.mj_jacBody(model, data, jp, None, bid)
        worst["jac"] = max(worst["jac"], rel(robot.tip_jacobian(q), proj @ jp))
    print(which, orient, "mujoco", worst)
    assert max(worst.values()) <= 1e-9, worst


@pytest.mark.parametrize("which", ["arm2", "arm3"])
def test_same_robot_from_urdf_and_mjcf(which):
    make, tip, _ = ROBOTS[which]
    a = br.Robot.from_urdf(write_urdf(make()), tip=tip)
    b = br.Robot.from_mjcf(write_mjcf(make()), tip=tip)
    for key in (
        "placements",
        "tip_offset",
        "masses",
        "coms",
        "inertias",
        "armature",
        "damping",
        "friction",
        "q_min",
        "q_max",
        "torque_limit",
    ):
        assert np.allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=1e-12), key
    assert a.actuated == b.actuated
    assert a.g == pytest.approx(b.g, rel=1e-12)
    # MuJoCo's default angle unit is the degree: the same file without `angle` is the same.
    text = write_mjcf(make())
    assert ' angle="degree"' in text
    assert br.Robot.from_mjcf(text.replace(' angle="degree"', ""), tip=tip) == b


def test_urdf_reads_joint_properties():
    robot = br.Robot.from_urdf(write_urdf(arm3()), tip="hook")
    assert robot.actuated == [False, True, True]
    np.testing.assert_allclose(robot.torque_limit, [8.0, 3.0])
    np.testing.assert_allclose(robot.q_min, [-3.0, -2.5, -2.0])
    np.testing.assert_allclose(robot.q_max, [3.0, 2.5, 2.2])
    np.testing.assert_allclose(robot.qd_max, [12.0, 6.0, 10.0])
    np.testing.assert_allclose(robot.damping, [0.03, 0.05, 0.0])
    # rotor inertia 0.0005 · gear ratio 2², as Drake reads it
    np.testing.assert_allclose(robot.armature, [0.0, 0.002, 0.001], rtol=1e-12)
    assert robot.g == pytest.approx(9.81)
    assert robot.link_radius == 0.02
    # The masses fold the fixed IMU into link 1, the battery into link 2, the hook into link 3.
    np.testing.assert_allclose(robot.masses, [1.25, 1.2, 0.58])


def test_mjcf_reads_joint_properties():
    bodies = arm3()
    bodies[1].joint.friction = 0.02
    robot = br.Robot.from_mjcf(write_mjcf(bodies), tip="hook")
    np.testing.assert_allclose(robot.friction, [0.02, 0.0, 0.0])
    np.testing.assert_allclose(robot.q_min, [-3.0, -2.5, -2.0], rtol=1e-14)
    np.testing.assert_allclose(robot.torque_limit, [8.0, 3.0], rtol=1e-14)
    np.testing.assert_allclose(robot.armature, [0.0, 0.002, 0.001])
    np.testing.assert_allclose(robot.qd_max, [15.0, 15.0, 15.0])  # MJCF has no speed limit


def test_tip_site_and_link_radius():
    sites = [("grip_point", "lower", (0.22, 0.01, 0.0))]
    bodies = arm3()
    a = br.Robot.from_mjcf(write_mjcf(bodies, sites=sites), tip="grip_point", link_radius=0.05)
    b = br.Robot.from_mjcf(write_mjcf(bodies), tip="hook")
    np.testing.assert_allclose(a.tip_offset, b.tip_offset, atol=1e-14)
    assert a.link_radius == 0.05


def test_urdf_without_transmissions_actuates_joints_with_effort_but_the_first():
    bodies = arm3()
    bodies[1].joint.effort = 4.0  # the grip has an effort limit, yet stays passive
    robot = br.Robot.from_urdf(write_urdf(bodies, transmissions=False), tip="hook")
    assert robot.actuated == [False, True, True]
    assert robot.armature.tolist() == [0.0, 0.0, 0.0]


def test_sources_path_pathlike_and_text(tmp_path):
    text = write_urdf(arm2())
    p = tmp_path / "arm.urdf"
    p.write_text(text)
    a = br.Robot.from_urdf(text, tip="hand")
    assert br.Robot.from_urdf(p, tip="hand") == a
    assert br.Robot.from_urdf(str(p), tip="hand") == a
    assert br.Robot.from_urdf("\n  " + text, tip="hand") == a
    with pytest.raises(br.ParameterError, match="`source` must be XML text or a path"):
        br.Robot.from_urdf(42)


# --- round trips through the exporters ------------------------------------------------------


def random_robot(seed: int) -> br.Robot:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    placements = np.column_stack(
        [rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-3, 3, n)]
    )
    placements[0, :2] = 0.0
    actuated = rng.random(n) < 0.6
    actuated[int(rng.integers(n))] = True
    q_min = rng.uniform(-3, -0.5, n)
    return br.Robot(
        placements=placements,
        tip_offset=rng.uniform(-0.4, 0.4, 2),
        masses=rng.uniform(0.2, 2, n),
        coms=rng.uniform(-0.2, 0.2, (n, 2)),
        inertias=rng.uniform(0.001, 0.05, n),
        armature=np.where(actuated, rng.uniform(0, 0.01, n), 0.0),
        actuated=actuated.tolist(),
        torque_limit=rng.uniform(1, 10, int(actuated.sum())),
        damping=rng.uniform(0, 0.1, n),
        friction=rng.uniform(0, 0.05, n),
        q_min=q_min,
        q_max=q_min + rng.uniform(1, 5, n),
        qd_max=rng.uniform(5, 20, n),
        g=float(rng.uniform(1, 12)),
        link_radius=0.03,
    )


def same_dynamics(a: br.Robot, b: br.Robot) -> float:
    worst = 0.0
    for q, qd, tau in states(b, k=6, seed=3):
        worst = max(
            worst,
            rel(a.mass_matrix(q), b.mass_matrix(q)),
            rel(a.bias(q, qd), b.bias(q, qd)),
            rel(a.forward_dynamics(q, qd, tau), b.forward_dynamics(q, qd, tau)),
            rel(a.tip(q), b.tip(q)),
            rel(a.tip_jacobian(q), b.tip_jacobian(q)),
        )
    return worst


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_round_trip(fmt, seed):
    robot = br.Robot.paper() if seed == 0 else random_robot(seed)
    if fmt == "urdf":
        back = br.Robot.from_urdf(robot.to_urdf(bars=[(0.5, 0.1)]), link_radius=robot.link_radius)
    else:
        back = br.Robot.from_mjcf(robot.to_mjcf(bars=[(0.5, 0.1)]), link_radius=robot.link_radius)
    assert same_dynamics(back, robot) <= 1e-12
    assert back.actuated == robot.actuated
    assert back.g == pytest.approx(robot.g, rel=1e-15)
    for key in (
        "torque_limit",
        "q_min",
        "q_max",
        "damping",
        "friction",
        "masses",
        "inertias",
        "lengths",
    ):
        np.testing.assert_allclose(
            getattr(back, key), getattr(robot, key), rtol=1e-12, atol=1e-15, err_msg=key
        )
    # URDF carries the armature of actuated joints only (Drake's rotor inertia), MJCF all;
    # MJCF has no speed limit (the default 15 rad/s comes back).
    np.testing.assert_allclose(back.armature, robot.armature, rtol=1e-12, atol=1e-15)
    if fmt == "urdf":
        np.testing.assert_allclose(back.qd_max, robot.qd_max)
    else:
        np.testing.assert_allclose(back.qd_max, 15.0)


# --- refusals ------------------------------------------------------------------------------


def refuses(loader, text, match, **kw):
    with pytest.raises(br.ModelFileError, match=match):
        loader(text, **kw)


def test_branched_tree_needs_a_tip():
    refuses(
        br.Robot.from_urdf,
        write_urdf(arm3()),
        r"the tree branches: it has the leaves `imu`, `battery`, `hook`; pass tip=",
    )
    refuses(br.Robot.from_mjcf, write_mjcf(arm3()), r"the tree branches: it has the leaves .*`imu`")
    # A single leaf is the default tip.
    assert br.Robot.from_urdf(write_urdf(arm2())) == br.Robot.from_urdf(
        write_urdf(arm2()), tip="hand"
    )


def test_unknown_tip():
    refuses(
        br.Robot.from_urdf,
        write_urdf(arm2()),
        r"tip `claw`: no link or site has this name; the file has .*`hand`",
        tip="claw",
    )


def test_tip_fixed_to_the_world():
    refuses(
        br.Robot.from_urdf, write_urdf(arm3()), r"tip `mount`: is fixed to the world", tip="mount"
    )


def test_antiparallel_axis_is_refused():
    bodies = arm2()
    bodies[1].joint.axis = (0, -1, 0)
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"joint `j2`: its axis points opposite to joint `j1`'s; "
        r"flip its axis \(and negate its angle",
    )


def test_non_parallel_axes_are_refused():
    bodies = arm2()
    bodies[1].joint.axis = (0, 1, 0.01)
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"joint `j2`: its axis .* is not parallel to joint `j1`'s",
    )
    refuses(br.Robot.from_mjcf, write_mjcf(bodies), r"joint `j2`: its axis .* is not parallel")


def test_gravity_along_the_axis_is_refused():
    bodies = arm2()
    refuses(
        br.Robot.from_mjcf,
        write_mjcf(bodies, gravity=(0, -9.81, 0)),
        r"gravity: \(0, -9.81, 0\) m/s² has no component in the plane",
    )
    for b in bodies:
        if b.joint:
            b.joint.axis = (0, 0, 1)
    refuses(br.Robot.from_urdf, write_urdf(bodies), r"gravity: .* has no component in the plane")


@pytest.mark.parametrize("kind", ["prismatic", "floating", "planar"])
def test_urdf_non_revolute_joint_in_chain(kind):
    text = write_urdf(arm2()).replace('name="j2" type="revolute"', f'name="j2" type="{kind}"')
    refuses(
        br.Robot.from_urdf,
        text,
        rf"joint `j2`: is a {kind} joint; the chain to the tip may hold only revolute",
    )


@pytest.mark.parametrize("kind", ["slide", "ball"])
def test_mjcf_non_hinge_joint_in_chain(kind):
    text = write_mjcf(arm2()).replace('<joint name="j2"', f'<joint type="{kind}" name="j2"')
    refuses(br.Robot.from_mjcf, text, rf"joint `j2`: is a {kind} joint")


def test_mjcf_free_joint_in_chain():
    text = write_mjcf(arm2()).replace(
        '<joint name="j1"', '<freejoint name="float"/><joint name="j1"'
    )
    refuses(br.Robot.from_mjcf, text, r"body `link1`: has 2 joints")
    text = write_mjcf(arm2()).replace(
        '<joint name="j1"', '<freejoint name="float"/><site name="x1"'
    )
    refuses(br.Robot.from_mjcf, text, r"joint `float`: is a free joint")


def test_branch_off_the_chain_is_refused():
    bodies = arm3()
    bodies[2].joint = J("imu_gimbal", (1, 0, 0))
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"joint `imu_gimbal`: moves link `imu`, a branch off the chain to the tip at link `upper`",
        tip="hook",
    )


def test_missing_inertial_is_refused():
    bodies = arm2()
    bodies[1].mass = None
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"link `link2`: has no <inertial>: a moving link needs its mass",
    )
    refuses(br.Robot.from_mjcf, write_mjcf(bodies), r"body `link2`: has no <inertial>")


def test_mjcf_mass_from_geoms_is_refused():
    # A cable on the hook, drawn with a geom and no <inertial>: under MuJoCo's default
    # inertiafromgeom="auto" its geom has mass, which the file does not state.
    text = write_mjcf(arm3()).replace(' inertiafromgeom="false"', "")
    cable = '<body name="cable" pos="0.1 0 0"><geom type="box" size=".01 .01 .01"/></body>'
    text = text.replace('<body name="hook"', cable + '<body name="hook"')
    refuses(
        br.Robot.from_mjcf,
        text,
        r"body `cable`: has geoms but no <inertial>, so MuJoCo would take its mass from the geoms",
        tip="hook",
    )
    refuses(
        br.Robot.from_mjcf,
        write_mjcf(arm3()).replace('inertiafromgeom="false"', 'inertiafromgeom="true"'),
        r'body `upper`: has geoms and the file sets inertiafromgeom="true"',
        tip="hook",
    )


def test_non_positive_mass_is_refused():
    bodies = arm2()
    bodies[1].mass = 0.0
    refuses(
        br.Robot.from_urdf, write_urdf(bodies), r"link `link2`: mass must be positive, got 0 kg"
    )
    bodies[1].mass = -1.0
    refuses(
        br.Robot.from_mjcf, write_mjcf(bodies), r"body `link2`: mass must be positive, got -1 kg"
    )


def test_bad_inertia_is_refused():
    bodies = arm2()
    bodies[0].inertia = (0.02, -0.01, 0.001, 0.0, 0.0, 0.0)
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"link `link1`: its inertia is not positive definite",
    )
    bodies[0].inertia = (0.02, 0.001, 0.001, 0.0, 0.0, 0.0)
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"link `link1`: its principal moments .* break the triangle inequality",
    )


def test_malformed_files_are_refused():
    text = write_urdf(arm2())
    refuses(br.Robot.from_urdf, text[: len(text) // 2], r"XML: malformed: unexpected end of stream")
    refuses(
        br.Robot.from_urdf, text.replace("</link>", "</lnk>", 1), r"XML: malformed: .* at \d+:\d+"
    )
    refuses(
        br.Robot.from_urdf,
        write_mjcf(arm2()),
        r"<mujoco>: the root element of a URDF is <robot> \(an MJCF file\? use from_mjcf\)",
    )
    refuses(br.Robot.from_mjcf, text, r"<robot>: the root element of an MJCF file is <mujoco>")
    refuses(
        br.Robot.from_urdf,
        text.replace('xyz="0.0 0.0 -0.4"', 'xyz="0.0 0.0"'),
        r"joint `j2`: `origin xyz=\"0.0 0.0\"` needs 3 numbers",
    )
    refuses(
        br.Robot.from_urdf, text.replace('xyz="0.0 0.0 -0.4"', 'xyz="0 0 1e400"'), r"non-finite"
    )
    refuses(br.Robot.from_urdf, "", r"cannot read")
    refuses(br.Robot.from_urdf, "<robot/>", r"<robot>: has no <link>")


def test_missing_file_and_directory(tmp_path):
    refuses(br.Robot.from_urdf, tmp_path / "nope.urdf", r"nope.urdf: cannot read")
    refuses(br.Robot.from_mjcf, tmp_path, r"is not a file")


def test_too_large_file_is_refused_before_reading(tmp_path):
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:  # sparse: nothing is written, nothing would be read
        fh.truncate(16 * 2**20 + 1)
    refuses(br.Robot.from_urdf, big, r"file: is 16777217 bytes, more than the 16777216 bytes")
    refuses(br.Robot.from_mjcf, "<" + " " * (16 * 2**20), r"more than the 16777216 bytes")


def test_unsupported_mjcf_elements_are_refused():
    text = write_mjcf(arm2())
    refuses(
        br.Robot.from_mjcf,
        text.replace("<worldbody>", '<include file="other.xml"/><worldbody>'),
        r"<include> is not supported; expand the model first",
    )
    refuses(
        br.Robot.from_mjcf,
        text.replace('<light pos="0 0 3"/>', '<frame pos="0 0 1"/>'),
        r"<frame> is not supported",
    )
    refuses(
        br.Robot.from_mjcf,
        text.replace('<joint name="j1"', '<joint ref="10" name="j1"'),
        r'joint `j1`: has ref="10"; .*the file\'s angles must be the robot\'s',
    )
    refuses(
        br.Robot.from_mjcf,
        text.replace('<joint name="j1"', '<joint stiffness="3" name="j1"'),
        r'joint `j1`: has stiffness="3"',
    )
    refuses(
        br.Robot.from_mjcf,
        text.replace("<motor ", "<position "),
        r"<position> actuators are not read",
    )
    refuses(
        br.Robot.from_mjcf, text.replace('ctrlrange="-6.0 6.0"', ""), r"its torque is unbounded"
    )
    refuses(
        br.Robot.from_mjcf,
        text.replace('joint="j2"', 'joint="j9"'),
        r"drives the joint `j9`, which does not exist",
    )


def test_unsupported_urdf_features_are_refused():
    text = write_urdf(arm2())
    refuses(
        br.Robot.from_urdf,
        text.replace('<dynamics damping="0.06"', '<mimic joint="j1"/><dynamics damping="0.06"'),
        r"joint `j2`: is a <mimic> joint",
    )
    xacro = text.replace(
        '<robot name="arm"', '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="arm"'
    ).replace("</robot>", '<xacro:property name="a" value="1"/></robot>')
    refuses(br.Robot.from_urdf, xacro, r"this is a xacro file: expand it first")
    refuses(
        br.Robot.from_urdf,
        text.replace('<joint name="j2">', '<joint name="j3">'),
        r"transmission `j2_trans`: names the joint `j3`, which does not exist",
    )
    no_motor = write_urdf(arm2(), transmissions=False).replace('effort="6.0"', 'effort="0.0"')
    refuses(br.Robot.from_urdf, no_motor, r"no joint of the chain is actuated")


def test_too_many_joints_are_refused():
    k = 1001
    link = (
        '<body pos="0 0 -0.1"><joint axis="0 1 0"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
    )
    text = f"<mujoco><worldbody>{link * k}{'</body>' * k}</worldbody></mujoco>"
    refuses(
        br.Robot.from_mjcf, text, r"the chain to the tip has 1001 joints; at most 1000 are read"
    )


def test_revolute_without_limit_is_refused():
    text = write_urdf(arm2())
    start = text.index("<limit", text.index('name="j2"'))
    text = text[:start] + text[text.index("/>", start) + 2 :]
    refuses(br.Robot.from_urdf, text, r"joint `j2`: is revolute but has no <limit>")


def test_one_joint_is_not_a_robot():
    text = write_urdf(arm2()).replace('name="j1" type="revolute"', 'name="j1" type="fixed"')
    refuses(br.Robot.from_urdf, text, r"the chain to the tip has 1 revolute joint\(s\)")


# --- no panic on odd input -----------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_truncations_never_crash(fmt):
    text = write_urdf(arm3()) if fmt == "urdf" else write_mjcf(arm3())
    load = br.Robot.from_urdf if fmt == "urdf" else br.Robot.from_mjcf
    for k in range(1, len(text), 37):
        with pytest.raises(br.ModelFileError, match="XML: malformed"):
            load(text[:k], tip="hook")


def test_deep_nesting_and_huge_numbers():
    deep = 20000
    body = "".join(f'<body name="b{i}" pos="0 0 -0.001">' for i in range(deep)) + "</body>" * deep
    text = f"<mujoco><worldbody>{body}</worldbody></mujoco>"
    refuses(br.Robot.from_mjcf, text, r"no body moves")
    refuses(br.Robot.from_mjcf, "<mujoco>" + "<default>" * 5000, r"malformed")
    bodies = arm3()
    bodies[1].mass = bodies[2].mass = 1e308  # each finite, their sum is not
    refuses(
        br.Robot.from_urdf,
        write_urdf(bodies),
        r"link `upper`: its mass properties .* overflow",
        tip="hook",
    )
    refuses(
        br.Robot.from_mjcf,
        write_mjcf(arm2()).replace('mass="0.7"', 'mass="nan"'),
        r"needs a numeric `mass`",
    )
