"""The MPC's obstacle clearance rows: the plain MPC is unchanged without obstacles (to 1e-9
against numbers recorded on main before the rows existed), the clearance gradient matches
finite differences, an active row holds in the QP's solution, the options are checked by name,
and in the avoidance scenario the rows keep pushed runs off the disc where the plain MPC
touches it."""

from __future__ import annotations

import numpy as np
import pytest

import brachiation as br

DISC = br.Obstacle(center=(0.55, -0.2), radius=0.1)


@pytest.fixture(scope="module")
def avoid_plan():
    robot = br.Robot.paper()
    planner = br.Planner(robot, obstacles=[DISC], method="paper")  # the paper's avoidance swing
    return planner.solve([-2.35, 0.0, -1.55, 0.0], (0.5, 0.0))


def test_without_obstacles_tracking_matches_the_plain_mpc_recorded_before(paper, exact_plan):
    # Recorded with the same call on main at 3660918 (before clearance rows existed): bit for
    # bit until the linearisation's in-place LDLᵀ (the OCP solver's) moved the last bits of the
    # MPC's model, now held to 1e-9 (rad, N·m; measured: 5e-11 after the 2 s pushed swing).
    run = br.track(
        paper,
        exact_plan,
        controller=br.MPC(paper, obstacles=()),
        pushes=[br.Push(0.1, 2, (20.0, -10.0))],
        noise=(0.002, 0.02),
        seed=3,
    )
    recorded_q = [-2.0319600143692758, 1.108679571106103, -0.1555075459859478, 0.21328758332131653]
    np.testing.assert_allclose(run.q[-1], recorded_q, rtol=0, atol=1e-9)
    recorded_tau = [-1.818231748896502, 1.8668385060216097, 3.387591642870187]
    np.testing.assert_allclose(run.tau[-1], recorded_tau, rtol=0, atol=1e-9)
    ctrl = br.MPC(paper, clearance_margin=0.1, max_clearance_rows=3)
    assert ctrl.n_variables == 9 and ctrl.obstacles == ()
    ctrl.reset(exact_plan)
    snap = ctrl.qp(0.1, exact_plan.q[100], exact_plan.qd[100])
    assert snap.clearance_pairs == [] and snap.slack == 0.0 and snap.x.shape == (9,)


def test_clearance_gradient_matches_finite_differences(paper, rng):
    obstacles = [DISC, br.Obstacle(center=(-0.4, -0.8), radius=0.05)]
    for _ in range(5):
        q = np.array([-2.35, 0.0, -1.55, 0.0]) + rng.uniform(-0.8, 0.8, 4)
        jac = paper.distances_jacobian(q, obstacles)
        assert jac.shape == (4, 2, 4)
        h = 1e-7
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = h
            fd = (paper.distances(q + dq, obstacles) - paper.distances(q - dq, obstacles)) / (2 * h)
            np.testing.assert_allclose(jac[:, :, j], fd, atol=1e-6)


def test_an_active_row_holds_in_the_qp(paper, avoid_plan):
    fine = avoid_plan.resample(0.001)
    k = int(np.argmin(paper.clearance(fine.q, [DISC])))
    t = fine.t[k - 20] - fine.t[0]
    # Pushed toward the disc: the nominal prediction crosses the margin.
    q = fine.q[k - 20]
    g = paper.distances_jacobian(q, [DISC])[3, 0]
    qd = fine.qd[k - 20] - 4.0 * g / np.linalg.norm(g)
    ctrl = br.MPC(paper, obstacles=[DISC])
    plain = br.MPC(paper)
    for c in (ctrl, plain):
        c.reset(avoid_plan)
    snap = ctrl.qp(t, q, qd)
    assert snap.status == "Solved"
    assert len(snap.clearance_pairs) > 0 and snap.clearance_b.min() < 0.0
    pred = snap.clearance_b + snap.clearance_A @ snap.x
    assert np.all(pred >= -snap.slack - 1e-7)
    assert snap.slack < -snap.clearance_b.min()
    base = plain.qp(t, q, qd)
    assert (snap.clearance_b + snap.clearance_A @ base.x).min() < pred.min() - 1e-3


