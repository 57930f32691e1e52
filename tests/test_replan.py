"""In-loop re-planning: the monitor fires on hits and only on hits (from measurements), the
re-plan takes effect no earlier than its solve, recovers a hit tracking alone cannot absorb,
keeps the old plan when it fails, round-trips through run files, and drives another loop."""

import contextlib
import dataclasses
import itertools
import math

import numpy as np
import pytest

import brachiation as br
from brachiation import replan as replan_module
from brachiation.control import reference_samples
from brachiation.experiments.robustness import place_body, post_impact_state

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)
LATENCY = 0.05  # s: fixed, so that runs are reproducible while the solves stay shorter
SOLVE = 0.03  # s: what every solve is timed at in the tests of the algorithm (see `steady_clock`)


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def planner(robot):
    return br.Planner(robot)


@pytest.fixture(scope="module")
def nominal(planner):
    return planner.solve(Q0, TARGET)


@contextlib.contextmanager
def steady_clock():
    """Times every re-plan at SOLVE s, whatever the machine's load (each reading of the clock
    advances it by SOLVE; a solve reads it twice): the runs that test the algorithm are then
    exact. The honest-latency rule itself is tested with the real clock."""
    ticks = itertools.count()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(replan_module, "_clock", lambda: SOLVE * next(ticks))
        yield


@pytest.fixture(scope="module")
def replanner(planner):
    # No wall-time limit: on a loaded machine it would cut solves that converge.
    return br.Replanner(planner, TARGET, latency=LATENCY, time_limit=10.0)


def scaled(robot, factor):
    return br.Robot(
        lengths=robot.lengths,
        masses=np.asarray(robot.masses) * factor,
        coms=robot.coms,
        inertias=np.asarray(robot.inertias) * factor,
        link_radius=robot.link_radius,
    )


@pytest.fixture(scope="module")
def tip_hit(robot, nominal, replanner):
    """The disc on the tip's path at 65 % of the swing: tracking alone ends 27 mm off."""
    center = place_body(robot, nominal.resample(0.001), 0.65 * nominal.T, 0.05, robot.n)

    def body():
        return br.FreeBody(center=center, radius=0.05, mass=0.4)

    alone = br.track(robot, nominal, bodies=[body()])
    with steady_clock():
        run = br.track(robot, nominal, bodies=[body()], replan=replanner)
    return alone, run


@pytest.mark.parametrize(
    "case",
    ["nominal", "noise", "mass -10 %", "mass +10 %"],
)
def test_the_monitor_is_silent_without_a_hit(robot, nominal, replanner, case):
    kw = {
        "nominal": {},
        "noise": {"noise": (0.002, 0.02), "seed": 5},
        "mass -10 %": {"plant": scaled(robot, 0.9)},
        "mass +10 %": {"plant": scaled(robot, 1.1)},
    }[case]
    run = br.track(robot, nominal, replan=replanner, **kw)
    assert run.replans == []
    # Without a trigger the resumable loop is the plain one, step for step.
    plain = br.track(robot, nominal, **kw)
    np.testing.assert_array_equal(run.q, plain.q)
    np.testing.assert_array_equal(run.tau, plain.tau)


def test_a_tip_hit_that_tracking_cannot_absorb_is_recovered(robot, tip_hit):
    alone, run = tip_hit
    assert np.linalg.norm(alone.tip_error[-1]) > 0.02
    assert run.replans and run.replans[0].reason == "rate_jump"
    first = run.replans[0]
    assert any(r.t_applied is not None for r in run.replans)
    # Detected from the measurements within a step of the first contact.
    assert abs(first.t_detect - alone.contacts[0].t) <= 2e-3
    # The run lasts until the last applied plan ends; the tip is on the bar, slowly.
    last = [r for r in run.replans if r.t_applied is not None][-1]
    assert run.t[-1] == pytest.approx(last.t_start + last.plan.T, abs=1.5e-3)
    assert np.linalg.norm(run.tip_error[-1]) < 0.02
    assert np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])) < 0.1
    assert np.allclose(run.tip_ref[-1], TARGET, atol=1e-6)


