"""The planner's independent check (``planning.verify``): every branch of ``check()`` refuses a
verified plan perturbed in exactly one thing, and ``check_swing`` refuses an unreachable target
before any NLP is built."""

import dataclasses

import numpy as np
import pytest

import brachiation as br
from brachiation.planning import planner, verify

Q0 = [-2.35, 0.0, -1.55, 0.0]
BAR = (0.8, 0.0)


@pytest.fixture(scope="module")
def plan():
    p = br.plan(br.Robot.paper(), Q0, BAR, method="paper")
    assert p.success and p.method == "paper"
    return p


def with_robot(plan, **params):
    """``plan`` on a robot that differs from its own only in ``params`` (limits, link radius:
    nothing the dynamics reads, so the transcription residuals stay as they were)."""
    return dataclasses.replace(plan, robot=br.Robot.from_dict({**plan.robot.to_dict(), **params}))


def refused_alone(plan, branch: str, **kwargs) -> str:
    """The one failure ``check`` reports (asserted to be the only one, and to name ``branch``)."""
    failures = verify.check(plan, **kwargs)
    assert len(failures) == 1 and branch in failures[0], failures
    return failures[0]


def test_the_verified_plan_passes(plan):
    assert verify.check(plan) == []
    assert verify.check(plan, q0=Q0, qd0=np.zeros(4), approach=(0.05, 0.7), dt=0.01) == []


def test_a_torque_beyond_the_limit_is_refused(plan):
    # The plan's largest torque is 0.885 N·m; the same plan on a robot limited to 0.8 N·m.
    assert 0.85 < np.abs(plan.tau).max() < 0.9
    refused_alone(with_robot(plan, torque_limit=0.8), "bounds violated by 8.54e-02")
    # The planner's headroom scales the limit the same way.
    refused_alone(plan, "bounds violated", torque_headroom=0.8 / 5.0)


def test_a_speed_beyond_the_limit_is_refused(plan):
    # Joint 3 peaks at 6.73 rad/s after the start (the start state is given, not bounded).
    qd_max = plan.robot.qd_max.copy()
    qd_max[2] = 6.5
    refused_alone(with_robot(plan, qd_max=qd_max.tolist()), "bounds violated by 2.26e-01")


def test_a_pose_beyond_the_joint_limits_is_refused(plan):
    # Joint 2 reaches 0.249 rad.
    q_max = plan.robot.q_max.copy()
    q_max[1] = 0.2
    refused_alone(with_robot(plan, q_max=q_max.tolist()), "bounds violated by 4.92e-02")


def test_a_position_residual_is_refused(plan):
    # One interior knot moved by 1e-7 rad: r_q/h = 1e-5 rad/s, the velocity rows barely move.
    q = plan.q.copy()
    q[40, 1] += 1e-7
    msg = refused_alone(dataclasses.replace(plan, q=q), "transcription residual")
    h = plan.t[40] - plan.t[39]
    assert float(msg.split()[2]) == pytest.approx(1e-7 / h, rel=2e-3)


def test_a_velocity_residual_alone_is_refused(plan):
    # The final velocity moved by 1e-5 rad/s in the null space of the tip Jacobian: only the
    # last velocity row r_qd = qd[N] − qd[N−1] − h·qdd[N−1] changes (the paper's transcription
    # has qd[N] in no position row), and the tip stays at rest.
    J = np.asarray(plan.robot.tip_jacobian(plan.q[-1]))
    null = np.linalg.svd(J)[2][-1]
    qd = plan.qd.copy()
    qd[-1] += 1e-5 * null / np.abs(null).max()
    msg = refused_alone(dataclasses.replace(plan, qd=qd), "transcription residual")
    assert float(msg.split()[2]) == pytest.approx(1e-5, rel=1e-6)


def test_a_final_tip_off_the_target_is_refused(plan):
    target = plan.target + np.array([0.0, 1e-5])
    refused_alone(dataclasses.replace(plan, target=target), "final tip error 1.00e-05")


def test_a_moving_final_tip_is_refused(plan):
    # The final velocity moved by at most 0.8e-6 rad/s per joint (below the 1e-6 residual
    # tolerance), along the signs that make the tip move fastest: > 1e-6 m/s.
    J = np.asarray(plan.robot.tip_jacobian(plan.q[-1]))
    u = np.linalg.svd(J)[0][:, 0]
    dqd = 0.8e-6 * np.sign(u @ J)
    assert np.linalg.norm(J @ dqd) > 1.1e-6
    qd = plan.qd.copy()
    qd[-1] += dqd
    refused_alone(dataclasses.replace(plan, qd=qd), "final tip speed")