def test_clearance_options_are_checked_by_name(paper):
    with pytest.raises(br.ParameterError, match="slack_weight"):
        br.MPC(paper, obstacles=[DISC], slack_weight=0.0)
    with pytest.raises(br.ParameterError, match="clearance_margin"):
        br.MPC(paper, obstacles=[DISC], clearance_margin=-1.0)
    with pytest.raises(br.ParameterError, match="activation_distance"):
        br.MPC(paper, obstacles=[DISC], activation_distance=-1.0)
    with pytest.raises(br.ParameterError, match="clearance_steps"):
        br.MPC(paper, obstacles=[DISC], clearance_steps=[5, 30])
    with pytest.raises(br.ParameterError, match="clearance_steps"):
        br.MPC(paper, obstacles=[DISC], clearance_steps=[10, 5])
    with pytest.raises(br.ParameterError, match="max_clearance_rows"):
        br.MPC(paper, obstacles=[DISC], max_clearance_rows=0)
    with pytest.raises(br.ParameterError, match="obstacles"):
        br.MPC(paper, obstacles=[(0.5, 0.0, 0.1)])
    with pytest.raises(br.ParameterError, match="obstacles"):
        br.MPC(paper, obstacles=3)
    s = br.MPC(paper, obstacles=[DISC], horizon=8).settings
    assert s.clearance_steps == [2, 4, 6, 8]
    assert s.clearance_margin == br.planning.limits.DEFAULT_MARGIN == 0.01
    assert s.obstacles == [DISC]


def seeded_push(seed: int) -> br.Push:
    """The push of `push_trials`' run `seed`."""
    rng = np.random.default_rng(seed)
    mag, ang = rng.uniform(10.0, 40.0), rng.uniform(0.0, 2.0 * np.pi)
    return br.Push(
        t=float(rng.uniform(0.0, 0.876)),
        link=int(rng.integers(4)),
        force=(float(mag * np.cos(ang)), float(mag * np.sin(ang))),
    )


@pytest.mark.parametrize("seed", [14, 21])
def test_rows_keep_pushed_runs_off_the_disc(paper, avoid_plan, seed):
    # Two of the seeded pushes of `push_trials` after which the plain MPC touches the disc.
    push = seeded_push(seed)
    runs = {
        name: br.track(paper, avoid_plan, controller=c, obstacles=[DISC], pushes=[push])
        for name, c in (("plain", br.MPC(paper)), ("rows", br.MPC(paper, obstacles=[DISC])))
    }
    assert runs["plain"].contacts
    assert not runs["rows"].contacts
    assert np.linalg.norm(runs["rows"].tip_error[-1]) < 0.02


@pytest.mark.parametrize("seed", [1, 19])
def test_a_lower_tip_weight_keeps_the_configuration_and_the_links_off_the_disc(
    paper, avoid_plan, seed
):
    # Early pushes on link 4: with the default W the tip tracks while the joints drift from the
    # plan (> 1 rad) and a link reaches the disc; W = 1e5 keeps the configuration on the plan.
    push = seeded_push(seed)
    runs = {
        w: br.track(
            paper,
            avoid_plan,
            controller=br.MPC(paper, obstacles=[DISC], W=w),
            obstacles=[DISC],
            pushes=[push],
        )
        for w in (None, 1e5)
    }
    fine = avoid_plan.resample(0.001)
    drift = {w: np.abs(r.q[: len(fine.q)] - fine.q[: len(r.q)]).max() for w, r in runs.items()}
    assert push.link == 3 and push.t < 0.3
    assert runs[None].contacts and drift[None] > 0.5
    assert not runs[1e5].contacts and drift[1e5] < 0.3, drift
    assert np.linalg.norm(runs[1e5].tip_error[-1]) < 2e-3


def test_push_trials_reproduce_the_results_file():
    import json
    from pathlib import Path

    from brachiation.experiments.avoidance import push_trials

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "avoidance_pushes.json"
    saved = json.loads(path.read_text())
    r = push_trials(runs=8)
    for key in ("mpc", "mpc_rows", "mpc_rows_w"):
        assert r[key]["touched"] == saved[key]["touched"][:8], key
        np.testing.assert_allclose(
            r[key]["min_clearance_m"], saved[key]["min_clearance_m"][:8], atol=1e-6
        )
    assert r["pushes"] == saved["pushes"][:8]