def test_a_replan_takes_effect_no_earlier_than_its_solve(robot, tip_hit):
    _, run = tip_hit
    dt = run.dt
    for r in run.replans:
        if r.t_applied is None:
            continue
        wait = r.check_time + LATENCY
        assert r.t_start == pytest.approx(r.t_trigger + wait, abs=dt + 1e-9)
        assert r.t_applied >= r.t_trigger + r.check_time + r.solve_time - 1e-9
        assert r.t_applied >= r.t_start - 1e-9
        assert r.overrun == (r.solve_time > LATENCY)
        # The reference switches at t_applied, to the new plan in its own time.
        k = round(r.t_applied / dt)
        q_new, _, _ = r.plan.at(r.t_applied + dt - r.t_start)
        np.testing.assert_allclose(run.q_ref[k + 1], np.ravel(q_new), atol=1e-9)


def test_with_the_real_clock_no_plan_applies_before_its_solve_is_done(robot, planner, nominal):
    center = place_body(robot, nominal.resample(0.001), 0.45 * nominal.T, 0.05, robot.n)
    rp = br.Replanner(planner, TARGET)  # measured latencies
    run = br.track(
        robot, nominal, bodies=[br.FreeBody(center=center, radius=0.05, mass=0.4)], replan=rp
    )
    assert run.replans
    for r in run.replans:
        assert r.solve_time > 0 and not r.overrun  # no fixed latency, nothing to overrun
        if r.t_applied is not None:
            assert r.t_applied >= r.t_trigger + r.check_time + r.solve_time - 1e-9
            assert r.t_applied >= r.t_start - 1e-9
        elif r.success:
            assert "not applied" in r.status


@pytest.fixture(scope="module")
def failed_run(robot, planner, nominal):
    """A hit at 35 % whose re-plans (one IPOPT iteration each) fail: the old plan stays."""
    center = place_body(robot, nominal.resample(0.001), 0.35 * nominal.T, 0.05, robot.n)
    rp = br.Replanner(planner, TARGET, latency=LATENCY, max_iterations=1, max_replans=2)
    return br.track(
        robot,
        nominal,
        bodies=[br.FreeBody(center=center, radius=0.05, mass=0.4)],
        replan=rp,
        duration=nominal.T,
    )


def test_a_failed_replan_is_recorded_and_the_old_plan_stays(robot, nominal, failed_run):
    run = failed_run
    assert len(run.replans) == 2
    assert all(not r.success and r.t_applied is None for r in run.replans)
    assert "did not converge" in run.replans[0].status
    _, q, _, _ = reference_samples(robot, nominal, run.dt)
    np.testing.assert_allclose(run.q_ref, q, atol=1e-12)
    assert run.t[-1] == pytest.approx(nominal.T, abs=run.dt)


PLAN_NOT_STORED = {"_solver_state"}
"""Plan fields a file does not keep: the solver's warm-start handles (multipliers and the key
of a built NLP) mean something only to the process that solved."""


def assert_same(a, b, where: str):
    """Equal value and type: arrays bit for bit, floats exactly (NaN as NaN), plans and re-plans
    field by field over ``dataclasses.fields`` (a field added later is compared too)."""
    if isinstance(a, br.Replan | br.Plan):
        assert type(b) is type(a), where
        for f in dataclasses.fields(a):
            if isinstance(a, br.Plan) and f.name in PLAN_NOT_STORED:
                assert getattr(b, f.name) is None, f"{where}.{f.name}"
            else:
                assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and b.dtype == a.dtype, where
        np.testing.assert_array_equal(b, a, err_msg=where)
    elif isinstance(a, list | tuple):
        assert type(b) is type(a) and len(b) == len(a), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert type(b) is float and math.isnan(b), f"{where}: {a!r} != {b!r}"
    else:
        assert type(b) is type(a) and b == a, f"{where}: {a!r} != {b!r}"


