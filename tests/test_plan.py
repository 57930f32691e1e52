"""The collocation planner: verified plans of the paper's scenarios, checked with the Rust core."""

import math
import pickle

import numpy as np
import pytest

import brachiation as br
from brachiation._core import simulate
from brachiation.planning import Plan, Planner, freefall_time

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = np.array([0.8, 0.0])
OBSTACLE = br.Obstacle(center=(0.55, -0.2), radius=0.1)
OBSTACLE_TARGET = np.array([0.5, 0.0])


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def planner(robot):
    return Planner(robot, method="paper")  # the paper's tracking swing


@pytest.fixture(scope="module")
def tracking(planner):
    return planner.solve(Q0, TARGET)


# ---------------------------------------------------------------------------- free fall
def test_freefall_time_locates_the_crossing_between_steps(robot):
    t_ff = freefall_time(robot, Q0, TARGET)
    x_mid = 0.5 * (robot.tip(Q0)[0] + TARGET[0])
    # Independent reference: a 10× finer passive rollout, crossing by linear interpolation.
    dt = 1e-4
    n_steps = math.ceil(t_ff / dt) + 20
    xs = np.asarray(simulate(robot, np.r_[Q0, np.zeros(4)], np.zeros((n_steps, 3)), dt))
    x_tip = np.array([robot.tip(x[:4])[0] for x in xs])
    j = int(np.nonzero(x_tip >= x_mid)[0][0])
    t_ref = (j - 1 + (x_mid - x_tip[j - 1]) / (x_tip[j] - x_tip[j - 1])) * dt
    assert abs(t_ff - t_ref) < 1e-7
    # Not the nearest 1 ms step: the crossing lies strictly inside a step.
    assert abs(t_ff / 1e-3 - round(t_ff / 1e-3)) > 1e-3
    assert 0.4 < t_ff < 0.7


def test_freefall_time_refuses_undefined_swings(robot):
    with pytest.raises(ValueError, match="target"):
        freefall_time(robot, Q0, (robot.tip(Q0)[0], 0.3))
    with pytest.raises(ValueError, match="x_mid"):
        freefall_time(robot, Q0, TARGET, t_max=0.2)
    with pytest.raises(ValueError, match="q0"):
        freefall_time(robot, [0.0, 1.0], TARGET)


# ------------------------------------------------------------------------ tracking plan
def test_tracking_plan_is_verified(robot, tracking):
    p = tracking
    n = robot.n
    assert p.success and not p.failures
    assert p.method == "paper"
    assert p.T == pytest.approx(2 * freefall_time(robot, Q0, TARGET), abs=1e-12)
    assert p.q.shape == (p.N + 1, n) and p.qd.shape == (p.N + 1, n)
    assert p.tau.shape == (p.N + 1, n - 1) and p.t.shape == (p.N + 1,)
    assert p.N == round(p.T / 0.01)
    assert np.allclose(np.diff(p.t), p.T / p.N, atol=1e-12)
    np.testing.assert_allclose(p.q[0], Q0, atol=1e-9)
    np.testing.assert_allclose(p.qd[0], 0.0, atol=1e-9)
    assert np.linalg.norm(robot.tip(p.q[-1]) - TARGET) < 1e-6
    assert np.linalg.norm(robot.tip_velocity(p.q[-1], p.qd[-1])) < 1e-6
    assert np.all(np.abs(p.tau).max(axis=0) <= robot.torque_limit + 1e-9)
    assert np.all(p.tau[-1] == 0.0)
    np.testing.assert_allclose(p.tip[-1], TARGET, atol=1e-6)
    assert p.robot == robot and not hasattr(p, "duration")
    # The better of the two local optima of MEASUREMENTS.md (≈ 2391 there, ≈ 3614 the worse).
    assert p.cost < 2500
    assert p.cost == pytest.approx(p.objective(), rel=1e-9)
    assert p.solve_time > 0 and p.iterations > 0
    assert p._solver_state["backend"] == "fatrop"  # the default fast path converged


