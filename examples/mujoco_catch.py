"""Drives the MPC (or the NMPC) from a MuJoCo loop and catches the bar with the exported
``connect`` equality.

The model is a file: ``--model FILE.xml`` or the paper robot's ``robot.to_mjcf(bars=[bar])``
written to one (a site ``bar0`` and a disabled equality ``catch0`` pinning the site ``tip`` to
it). The planner's robot is read from that same file with ``br.Robot.from_mjcf``, and MuJoCo
loads it too. The loop is the one a user of another simulator writes:

- state mapping: ``qpos`` = q (``qpos[0]`` the absolute q1), ``qvel`` = q̇, ``ctrl`` = τ of
  joints 2…n (gear 1); the tip is read from ``robot.tip(q)`` (MuJoCo's sites are one step stale
  after ``mj_step`` with the Euler integrator unless ``mj_kinematics`` is called);
- ``ctrl.reset(plan, t0=data.time)`` so that ``step`` takes the simulator's clock;
- the gripper closes when :class:`brachiation.Bar`'s criterion holds (tip within
  ``capture_radius`` and slower than ``capture_speed``): ``data.eq_active[catch0] = 1``;
- after the catch ``ctrl.hold()``: from then on ``ctrl.step`` returns the hold after a catch
  (a joint PD about the final pose with its holding torque), the law ``br.track(grasp=)``
  applies (``rust/grasp.rs``), instead of tracking on and pushing the tip against the bar.

The loop runs until ``--hang`` s after the catch (at most twice the plan's ``T`` plus
``--hang`` without one): the NMPC's swing time is its own, so its catch comes later than the
plan's ``T``.

Run: ``python examples/mujoco_catch.py [--controller mpc|nmpc] [--integrator RK4] [--hang 1.0]
[--no-hold]``; prints and returns the catch time, the tip speed at the catch and the largest
tip–bar distance while hanging.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import mujoco
import numpy as np

import brachiation as br

Q0 = [-2.35, 0.0, -1.55, 0.0]
BAR = (0.8, 0.0)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controller", choices=["mpc", "nmpc"], default="mpc")
    p.add_argument("--integrator", default="RK4", help="MuJoCo integrator (RK4, Euler, ...)")
    p.add_argument("--hang", type=float, default=1.0, help="time to hang after the plan's T [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="simulator and control step [s]")
    p.add_argument(
        "--no-hold", action="store_true", help="keep tracking after the catch (to compare)"
    )
    p.add_argument(
        "--model", metavar="FILE", help="an MJCF file to load (default: the paper's, exported)"
    )
    a = p.parse_args(argv)
    bar = br.Bar(position=BAR)
    if a.model is None:
        path = Path(tempfile.mkdtemp()) / "paper.xml"
        xml = br.Robot.paper().to_mjcf(timestep=a.dt, integrator=a.integrator, bars=[BAR])
        path.write_text(xml)
    else:
        path = Path(a.model)
    # One file for both: the planner's model is read from the very MJCF MuJoCo simulates.
    robot = br.Robot.from_mjcf(str(path), tip="tip")
    plan = br.plan(robot, Q0, BAR)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    catch = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")
    data.qpos[:], data.qvel[:] = plan.q[0], plan.qd[0]
    t0 = data.time = 5.0  # any clock: the controller is told where the plan starts
    ctrl = br.MPC(robot) if a.controller == "mpc" else br.NMPC(robot, BAR)
    ctrl.reset(plan, t0=t0)
    lim = robot.torque_limit  # (n_actuated,): one limit per motor
    caught, speed, hanging, saturated = None, None, [], 0
    for _ in range(round((2 * plan.T + a.hang) / a.dt)):
        if caught is not None and len(hanging) * a.dt >= a.hang:
            break
        q, qd = data.qpos.copy(), data.qvel.copy()
        tip = robot.tip(q)
        if caught is None:
            v = float(np.linalg.norm(robot.tip_velocity(q, qd)))
            d = float(np.linalg.norm(tip - BAR))
            if d <= bar.capture_radius and v <= bar.capture_speed:
                data.eq_active[catch] = 1  # the gripper closes
                caught, speed = data.time - t0, v
                if not a.no_hold:
                    ctrl.hold()
        else:
            hanging.append(float(np.linalg.norm(tip - BAR)))
        tau = ctrl.step(data.time, q, qd)
        if caught is not None:
            saturated += int(np.any(np.abs(tau) >= lim - 1e-9))
        data.ctrl[:] = np.clip(tau, -lim, lim)
        mujoco.mj_step(model, data)
    out = {
        "caught": caught is not None,
        "t_s": caught,
        "speed_m_s": speed,
        "hanging_s": len(hanging) * a.dt,
        "max_hanging_tip_error_m": max(hanging, default=float("nan")),
        "final_tip_error_m": hanging[-1] if hanging else float("nan"),
        "fallbacks": ctrl.fallbacks,
        "saturated_hanging_steps": saturated,
    }
    print(out)
    return out


if __name__ == "__main__":
    main()