@pytest.mark.parametrize("which", ["recovered", "failed"])
def test_replans_round_trip_through_run_files_field_by_field(tip_hit, failed_run, which, tmp_path):
    run = {"recovered": tip_hit[1], "failed": failed_run}[which]
    plans = [r.plan for r in run.replans if r.plan is not None]
    # Real re-plans with solver metadata (the fields the /2 run file lost).
    assert plans and all(math.isfinite(p.cost) and p.iterations > 0 for p in plans)
    assert any(r.success for r in run.replans) == (which == "recovered")
    back = br.Run.load(run.save(tmp_path / f"{which}.npz"))
    assert_same(run.replans, back.replans, "replans")


def test_the_step_hook_drives_another_loop(robot, planner, nominal):
    """A loop of one's own (a robot, MuJoCo): measure, ``rp.step``, ``ctrl.step``, apply."""
    rp = br.Replanner(planner, TARGET)
    rp.reset(nominal)
    ctrl = br.MPC(robot)
    ctrl.reset(nominal)
    dt, t0 = 1e-3, 0.0
    x = np.concatenate([Q0, np.zeros(robot.n)])
    tau = np.zeros(robot.n - 1)
    fired = []
    k_end = round(nominal.T / dt)
    k = 0
    while k < k_end:
        t = k * dt
        if k == round(0.4 / dt):
            x[2 * robot.n - 1] += 6.0  # an impact on the last joint: its rate jumps
        r = rp.step(t, x[: robot.n], x[robot.n :], tau)
        if r is not None:
            fired.append(r)
            if r.success:
                ctrl.reset(r.plan)
                t0 = r.t_start
                k_end = round((r.t_start + r.plan.T) / dt)
        tau = np.asarray(ctrl.step(t - t0, x[: robot.n], x[robot.n :]))
        x = np.asarray(br.simulate(robot, x, tau[None, :], dt))[-1]
        k += 1
    assert len(fired) == 1 and fired[0].success and fired[0].reason == "rate_jump"
    assert 0.4 <= fired[0].t_detect <= 0.402
    tip = np.asarray(robot.tip(x[: robot.n]))
    assert np.linalg.norm(tip - TARGET) < 0.02


@pytest.mark.parametrize("use", ["monitor", "swing_time", "solve", "tip_ref", "step"])
def test_a_replanner_used_before_reset_raises_not_reset(planner, use):
    rp = br.Replanner(planner, TARGET)
    qd = np.zeros(4)
    calls = {
        "monitor": lambda: rp.monitor,
        "swing_time": lambda: rp.swing_time(0.1, Q0),
        "solve": lambda: rp.solve(0.1, Q0, qd),
        "tip_ref": lambda: rp.tip_ref(0.1),
        "step": lambda: rp.step(0.1, Q0, qd, np.zeros(3)),
    }
    with pytest.raises(br.NotResetError, match=r"Replanner\.reset\(plan\)") as e:
        calls[use]()
    assert type(e.value) is not br.BrachiationError and isinstance(e.value, RuntimeError)


def test_bad_arguments_name_themselves(robot, planner, nominal):
    with pytest.raises(br.ParameterError, match="planner"):
        br.Replanner("planner", TARGET)
    with pytest.raises(br.NonFiniteError, match="target"):
        br.Replanner(planner, (math.nan, 0.0))
    with pytest.raises(br.ParameterError, match="latency"):
        br.Replanner(planner, TARGET, latency=-1.0)
    with pytest.raises(br.ParameterError, match="max_replans"):
        br.Replanner(planner, TARGET, max_replans=-1)
    with pytest.raises(br.ParameterError, match="replan"):
        br.track(robot, nominal, replan=5)
    with pytest.raises(br.ParameterError, match="rate_jump"):
        br.MonitorSettings(rate_jump=-1.0)
    with pytest.raises(TypeError, match="bogus"):  # typed and frozen, like MPCSettings
        br.MonitorSettings(bogus=1.0)
    with pytest.raises(br.BrachiationError, match="reset"):
        br.Replanner(planner, TARGET).step(0.0, Q0, np.zeros(4), np.zeros(3))
    with pytest.raises(br.ParameterError, match="max_multiplier"):
        br.Planner(robot, max_multiplier=-1.0)
    assert br.Replanner(planner, TARGET).planner.max_multiplier == replan_module.MAX_MULTIPLIER
    assert planner.max_multiplier is None


