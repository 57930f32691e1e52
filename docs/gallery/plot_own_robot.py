"""
Your own robot, from its URDF or MJCF
=====================================

A research brachiator is published as a model file, not as the paper's idealised rods. This
script writes two such files itself, the way other tools write them — a 2-link robot as URDF
(joint axes along x, so it moves in the y–z plane under gravity −z, a hook and an IMU fixed to
its links, centres of mass off the link axes, damping in ``<dynamics>``, motors from
``<transmission>``) and a 5-link robot as MJCF (degrees, a default class, a ``site`` for the
gripper) — loads them with :meth:`brachiation.Robot.from_urdf` and
:meth:`brachiation.Robot.from_mjcf`, and plans, tracks and catches the next bar with each, with
default arguments.
"""

import numpy as np
from scipy.optimize import least_squares

import brachiation as br
from brachiation import plots

# %%
# A 2-link brachiator as URDF: 0.314 m links, 1.04 / 0.63 kg, a 3 N·m elbow motor. The file's
# zero pose hangs straight down; its joint angles are the robot's angles.
URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-6.28" upper="6.28" effort="0" velocity="20"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0 0.004 -0.150"/><mass value="0.98"/>
      <inertia ixx="0.0085" ixy="0" ixz="0" iyy="0.0085" iyz="0" izz="0.0006"/></inertial>
    <visual><geometry><mesh filename="package://two_link/meshes/upper.stl"/></geometry></visual>
  </link>
  <joint name="imu_mount" type="fixed">
    <parent link="upper"/><child link="imu"/><origin xyz="0 0.02 -0.05" rpy="0 0 1.57"/>
  </joint>
  <link name="imu">
    <inertial><origin xyz="0 0 0"/><mass value="0.06"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 -0.314" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" effort="3.0" velocity="20"/>
    <dynamics damping="0.044" friction="0.0"/>
  </joint>
  <link name="lower">
    <inertial><origin xyz="0 -0.003 -0.140"/><mass value="0.55"/>
      <inertia ixx="0.0051" ixy="0" ixz="0" iyy="0.0051" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="hook_mount" type="fixed">
    <parent link="lower"/><child link="hook"/><origin xyz="0 0 -0.314" rpy="0 0 0"/>
  </joint>
  <link name="hook">
    <inertial><origin xyz="0 0 0"/><mass value="0.08"/>
      <inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/></inertial>
  </link>
  <transmission name="elbow_tr">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"""

# %%
# A 5-link brachiator as MJCF, in degrees, with a default class; the gripper is a site.
LINK = 0.2
MJCF = f"""<mujoco model="five_link">
  <compiler angle="degree"/>
  <option gravity="0 0 -9.81"/>
  <default><default class="arm"><joint type="hinge" axis="0 1 0" damping="0.01"
    armature="0.001" range="-160 160"/></default></default>
  <worldbody>
    <body name="l1"><joint name="j1" class="arm" armature="0" range="-360 360"/>
      <inertial pos="0.003 0 -0.1" mass="0.40" diaginertia="0.002 0.002 0.0002"/>
      <body name="l2" pos="0 0 -{LINK}"><joint name="j2" class="arm"/>
        <inertial pos="0 0 -0.1" mass="0.45" diaginertia="0.002 0.002 0.0002"/>
        <body name="l3" pos="0 0 -{LINK}"><joint name="j3" class="arm"/>
          <inertial pos="-0.004 0 -0.1" mass="0.50" diaginertia="0.002 0.002 0.0002"/>
          <body name="l4" pos="0 0 -{LINK}"><joint name="j4" class="arm"/>
            <inertial pos="0 0 -0.1" mass="0.45" diaginertia="0.002 0.002 0.0002"/>
            <body name="l5" pos="0 0 -{LINK}" euler="0 10 0"><joint name="j5" class="arm"/>
              <inertial pos="0 0 -0.09" mass="0.40" diaginertia="0.002 0.002 0.0002"/>
              <site name="gripper" pos="0 0 -{LINK}"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j2" gear="1" ctrlrange="-4 4"/><motor joint="j3" gear="1" ctrlrange="-4 4"/>
    <motor joint="j4" gear="1" ctrlrange="-4 4"/><motor joint="j5" gear="1" ctrlrange="-4 4"/>
  </actuator>
</mujoco>
"""


def hanging_from_two_bars(robot, back_bar):
    """A pose with the tip on the bar behind (the start of a swing), close to hanging."""

    def near_hanging(q):
        return np.r_[robot.tip(q) - back_bar, 1e-2 * q[1:]]

    for q1 in np.linspace(-np.pi, np.pi, 13):  # a few starts: the first that reaches the bar
        for bend in (0.4, -0.4):
            q = least_squares(near_hanging, np.r_[q1, np.full(robot.n - 1, bend)]).x
            q = least_squares(lambda q: robot.tip(q) - back_bar, q, xtol=1e-15, ftol=1e-15).x
            if np.linalg.norm(robot.tip(q) - back_bar) < 1e-9:
                return (q + np.pi) % (2 * np.pi) - np.pi
    raise RuntimeError("no pose with the tip on the bar behind")


for name, robot, spacing in [
    ("2-link (URDF)", br.Robot.from_urdf(URDF, tip="hook"), 0.34),
    ("5-link (MJCF)", br.Robot.from_mjcf(MJCF, tip="gripper"), 0.6),
]:
    print(f"{name}: n = {robot.n}, actuated {robot.actuated}, g = {robot.g:.2f} m/s²")
    q0 = hanging_from_two_bars(robot, np.array([-spacing, 0.0]))
    bar = br.Bar(position=(spacing, 0.0))
    plan = br.plan(robot, q0, bar.position)
    print(f"  plan: T = {plan.T:.2f} s, E_abs = {plan.energy_abs:.2f} J")
    run = br.track(robot, plan, grasp=bar, duration=plan.T + 0.5)
    error = 1e3 * np.linalg.norm(run.tip_error[-1])
    print(f"  caught: {run.grasp.caught}, final tip error {error:.2f} mm")
    plots.stick_diagram(robot, run.q, target=plan.target, tip_path=run.tip, title=name)
