"""TVLQR's Riccati recursion against SciPy: on a time-invariant reference (the chain at rest
hanging straight down) its gain far from the horizon's end is the infinite-horizon discrete LQR
gain of the same discrete model and weights."""

import types

import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

import brachiation as br
from brachiation import chain

DT = 0.01  # the reference grid, s
T = 60.0  # the recursion converges slowly (undamped pendulum): 3e-5 off at 15 s, 4e-13 at 60 s


@pytest.mark.parametrize("kind", ["paper", "general"])
def test_gain_at_rest_is_scipy_dare_gain(kind, make_general):
    """The paper's robot hanging straight down, and a general 3-link robot (joints 1 and 3
    actuated, joint 2 passive) at rest in its own hanging pose (``chain.hanging_pose``)."""
    if kind == "paper":
        robot = br.Robot.paper()
        q_rest = np.array([-np.pi / 2, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(chain.hanging_pose(robot), q_rest)
    else:
        robot = make_general(3, actuated=[True, False, True])
        q_rest = chain.hanging_pose(robot)
    n, nu = robot.n, robot.n_actuated
    t = np.arange(round(T / DT) + 1) * DT
    ref = types.SimpleNamespace(
        t=t,
        q=np.tile(q_rest, (t.size, 1)),
        qd=np.zeros((t.size, n)),
        tau=np.zeros((t.size, nu)),
    )
    # Hanging at rest is an equilibrium with zero torque.
    np.testing.assert_allclose(
        robot.forward_dynamics(q_rest, np.zeros(n), np.zeros(nu)), 0, atol=1e-12
    )
    Q = np.diag([10.0] * n + [1.0] * n)
    R = 1e-2 * np.eye(nu)
    W = 1e5 * np.eye(2)
    ctrl = br.TVLQR(robot, ref, Q=Q, R=R, W=W, discretization="exact", dt=DT)

    # The same discrete model: exact zero-order hold of the linearisation over one step.
    a, b = (np.asarray(m) for m in robot.linearize(q_rest, np.zeros(n), np.zeros(nu)))
    aug = np.zeros((2 * n + nu, 2 * n + nu))
    aug[: 2 * n, : 2 * n], aug[: 2 * n, 2 * n :] = a, b
    e = expm(aug * DT)
    phi, bd = e[: 2 * n, : 2 * n], e[: 2 * n, 2 * n :]
    c = np.hstack([np.asarray(robot.tip_jacobian(q_rest)), np.zeros((2, n))])
    q_stage = Q + c.T @ W @ c
    p = solve_discrete_are(phi, bd, q_stage, R)
    k_dare = np.linalg.solve(R + bd.T @ p @ bd, bd.T @ p @ phi)

    k0 = np.asarray(ctrl.gain(0))
    assert k0.shape == (nu, 2 * n)
    np.testing.assert_allclose(k0, k_dare, rtol=1e-6, atol=1e-6 * np.abs(k_dare).max())
    # Near the end the finite horizon (terminal weight 100 stage weights) still shows.
    k_end = np.asarray(ctrl.gain(t.size - 2))
    assert np.abs(k_end - k_dare).max() > 1e-3 * np.abs(k_dare).max()