def test_the_readme_tip_hit_is_recovered(robot, nominal, replanner):
    """``brachiation robustness --hit-point 4``: the disc on the tip's path, hit at 0.62 s."""
    center = place_body(robot, nominal.resample(0.001), 0.62, 0.05, robot.n)

    def body():
        return br.FreeBody(center=center, radius=0.05, mass=0.4)

    alone = br.track(robot, nominal, bodies=[body()])
    assert np.linalg.norm(alone.tip_error[-1]) > 0.1
    with steady_clock():
        run = br.track(robot, nominal, bodies=[body()], replan=replanner)
    assert any(r.t_applied is not None for r in run.replans)
    assert np.linalg.norm(run.tip_error[-1]) < 0.02
    assert np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])) < 0.1


def test_predicts_miss_judges_the_end_state_against_the_bar(robot, nominal, replanner):
    replanner.reset(nominal)
    q_end, qd_end, _ = nominal.at(nominal.T)
    assert not replanner.predicts_miss(np.ravel(q_end), np.ravel(qd_end))
    # 2 cm short of the bar (along the last link), at rest: a miss.
    q_short = np.ravel(q_end).copy()
    q_short[0] += 0.02 / np.linalg.norm(robot.tip(q_short))
    assert replanner.predicts_miss(q_short, np.zeros(robot.n))
    # On the bar but turning about the grip so that the tip moves at 0.2 m/s: a miss too.
    reach = np.linalg.norm(robot.tip(np.ravel(q_end)))
    spin = np.r_[0.2 / reach, np.zeros(robot.n - 1)]
    assert np.linalg.norm(robot.tip_velocity(np.ravel(q_end), spin)) == pytest.approx(0.2)
    assert replanner.predicts_miss(np.ravel(q_end), spin)
    with pytest.raises(br.ShapeError, match="q_end"):
        replanner.predicts_miss(np.zeros(2), np.zeros(robot.n))


def test_the_outcome_check_skips_replans_the_tracking_does_not_need(robot, planner, nominal):
    """The "all ×3" stress (30 % heavier links, COMs 10 % farther out, a 3 ms delay, 3× the
    sensor noise) strays past the 3 cm tip deviation while the MPC still reaches the bar: with
    the outcome check the plan stays (5.5 mm at the end); without it the monitor re-plans six
    times from the same wrong model and ends farther off (7.2 mm)."""
    heavy = br.Robot(
        lengths=robot.lengths,
        masses=np.asarray(robot.masses) * 1.3,
        coms=np.asarray(robot.coms) * 1.1,
        inertias=np.asarray(robot.inertias) * 1.3,
        link_radius=robot.link_radius,
    )
    runs = {}
    for check in (True, False):
        rp = br.Replanner(planner, TARGET, latency=LATENCY, time_limit=10.0, check_outcome=check)
        with steady_clock():
            runs[check] = br.track(
                robot, nominal, plant=heavy, delay=3, noise=(6e-3, 6e-2), seed=0, replan=rp
            )
    assert runs[True].replans == []
    assert [r.reason for r in runs[False].replans] == ["tip_deviation"] * 6
    assert all(r.check_time == 0.0 for r in runs[False].replans)
    err = {c: np.linalg.norm(run.tip_error[-1]) for c, run in runs.items()}
    assert err[True] < 0.007
    assert err[False] > 1.2 * err[True]