def test_tracking_plan_obeys_the_rust_dynamics(robot, tracking):
    """The paper's update, recomputed with the Rust forward dynamics, and an RK4 replay."""
    p = tracking
    h = p.dt
    acc = np.array(
        [robot.forward_dynamics(a, b, c) for a, b, c in zip(p.q, p.qd, p.tau, strict=True)]
    )
    np.testing.assert_allclose(p.qd[1:], p.qd[:-1] + h * acc[:-1], atol=1e-7)
    np.testing.assert_allclose(
        p.q[1:], p.q[:-1] + h * p.qd[:-1] + 0.5 * h * h * acc[:-1], atol=1e-9
    )
    fine, x = p.replay(1e-3)
    gap = np.abs(x[:, :4] - fine.q).max()
    assert gap == pytest.approx(p.replay_error, rel=1e-9)
    # First-order transcription: the 1 ms RK4 replay of the held torques drifts by < 0.15 rad
    # over the swing, and hardly at all over its first quarter.
    assert p.replay_error < 0.15
    quarter = fine.t <= p.T / 4
    assert np.abs(x[quarter, :4] - fine.q[quarter]).max() < 1e-2


def test_energy_is_the_actuator_work(robot, tracking):
    p = tracking
    # The torques are those the transcription's accelerations need: the inverse dynamics at
    # each knot with qdd_k = (qd[k+1] − qd[k])/h (the paper's rows) gives tau[k] on the
    # actuated joints and no force on the passive grip. Wrong torques (a scale, a sign, a
    # column out of order) fail here, and the work below is theirs.
    h = np.diff(p.t)[:, None]
    qdd = np.diff(p.qd, axis=0) / h
    needed = np.array(
        [robot.inverse_dynamics(a, b, c) for a, b, c in zip(p.q[:-1], p.qd[:-1], qdd, strict=True)]
    )
    np.testing.assert_allclose(needed[:, 1:], p.tau[:-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(needed[:, 0], 0.0, rtol=0, atol=1e-9)
    work = (needed[:, 1:] * np.diff(p.q[:, 1:], axis=0)).sum()
    assert p.energy == pytest.approx(work, abs=1e-12)
    assert p.energy_abs == pytest.approx(np.abs(p.tau[:-1] * np.diff(p.q[:, 1:], axis=0)).sum())
    fine = p.resample(1e-3)
    # Held torques: the signed work telescopes exactly onto the fine grid.
    assert fine.energy == pytest.approx(p.energy, abs=1e-10)
    assert fine.energy_abs >= p.energy_abs - 1e-12


def test_resample_hits_the_knots_and_interpolates_the_transcription(robot, tracking):
    p = tracking
    fine = p.resample(1e-3)
    m = round(p.dt / 1e-3)
    assert fine.t.size == p.N * m + 1
    assert fine.dt == pytest.approx(p.dt / m, rel=1e-12)
    np.testing.assert_array_equal(fine.q[::m], p.q)
    np.testing.assert_array_equal(fine.qd[::m], p.qd)
    np.testing.assert_array_equal(fine.tau[::m], p.tau)
    np.testing.assert_array_equal(fine.t[::m], p.t)
    # Between knots: the constant-acceleration parabola of the paper's transcription.
    acc = np.array(
        [robot.forward_dynamics(a, b, c) for a, b, c in zip(p.q, p.qd, p.tau, strict=True)]
    )
    k, j = 37, 4
    s = j * fine.dt
    np.testing.assert_allclose(
        fine.q[k * m + j], p.q[k] + s * p.qd[k] + 0.5 * s * s * acc[k], atol=1e-9
    )
    np.testing.assert_allclose(fine.qd[k * m + j], p.qd[k] + s * acc[k], atol=1e-7)
    np.testing.assert_array_equal(fine.tau[k * m + j], p.tau[k])  # held torque
    # A resampled plan carries the metadata and resamples onto itself.
    assert fine.success and fine.cost == p.cost and fine.method == p.method
    again = fine.resample(fine.dt)
    np.testing.assert_array_equal(again.q, fine.q)
    q, qd, tau = p.at(p.t)
    np.testing.assert_array_equal(q, p.q)
    np.testing.assert_array_equal(qd, p.qd)
    np.testing.assert_array_equal(tau, p.tau)


def test_save_load_is_lossless(tmp_path, tracking):
    p = tracking
    path = p.save(tmp_path / "plan.npz")
    back = Plan.load(path)
    for name in ("t", "q", "qd", "tau", "target", "Q1", "R1"):
        np.testing.assert_array_equal(getattr(back, name), getattr(p, name))
    for name in ("success", "status", "cost", "solve_time", "iterations", "replay_error"):
        assert getattr(back, name) == getattr(p, name)
    assert back.method == p.method and back.margin == p.margin and back.robot == p.robot
    assert back.obstacles == p.obstacles and back.energy == p.energy
    with_obs = Plan(
        t=p.t, q=p.q, qd=p.qd, tau=p.tau, robot=p.robot, target=p.target, obstacles=(OBSTACLE,)
    )
    assert Plan.load(with_obs.save(tmp_path / "o.npz")).obstacles == (OBSTACLE,)
    bad = tmp_path / "bad.npz"
    np.savez(bad, t=p.t)
    with pytest.raises(br.PlanFileError, match=r"bad\.npz: .*not a brachiation file"):
        Plan.load(bad)


def test_warm_started_replan(robot, planner, tracking):
    q0 = Q0 + np.array([0.02, -0.01, 0.015, 0.0])
    p = planner.solve(q0, TARGET, T=tracking.T, warm_start=tracking)
    assert p.success
    np.testing.assert_allclose(p.q[0], q0, atol=1e-9)
    assert p._solver_state["guess"] == "warm start"
    assert np.linalg.norm(robot.tip(p.q[-1]) - TARGET) < 1e-6
    # A different T maps the warm start onto new knots by normalised time.
    p2 = planner.solve(Q0, TARGET, T=tracking.T + 0.05, warm_start=tracking)
    assert p2.success and p2.N == round((tracking.T + 0.05) / 0.01)


def test_formulations_and_solvers_agree(robot, tracking):
    """Explicit forward dynamics and IPOPT reach the same optimum as implicit + fatrop."""
    for kwargs in ({"dynamics": "explicit", "solver": "ipopt"}, {"solver": "ipopt"}):
        p = Planner(robot, method="paper", guesses=("passive",), **kwargs).solve(Q0, TARGET)
        assert p.success and p._solver_state["backend"] == "ipopt"
        assert p.cost == pytest.approx(tracking.cost, rel=1e-7)
        np.testing.assert_allclose(p.q, tracking.q, atol=1e-5)


def test_plans_pickle(tracking):
    back = pickle.loads(pickle.dumps(tracking))
    np.testing.assert_array_equal(back.q, tracking.q)
    assert back.robot == tracking.robot and back.cost == tracking.cost


def test_trapezoidal_replays_closer(robot, tracking):
    p = Planner(robot, method="trapezoidal", guesses=("passive",)).solve(Q0, TARGET)
    assert p.success and p.method == "trapezoidal"
    assert p.replay_error < 0.1 * tracking.replay_error
    h = p.dt
    acc = p.qdd
    np.testing.assert_allclose(p.q[1:], p.q[:-1] + 0.5 * h * (p.qd[:-1] + p.qd[1:]), atol=1e-9)
    np.testing.assert_allclose(p.qd[1:], p.qd[:-1] + 0.5 * h * (acc[:-1] + acc[1:]), atol=1e-7)
    # Linear torque: the resampled torque is the ramp between the knots.
    fine = p.resample(1e-3)
    m = round(p.dt / 1e-3)
    np.testing.assert_allclose(fine.tau[3 * m + m // 2], 0.5 * (p.tau[3] + p.tau[4]), atol=1e-12)
    assert abs(p.cost - tracking.cost) < 0.05 * tracking.cost


# ------------------------------------------------------------------------------ obstacles
def test_obstacle_avoidance(robot):
    free = Planner(robot, guesses=("passive",)).solve(Q0, OBSTACLE_TARGET)
    clear_free = robot.clearance(free.resample(1e-3).q, [OBSTACLE])
    assert free.success and np.min(clear_free) < 0.0  # without the constraint it hits the disc
    avoid = Planner(robot, obstacles=(OBSTACLE,), guesses=("passive",)).solve(Q0, OBSTACLE_TARGET)
    assert avoid.success and avoid.obstacles == (OBSTACLE,)
    fine = avoid.resample(1e-3)
    assert np.min(robot.clearance(fine.q, [OBSTACLE])) >= avoid.margin - 1e-6
    assert np.min(robot.clearance(avoid.q, [OBSTACLE])) >= avoid.margin - 1e-6
    assert np.linalg.norm(robot.tip(avoid.q[-1]) - OBSTACLE_TARGET) < 1e-6
    assert avoid.cost > free.cost  # the detour costs


def test_unreachable_targets_are_refused_before_solving(robot, planner):
    with pytest.raises(br.UnreachableTargetError, match="reach"):
        planner.solve(Q0, (1.5, 0.0))
    assert issubclass(br.UnreachableTargetError, ValueError)
    guarded = Planner(robot, obstacles=(OBSTACLE,))
    with pytest.raises(ValueError, match="inside obstacle"):
        guarded.solve(Q0, (0.56, -0.15))
    assert not guarded._nlps  # refused before any NLP was built


def test_start_in_collision_is_refused(robot):
    hit = br.Obstacle(center=tuple(robot.tip(Q0)), radius=0.05)
    with pytest.raises(ValueError, match="q0"):
        Planner(robot, obstacles=(hit,)).solve(Q0, TARGET)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"q0": [0.0, 0.0, 0.0]}, "q0"),
        ({"q0": [np.nan, 0.0, 0.0, 0.0]}, "q0"),
        ({"q0": [2.0, 0.0, 0.0, 0.0]}, "q0"),
        ({"target": [0.8]}, "target"),
        ({"target": [np.inf, 0.0]}, "target"),
        ({"T": 0.0}, "T"),
        ({"T": -1.0}, "T"),
        ({"T": np.nan}, "T"),
        ({"qd0": [0.0, 0.0]}, "qd0"),
        ({"qd0": [0.0, 0.0, np.nan, 0.0]}, "qd0"),
        ({"dt": 0.0}, "dt"),
        ({"method": "euler"}, "method"),
        ({"Q1": -np.eye(4)}, "Q1"),
        ({"R1": np.ones((3, 3)) - 2 * np.eye(3)}, "R1"),
        ({"R1": np.eye(2)}, "R1"),
        ({"Q1": [[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "Q1"),
        ({"obstacles": [(0.5, 0.5, 0.1)]}, "obstacles"),
    ],
)
def test_bad_arguments_raise_value_errors(robot, kwargs, match):
    args = {"q0": Q0, "target": TARGET, "T": 1.0} | kwargs
    with pytest.raises(ValueError, match=match):
        br.plan(robot, **args)


def test_planner_and_solve_arguments_are_validated(robot, planner, tracking):
    with pytest.raises(ValueError, match="robot"):
        Planner("paper")
    with pytest.raises(ValueError, match="solver"):
        Planner(robot, solver="snopt")
    with pytest.raises(ValueError, match="fatrop"):
        Planner(robot, method="trapezoidal", solver="fatrop")
    with pytest.raises(ValueError, match="guesses"):
        Planner(robot, guesses=("random",))
    with pytest.raises(ValueError, match="margin"):
        Planner(robot, margin=-0.01)
    with pytest.raises(ValueError, match="warm_start"):
        planner.solve(Q0, TARGET, warm_start="previous")
    with pytest.raises(ValueError, match="warm_start"):
        planner.solve(
            Q0, TARGET, warm_start=Plan(**_plan_fields(tracking, br.Robot.paper_with_ratio(0.3)))
        )
    with pytest.raises(ValueError, match="dt"):
        tracking.resample(0.0)


def _plan_fields(p, robot):
    return {"t": p.t, "q": p.q, "qd": p.qd, "tau": p.tau, "robot": robot, "target": p.target}


def test_failed_plans_raise_with_the_last_iterate(robot):
    """A target the torque limits cannot reach in so short a time: no silent bad plan."""
    weak = br.Robot(
        robot.lengths, robot.masses, robot.coms, robot.inertias, robot.link_radius, 0.05
    )
    with pytest.raises(br.PlanningError, match="no verified plan") as info:
        Planner(weak, guesses=("passive",)).solve(Q0, (0.3, 0.6), T=0.3)
    err = info.value
    assert isinstance(err, RuntimeError) and err.status
    assert isinstance(err.plan, Plan) and not err.plan.success and err.plan.failures


@pytest.mark.parametrize("n", [2, 3])
def test_shorter_chains_plan_too(n):
    lengths = np.full(n, 1.42 / n)
    masses = np.full(n, 1.82 / n)
    robot = br.Robot(lengths, masses, 0.5 * lengths, masses * lengths**2 / 12, 0.02, 5.0)
    q0 = np.zeros(n)
    q0[0] = -2.3
    target = (0.9, -0.4)
    p = br.plan(robot, q0, target)
    assert p.success and p.q.shape == (p.N + 1, n) and p.tau.shape == (p.N + 1, n - 1)
    assert np.linalg.norm(robot.tip(p.q[-1]) - target) < 1e-6
    assert np.linalg.norm(robot.tip_velocity(p.q[-1], p.qd[-1])) < 1e-6
    if n >= 3:
        assert np.min(robot.self_clearance(p.resample(1e-3).q)) >= -1e-6


# ------------------------------------------------------------------------- self-collision
def test_self_collision_rows_are_lazy_and_stay_once_needed(monkeypatch):
    # The sweep's (r2 = 0.65, dT = −0.5 s) swing: the second guess's optimum folds the arm
    # through itself. The first guess is solved without the self-collision rows; once one
    # attempt needed them, every later solve has them, and they go to IPOPT, not fatrop.
    from brachiation.config import SWEEP_Q0, SWEEP_TARGET
    from brachiation.experiments.sweep import t_star

    planner = Planner(br.Robot.paper_with_ratio(0.65), method="paper")  # the sweep's
    solves = []
    inner = Planner._solve_once

    def spy(self, nlp, *args, **kwargs):
        sol, stats, backend = inner(self, nlp, *args, **kwargs)
        solves.append((nlp.self_collision, backend))
        return sol, stats, backend

    monkeypatch.setattr(Planner, "_solve_once", spy)
    plan = planner.solve(SWEEP_Q0, SWEEP_TARGET, T=t_star(0.65) - 0.5)
    assert plan.success
    with_rows = [sc for sc, _ in solves]
    assert with_rows[0] is False and True in with_rows
    first = with_rows.index(True)
    assert all(with_rows[first:]), solves
    assert {b for sc, b in solves if sc} == {"ipopt"}
    assert planner._backends(self_collision=True) == ("ipopt",)
    assert planner._backends() == ("fatrop", "ipopt")
    fatrop = Planner(planner.robot, method="paper", solver="fatrop")
    assert fatrop._backends(self_collision=True) == ("fatrop",)