def test_a_fast_approach_is_refused(plan):
    # The tip's speed over the last 50 ms (6 knots) peaks at 0.643 m/s: a 0.7 m/s approach
    # limit passes (test above), 0.6 m/s does not.
    v = np.linalg.norm(plan.tip_velocity[-6:], axis=1).max()
    assert 0.6 < v < 0.7
    refused_alone(plan, "approach tip speed 0.643", approach=(0.05, 0.6), dt=0.01)


def test_an_obstacle_on_the_path_is_refused(plan):
    # A 1 cm disc where the tip is at mid-swing: both the knots and the 1 ms grid hit it.
    k = len(plan.t) // 2
    hit = br.Obstacle(center=tuple(plan.robot.tip(plan.q[k])), radius=0.01)
    failures = verify.check(dataclasses.replace(plan, obstacles=(hit,)))
    assert len(failures) == 2, failures
    assert "obstacle clearance" in failures[0] and "at a knot" in failures[0]
    assert "obstacle clearance" in failures[1] and "1 ms grid" in failures[1]
    # The same disc 0.3 m below the swing is clear of it.
    clear = br.Obstacle(center=(0.4, -1.5), radius=0.01)
    assert verify.check(dataclasses.replace(plan, obstacles=(clear,))) == []


def test_a_self_collision_is_refused(plan):
    # Non-adjacent link axes come within 0.355 m (at the final pose): capsules of 20 cm
    # radius overlap by 4.51 cm.
    refused_alone(with_robot(plan, link_radius=0.2), "self-collision (clearance -0.0451 m)")
    assert verify.check(with_robot(plan, link_radius=0.2), self_collision=False) == []


def test_the_start_state_and_the_solver_status_are_checked(plan):
    refused_alone(plan, "initial pose differs", q0=np.add(Q0, [0.0, 1e-5, 0.0, 0.0]))
    refused_alone(plan, "initial velocity differs", qd0=[0.0, 0.0, 1e-5, 0.0])
    refused_alone(plan, "did not converge", converged=False)
    tau = plan.tau.copy()
    tau[-1, 0] = 1e-3  # the paper's transcription never uses tau[N]: only this row sees it
    refused_alone(dataclasses.replace(plan, tau=tau), "tau[N] is not 0")


# ------------------------------------------------------------------ the swing's own arguments
LONG_FIRST = br.Robot(
    lengths=[0.6, 0.1, 0.1, 0.1],
    masses=[1.0, 0.3, 0.3, 0.3],
    coms=[0.3, 0.05, 0.05, 0.05],
    inertias=[0.03, 3e-4, 3e-4, 3e-4],
)


def test_a_target_in_the_inner_disc_is_refused_before_any_nlp(monkeypatch):
    # The tip of a chain gripped at the origin reaches the annulus
    # max(0, 2·max(L) − ΣL) ≤ |p| ≤ ΣL: here 0.3 m ≤ |p| ≤ 0.9 m.
    def no_nlp(*args, **kwargs):
        raise AssertionError("an NLP was built")

    monkeypatch.setattr(planner, "Transcription", no_nlp)
    q0 = [-1.5, 0.0, 0.0, 0.0]
    with pytest.raises(br.UnreachableTargetError, match=r"unreachable disc of radius 0\.3000 m"):
        br.plan(LONG_FIRST, q0, (0.1, 0.0))
    with pytest.raises(br.UnreachableTargetError, match="unreachable disc"):
        br.Planner(LONG_FIRST).solve(q0, (0.0, -0.299))
    with pytest.raises(br.UnreachableTargetError, match="beyond the robot's reach"):
        br.plan(LONG_FIRST, q0, (0.0, -0.901))


def test_a_reachable_target_just_outside_the_inner_disc_is_accepted():
    # The tip of a pose the joint limits allow (link 2 folded back by 2.8 rad) is 0.333 m from
    # the grip: check_swing lets it through.
    q = [-1.5, 2.8, 0.0, 0.0]
    tip = np.asarray(LONG_FIRST.tip(q))
    assert 0.3 < np.linalg.norm(tip) < 0.34
    _, _, target, _ = verify.check_swing(LONG_FIRST, (), 0.01, False, q, tip, 1.0, None)
    np.testing.assert_array_equal(target, tip)