def test_a_pinched_disc_is_recovered_within_the_nlps_built_at_reset(robot, nominal, planner):
    """The disc on joint 3's path at 25 % is caught between links 2 and 3 (over 90 contact
    steps): it hits again after the first re-plan, so a second one follows; the swing ends at
    the bar slowly enough to grasp, and no re-plan builds an NLP (all were built at reset)."""
    center = place_body(robot, nominal.resample(0.001), 0.25 * nominal.T, 0.05, 3)
    rp = br.Replanner(planner, TARGET, latency=LATENCY, time_limit=10.0)
    rp.reset(nominal)
    built = set(rp.planner._nlps)
    with steady_clock():
        run = br.track(
            robot, nominal, bodies=[br.FreeBody(center=center, radius=0.05, mass=0.4)], replan=rp
        )
    assert set(rp.planner._nlps) == built
    assert len(run.contacts) > 90
    applied = [r for r in run.replans if r.t_applied is not None]
    assert len(applied) >= 2 and applied[1].t_trigger > applied[0].t_applied
    speed = np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1]))
    assert np.linalg.norm(run.tip_error[-1]) < 2e-3 and speed < 0.08


def test_replans_stay_within_the_nlps_built_at_reset(robot, planner, nominal):
    """A re-plan of a re-planned swing longer than the reset plan would need more knots than
    reset built (an NLP build mid-run takes ≈ 0.5 s): its swing time is capped at the reset
    plan's T + T_extra instead."""
    rp = br.Replanner(planner, TARGET, latency=LATENCY, max_iterations=1)
    rp.reset(nominal)
    built = set(rp.planner._nlps)
    long = dataclasses.replace(nominal, t=nominal.t * (nominal.T + rp.T_extra + 0.2) / nominal.T)
    first = rp.solve(0.0, nominal.q[0], nominal.qd[0])
    rp.replans[-1] = dataclasses.replace(first, success=True, plan=long)  # as if it were that
    rp.adopt(rp.replans[-1], 0.0)
    r = rp.solve(0.0, nominal.q[0], nominal.qd[0])
    assert set(rp.planner._nlps) == built
    assert r.plan is None or r.plan.T <= nominal.T + rp.T_extra + 1e-9


def test_the_expected_latency_errs_long(planner, nominal):
    # The warm-up solve of reset is from the plan's own state, faster than a re-plan after a
    # hit: the estimate never goes below LATENCY_GUESS, and follows slower measured solves.
    from brachiation.replan import LATENCY_GUESS

    rp = br.Replanner(planner, TARGET, time_limit=10.0)
    assert rp.expected_latency() == LATENCY_GUESS
    with steady_clock():  # every solve timed at SOLVE = 30 ms
        rp.reset(nominal)
    assert [r.solve_time for r in rp._history] == [pytest.approx(SOLVE)]
    assert rp.expected_latency() == LATENCY_GUESS > SOLVE
    slow = 0.09
    rp._history = [r.__class__(**{**r.__dict__, "solve_time": slow}) for r in rp._history]
    assert rp.expected_latency() == pytest.approx(slow)
    # A failed solve (here one stopped by a 0.25 s time limit) is never applied: not counted.
    failed = rp._history[0].__class__(**{**rp._history[0].__dict__, "solve_time": 0.25})
    rp._history.append(failed.__class__(**{**failed.__dict__, "success": False}))
    assert rp.expected_latency() == pytest.approx(slow)
    assert br.Replanner(planner, TARGET, latency=0.02).expected_latency() == 0.02


