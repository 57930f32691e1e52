"""The catch impulse through the binding, against the paper's formula computed here in numpy from
the core's mass matrix and a finite-difference tip Jacobian (none of the core's grasp code):
an off-centre catch (15 mm, 0.15 m/s), where a sign error in ``q̇ − KJq̇`` shows."""

import types

import numpy as np

import brachiation as br

DT = 1e-3


def fd_jacobian(robot, q, h=1e-3):
    """Tip Jacobian (2, n) by a five-point central difference of ``robot.tip``."""
    cols = []
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = h
        f = [np.asarray(robot.tip(q + s * e)) for s in (-2, -1, 1, 2)]
        cols.append((f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h))
    return np.stack(cols, axis=1)


def pin_map(robot, q):
    """``(M, J, K)``, ``K = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹`` at ``q``."""
    m = np.asarray(robot.mass_matrix(q))
    j = fd_jacobian(robot, q)
    minv_jt = np.linalg.solve(m, j.T)
    return m, j, minv_jt @ np.linalg.inv(j @ minv_jt)


def test_an_off_centre_catch_is_the_impulse_then_the_centring():
    robot = br.Robot.paper()
    q0 = np.array([-2.0, 0.5, -1.2, 0.4])
    direction = np.array([0.1, -0.05, 0.08, 0.02])
    # The state after the first 1 ms step (the gripper looks after each plant step): its tip
    # moves at 0.15 m/s and the bar is 15 mm from it.
    x0 = np.r_[q0, direction * 0.15 / np.linalg.norm(fd_jacobian(robot, q0) @ direction)]
    x1 = br.simulate(robot, x0, np.zeros((1, 3)), DT)[-1]
    q1, qd1 = x1[:4], x1[4:]
    speed = np.linalg.norm(fd_jacobian(robot, q1) @ qd1)
    assert 0.1 < speed < 0.2
    bar = np.asarray(robot.tip(q1)) + np.array([0.012, -0.009])
    ref = types.SimpleNamespace(
        t=np.array([0.0, 1.0]),
        q=np.stack([q0, q0]),
        qd=np.stack([x0[4:], x0[4:]]),
        tau=np.zeros((2, 3)),
    )
    kw = {"controller": br.OpenLoop(), "dt": DT, "duration": DT}
    free = br.track(robot, ref, **kw)
    np.testing.assert_allclose(np.r_[free.q[1], free.qd[1]], x1, rtol=0, atol=1e-13)
    run = br.track(robot, ref, grasp=br.Bar(tuple(bar)), **kw)
    g = run.grasp
    assert g.caught and abs(g.distance - 0.015) < 1e-12 and abs(g.speed - speed) < 1e-9

    # The paper's impulse at the measured q, then the jaws centre the bar (Gauss–Newton in the
    # M metric) and the impulse acts again at the centred q.
    def ke(m, v):
        return 0.5 * v @ m @ v

    m, j, k = pin_map(robot, q1)
    qd_plus = qd1 - k @ (j @ qd1)
    lost = ke(m, qd1) - ke(m, qd_plus)
    q = q1.copy()
    for _ in range(8):
        e = np.asarray(robot.tip(q)) - bar
        if np.linalg.norm(e) < 1e-13:
            break
        q = q - pin_map(robot, q)[2] @ e
    m, j, k = pin_map(robot, q)
    qd_final = qd_plus - k @ (j @ qd_plus)
    lost += ke(m, qd_plus) - ke(m, qd_final)

    np.testing.assert_allclose(run.q[1], q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.qd[1], qd_final, rtol=0, atol=1e-9)
    assert abs(g.energy_lost - lost) < 1e-9, (g.energy_lost, lost)
    assert lost > 1e-4
