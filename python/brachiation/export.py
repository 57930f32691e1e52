"""Take the robot to other simulators: write URDF/MJCF files, and replay torques in MuJoCo.

The model files come from the Rust core (:meth:`Robot.to_urdf`, :meth:`Robot.to_mjcf`) and
describe the same equations of motion as :func:`brachiation.simulate`; the tests check the mass
matrix and the forward dynamics in Pinocchio and MuJoCo against the core. Replaying a run's
torques in MuJoCo (:func:`replay_in_mujoco`) is the end-to-end cross-check of a trajectory.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from brachiation import io
from brachiation._core import Robot
from brachiation.errors import MissingDependencyError, NonFiniteError, ParameterError, ShapeError

FORMATS = ("urdf", "mjcf")
"""File formats :func:`export` writes."""


def model_string(robot: Robot, fmt: str) -> str:
    """The model file text of ``robot`` in ``fmt`` (``"urdf"`` or ``"mjcf"``, default options).

    Raises ``ValueError`` for any other format.
    """
    if fmt == "urdf":
        return robot.to_urdf()
    if fmt == "mjcf":
        return robot.to_mjcf()
    raise ParameterError(f"`fmt` must be one of {FORMATS}, got {fmt!r}")


def export(robot: Robot, fmt: str, path: str | os.PathLike[str]) -> Path:
    """Writes ``robot`` as a URDF or MJCF file at ``path`` (UTF-8) and returns the path.

    ``fmt`` is ``"urdf"`` (Pinocchio, Drake, ROS; gravity (0, −9.81, 0) m/s² must be set in the
    simulator) or ``"mjcf"`` (MuJoCo; RK4 at 1 ms, gravity included). The format is checked
    before anything is written; the parent directory must exist.
    """
    text = model_string(robot, fmt)
    path = Path(path)
    io.write_text(path, text)
    return path


def _as_array(value, name: str, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` is not a numeric array: {e}") from None
    if arr.ndim != ndim:
        raise ShapeError(f"`{name}` must be {ndim}-D, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"`{name}` contains a non-finite value (NaN or inf)")
    return arr


def replay_in_mujoco(
    robot: Robot,
    x0,
    tau,
    dt: float = 1e-3,
    *,
    joint_limits: bool = True,
) -> np.ndarray:
    """Replays torques on the exported MJCF model in MuJoCo (RK4, step ``dt``).

    ``x0``: ``(2n,)`` start state ``[q, qd]`` (rad, rad/s); ``tau``: ``(K, n_actuated)`` torques
    of the actuated joints in chain order (N·m), each held over one step of ``dt`` s, exactly as
    :func:`brachiation.simulate` does. Returns the states ``(K+1, 2n)``, row 0 being ``x0``.

    Torques beyond a joint's ``±robot.torque_limit[k]`` raise a ``ParameterError`` instead of
    being clipped silently by MuJoCo's ``ctrlrange``. With ``joint_limits`` the model carries
    the joint ranges of CONVENTIONS.md; they act only once a joint leaves its range, where the
    core (which has no limits) and MuJoCo part ways by design.
    """
    try:
        import mujoco  # local: optional (the test and bench extras), only this function needs it
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            "replay_in_mujoco needs the `mujoco` package (pip install mujoco)"
        ) from e
    n = robot.n
    x0 = _as_array(x0, "x0", 1)
    if x0.shape != (2 * n,):
        raise ShapeError(f"`x0` must have shape ({2 * n},), got {x0.shape}")
    tau = _as_array(tau, "tau", 2)
    nu = robot.n_actuated
    if tau.shape[1] != nu:
        raise ShapeError(f"`tau` must have shape (K, {nu}), got {tau.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"invalid parameter `dt`: must be finite and positive, got {dt}")
    # Relative slack so that torques saturated exactly at the limit by a solver pass.
    limit = np.asarray(robot.torque_limit, dtype=float)
    over = np.abs(tau).max(axis=0, initial=0.0) / limit
    if over.size and over.max() > 1 + 1e-12:
        k = int(np.argmax(over))
        joint = int(np.flatnonzero(robot.actuated)[k]) + 1
        raise ParameterError(
            f"invalid parameter `tau`: |tau| of joint {joint} reaches "
            f"{float(np.abs(tau[:, k]).max()):.6g} N·m, beyond its torque limit "
            f"{limit[k]:g} N·m (MuJoCo would clip it)"
        )
    model = mujoco.MjModel.from_xml_string(
        robot.to_mjcf(timestep=float(dt), integrator="RK4", joint_limits=joint_limits)
    )
    data = mujoco.MjData(model)
    data.qpos[:] = x0[:n]
    data.qvel[:] = x0[n:]
    out = np.empty((tau.shape[0] + 1, 2 * n))
    out[0] = x0
    for k, u in enumerate(tau):
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        out[k + 1, :n] = data.qpos
        out[k + 1, n:] = data.qvel
    return out


__all__ = ["FORMATS", "export", "model_string", "replay_in_mujoco"]