def test_a_late_plan_is_refused_only_if_the_robot_is_nearer_the_old_one(replanner, nominal):
    # The new plan is the nominal swing started 0.2 s late; the one tracked is the nominal.
    from brachiation.replan import Replan

    replanner.reset(nominal)
    late = Replan(
        t_detect=0.2,
        t_trigger=0.2,
        t_start=0.2,
        reason="test",
        value=0.0,
        solve_time=0.0,
        success=True,
        status="",
        plan=nominal,
    )
    t = 0.6
    q_at = {s: np.ravel(nominal.at(s)[0]) for s in (t, t - 0.2, t - 0.4)}
    tip = {s: np.asarray(replanner.robot.tip(q)) for s, q in q_at.items()}
    apart = np.linalg.norm(tip[t] - tip[t - 0.2])
    assert apart > replanner.settings.tip_deviation
    # On the old plan: the late plan is refused, with its distance.
    assert replanner.stale(late, t, q_at[t]) == pytest.approx(apart)
    # On the new plan: taken.
    assert replanner.stale(late, t, q_at[t - 0.2]) is None
    # Off both, but farther from the old plan (as after a hit): taken.
    far_old = np.linalg.norm(tip[t - 0.4] - tip[t])
    far_new = np.linalg.norm(tip[t - 0.4] - tip[t - 0.2])
    assert far_new > replanner.settings.tip_deviation and far_old > far_new
    assert replanner.stale(late, t, q_at[t - 0.4]) is None


def test_a_replan_from_an_infeasible_state_stops_when_its_multipliers_diverge(
    robot, planner, nominal
):
    # The tip hit at 65 % of the swing: from the state 20 ms after the contact no swing reaches
    # the bar within the torque headroom (IPOPT reports the problem infeasible after ~730
    # iterations even with 1.5 s more).
    from brachiation.replan import MAX_ITERATIONS

    t, q, qd = post_impact(robot, nominal, 0.65, robot.n)
    rp = br.Replanner(planner, TARGET, time_limit=10.0)
    rp.reset(nominal)
    stopped = rp.solve(t, q, qd)
    assert not stopped.success and "multipliers diverging" in stopped.status
    assert stopped.plan.iterations < 0.7 * MAX_ITERATIONS
    rp.planner.max_multiplier = None  # the stop off: the solve runs to the cap, and fails
    capped = rp.solve(t, q, qd)
    assert not capped.success and "iteration limit" in capped.status
    assert capped.plan.iterations >= MAX_ITERATIONS


def test_the_warm_start_meets_the_rest_of_the_plan_quadratically(replanner, nominal):
    replanner.reset(nominal)
    t, T, N = 0.3, 0.8, 40
    q_plan, qd_plan, _ = nominal.at(t)
    q, qd = np.ravel(q_plan) + 0.1, np.ravel(qd_plan) - 1.0
    warm = replanner._shifted(t, q, qd, T, N)
    s = np.linspace(0.0, 1.0, N + 1)
    stretch = (nominal.T - t) / T
    rest_q, rest_qd, _ = nominal.at(t + s * (nominal.T - t))
    w = ((1.0 - s) ** 2)[:, None]
    np.testing.assert_allclose(warm.t, s * T, atol=1e-12)
    np.testing.assert_allclose(warm.q - rest_q, np.broadcast_to(w * 0.1, rest_q.shape), atol=1e-9)
    np.testing.assert_allclose(
        warm.qd - stretch * rest_qd, w * (qd - stretch * rest_qd[0]), atol=1e-9
    )


def test_the_monitor_fires_on_every_hit_that_tracking_alone_loses(robot, nominal):
    # The hit map's 24 hits tracked by the MPC alone: the monitor, fed what the robot measures
    # (state, applied torque, reference tip), fires on every hit that ends off the bar
    # (> 2 cm or > 0.1 m/s); the first trigger of a re-planning run lies on this trajectory.
    from brachiation._core import Monitor
    from brachiation.experiments.hitmap import FRACTIONS, RECOVERED_ERROR, RECOVERED_SPEED

    fine = nominal.resample(0.001)
    lost = fired = 0
    for point in range(1, robot.n + 1):
        for frac in FRACTIONS:
            center = place_body(robot, fine, frac * nominal.T, 0.05, point)
            disc = br.FreeBody(center=center, radius=0.05, mass=0.4)
            run = br.track(robot, nominal, bodies=[disc])
            speed = np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1]))
            if np.linalg.norm(run.tip_error[-1]) < RECOVERED_ERROR and speed < RECOVERED_SPEED:
                continue
            lost += 1
            monitor = Monitor(robot)
            events = (
                monitor.update(run.t[k], run.q[k], run.qd[k], run.tau[k], run.tip_ref[k])
                for k in range(len(run.tau))
            )
            fired += any(e is not None for e in events)
    assert lost >= 10  # the map's MPC row loses half the hits
    assert fired == lost


def post_impact(robot, nominal, fraction, point):
    """The re-plan benchmark's state after the hit (see ``post_impact_state``)."""
    state = post_impact_state(robot, nominal, fraction, point)
    assert state is not None
    return state


def test_the_swing_time_guess_lies_halfway_to_the_passive_swing_and_the_optimum_between(
    robot, planner, nominal
):
    """After the tip hit at 45 % the passive swing from the new state takes 1.16 s where 0.56 s
    are left: the guess is halfway, the optimum lies between the two, and the knots, counted for
    the upper bound, are at most REPLAN_DT apart."""
    from brachiation.planning import freefall_time
    from brachiation.replan import KNOT_BUCKET, REPLAN_DT

    rp = br.Replanner(planner, TARGET, time_limit=10.0)
    rp.reset(nominal)
    t, q, qd = post_impact(robot, nominal, 0.45, robot.n)
    rest = nominal.T - t
    passive = 2.0 * freefall_time(robot, q, TARGET)
    assert passive > rest + 0.3
    T_lo, T_guess, T_hi = rp.swing_time(t, q)
    assert (T_lo, T_hi) == pytest.approx((0.5 * rest, rest + rp.T_extra))
    assert T_guess == pytest.approx(0.5 * (rest + passive))
    r = rp.solve(t, q, qd)
    assert r.success
    assert rest < r.plan.T < passive
    N = r.plan.t.size - 1
    assert N % KNOT_BUCKET == 0 and T_hi / N <= REPLAN_DT < T_hi / (N - KNOT_BUCKET)
    assert np.diff(r.plan.t).max() <= REPLAN_DT
    # Where the passive swing never reaches the bar within the bound, the guess is the rest.
    t, q, _ = post_impact(robot, nominal, 0.65, robot.n)
    with pytest.raises(br.BrachiationError, match="does not reach x_mid"):
        freefall_time(robot, q, TARGET, t_max=0.5 * rp.swing_time(t, q)[2])
    assert rp.swing_time(t, q)[1] == pytest.approx(nominal.T - t)


@pytest.mark.parametrize(("fraction", "point"), [(0.35, 3), (0.45, 3), (0.45, 4)])
def test_a_replan_on_coarse_knots_tracks_onto_the_bar(robot, planner, nominal, fraction, point):
    """The re-plans that drift most when their torques are replayed open loop (0.06–0.09 rad,
    on knots up to REPLAN_DT apart) are still tracked by the MPC, started on the post-impact
    state, onto the bar: within 0.3 mm at under 0.02 m/s (asserted: 1 mm, 0.05 m/s)."""
    from brachiation.replan import REPLAN_DT

    rp = br.Replanner(planner, TARGET, time_limit=10.0)
    rp.reset(nominal)
    t, q, qd = post_impact(robot, nominal, fraction, point)
    r = rp.solve(t, q, qd)
    assert r.success
    assert np.diff(r.plan.t).max() <= REPLAN_DT
    assert r.plan.replay_error > 0.03  # rad: the torques alone do not land on the bar
    run = br.track(robot, r.plan)
    np.testing.assert_allclose(run.q[0], q, atol=1e-12)
    assert np.linalg.norm(run.tip_error[-1]) < 1e-3
    assert np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])) < 0.05
