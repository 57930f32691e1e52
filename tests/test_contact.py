"""Free bodies, walls and impacts: momentum and energy identities against an independent numpy
computation, no tunnelling, the closed loop with a disc on the path, bad input."""

import math

import numpy as np
import pytest

import brachiation as br

DT = 1e-3
Q0 = [-2.35, 0.0, -1.55, 0.0]


# --- independent kinematics (numpy, from joint positions only) --------------------------------


def absolute(q):
    return np.cumsum(q)


def material_point(robot, q0, link, p0, q):
    """Where the point of `link` that sits at `p0` for `q0` is for `q`."""
    th0, th = absolute(q0)[link], absolute(q)[link]
    j0, j = robot.joint_positions(q0)[link], robot.joint_positions(q)[link]
    c0, s0 = math.cos(th0), math.sin(th0)
    d = np.asarray(p0) - j0
    local = np.array([c0 * d[0] + s0 * d[1], -s0 * d[0] + c0 * d[1]])
    c, s = math.cos(th), math.sin(th)
    return j + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])


def numeric_jacobian(robot, q, link, p, h=1e-6):
    q = np.asarray(q, dtype=float)
    cols = []
    for i in range(robot.n):
        e = np.zeros(robot.n)
        e[i] = h
        a = material_point(robot, q, link, p, q + e)
        b = material_point(robot, q, link, p, q - e)
        cols.append((a - b) / (2 * h))
    return np.stack(cols, axis=1)


def robot_angular_momentum(robot, q, qd):
    """About the grip: Σ m_i c_i × v_ci + I_i ω_i (no mass matrix involved). Link i's frame
    has the angle Σ_{k≤i} (α_k + q_k) and its COM sits at ``coms[i]`` in it."""
    th = np.cumsum(np.asarray(robot.placements)[:, 2] + q)
    w = np.cumsum(qd)
    pts = robot.joint_positions(q)
    v = np.zeros(2)  # velocity of joint i
    total = 0.0
    for i in range(robot.n):
        rot = np.array([[math.cos(th[i]), -math.sin(th[i])], [math.sin(th[i]), math.cos(th[i])]])
        r = rot @ robot.coms[i]
        c = pts[i] + r
        vc = v + w[i] * np.array([-r[1], r[0]])
        total += robot.masses[i] * (c[0] * vc[1] - c[1] * vc[0]) + robot.inertias[i] * w[i]
        b = pts[i + 1] - pts[i]
        v = v + w[i] * np.array([-b[1], b[0]])
    # Armature is a joint-space inertia ½ a_i q̇_i²: of it only the grip rotor's a_1 q̇_1 is
    # momentum conjugate to q1, the rotation of the whole chain about the grip.
    return total + robot.armature[0] * qd[0]


def disc_state(model):
    (b,) = model.body_states()
    (spin,) = model.spins
    return np.array(b.center), np.array(b.velocity), spin, b.mass, b.radius


def disc_angular_momentum(center, vel, spin, mass, radius):
    return mass * (center[0] * vel[1] - center[1] * vel[0]) + 0.5 * mass * radius**2 * spin


def approaching_disc(robot, q, link, frac, speed, slip, radius=0.05, mass=0.4, gap=1e-3):
    p = robot.joint_positions(q)
    e = p[link + 1] - p[link]
    e /= np.linalg.norm(e)
    n = np.array([-e[1], e[0]])
    c = p[link] + frac * robot.lengths[link] * e + (robot.link_radius + radius + gap) * n
    v = -speed * n + slip * e
    return br.FreeBody(center=c, radius=radius, mass=mass, velocity=tuple(v))


def random_impacts(robot, rng, count, e, mu):
    """(model, x_before, x_after, event) for `count` single impacts at random states."""
    out = []
    for _ in range(50 * count):  # a bounded search: fails below instead of hanging
        if len(out) == count:
            break
        q = rng.uniform(-2.5, 2.5, 4)
        qd = rng.uniform(-2.0, 2.0, 4)
        body = approaching_disc(
            robot, q, int(rng.integers(4)), rng.uniform(0.05, 0.95), rng.uniform(1.5, 5.0),
            rng.uniform(-3, 3),
        )  # fmt: skip
        if robot.clearance(q, [br.Obstacle(body.center, body.radius)]) <= 0:
            continue
        m = br.ContactModel(robot, [body], restitution=e, friction=mu)
        x0 = np.concatenate([q, qd])
        before = disc_state(m)
        x1 = m.resolve(x0, DT)
        if len(m.contacts) == 1:
            out.append((m, x0, x1, m.contacts[0], before))
    assert len(out) == count, f"only {len(out)} of {count} random impacts in {50 * count} draws"
    return out


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


# --- one impact -------------------------------------------------------------------------------


@pytest.mark.parametrize(("e", "mu"), [(1.0, 0.0), (0.5, 0.3), (0.0, 1.0)])
@pytest.mark.parametrize("kind", ["paper", "general"])
def test_impact_impulses_are_equal_and_opposite(robot, make_general, kind, e, mu):
    """Also on a general 4-link robot (rotated frames, off-axis COMs and tip, armature), whose
    capsules run along its bones."""
    robot = robot if kind == "paper" else make_general(4)
    rng = np.random.default_rng(int(10 * e + 100 * mu))
    for m, x0, x1, ev, before in random_impacts(robot, rng, 25, e, mu):
        _, v0, w0, mass, radius = before
        c1, v1, w1, _, _ = disc_state(m)
        P = ev.impulse
        assert ev.link is not None and ev.body == 0 and ev.obstacle is None
        # Disc: m Δv = P; robot: M Δq̇ = −Jᵀ P with J differentiated numerically here.
        np.testing.assert_allclose(mass * (v1 - v0), P, atol=1e-12)
        M = robot.mass_matrix(x0[:4])
        J = numeric_jacobian(robot, x0[:4], ev.link, ev.point)
        np.testing.assert_allclose(M @ (x1[4:] - x0[4:]), -J.T @ P, atol=1e-7)
        # Angular momentum about the grip: the grip's reaction has no moment about it.
        L0 = robot_angular_momentum(robot, x0[:4], x0[4:]) + disc_angular_momentum(*before)
        L1 = robot_angular_momentum(robot, x1[:4], x1[4:]) + disc_angular_momentum(
            c1, v1, w1, mass, radius
        )
        assert L1 == pytest.approx(L0, abs=1e-12 * max(1.0, abs(L0)))
        # Kinetic energy (robot.energy, independent of the contact code) never grows.
        spin = 0.25 * mass * radius**2  # ½ I ω² / ω² for a uniform disc
        k0 = robot.energy(x0[:4], x0[4:])[0] + 0.5 * mass * v0 @ v0 + spin * w0**2
        k1 = robot.energy(x1[:4], x1[4:])[0] + 0.5 * mass * v1 @ v1 + spin * w1**2
        assert k1 <= k0 * (1 + 1e-11)
        if e == 1.0 and mu == 0.0:
            assert k1 == pytest.approx(k0, rel=1e-12)
        # Coulomb: the impulse lies in the friction cone around the normal.
        n = ev.normal
        pn, pt = P @ n, P @ np.array([-n[1], n[0]])
        assert pn > 0 and abs(pt) <= mu * pn * (1 + 1e-12) + 1e-15


def test_frictionless_impulse_matches_the_effective_mass_formula(robot):
    rng = np.random.default_rng(7)
    for e in (0.0, 0.6, 1.0):
        for _, x0, _, ev, before in random_impacts(robot, rng, 20, e, 0.0):
            _, v0, _, mass, _ = before
            n = ev.normal
            J = numeric_jacobian(robot, x0[:4], ev.link, ev.point)
            Minv = np.linalg.inv(robot.mass_matrix(x0[:4]))
            u_n = (v0 - J @ x0[4:]) @ n  # approach speed of the disc relative to the link
            assert u_n < 0
            k = n @ J @ Minv @ J.T @ n + 1 / mass
            expected = -(1 + (e if -u_n > 0.01 else 0.0)) * u_n / k
            np.testing.assert_allclose(ev.impulse, expected * n, rtol=1e-7, atol=1e-12)


def test_disc_on_a_wall_and_two_discs(robot):
    # Head-on elastic collision of equal discs swaps their velocities; a disc hitting a wall
    # reverses. Far from the robot (which hangs still).
    x = np.array([-math.pi / 2, 0, 0, 0, 0, 0, 0, 0])
    a = br.FreeBody(center=(2.0, 0.0), radius=0.05, mass=0.4, velocity=(1.0, 0.0))
    b = br.FreeBody(center=(2.2, 0.0), radius=0.05, mass=0.4, velocity=(0.0, 0.0))
    wall = br.Obstacle(center=(2.6, 0.0), radius=0.1)
    m = br.ContactModel(robot, [a, b], [wall], restitution=1.0, friction=0.0)
    m.rollout(x, np.zeros((600, 3)), DT)
    kinds = [(c.link, c.body, c.other_body, c.obstacle) for c in m.contacts]
    assert kinds[0] == (None, 0, 1, None)
    assert (None, 1, None, 0) in kinds
    # Every event and history rebuilds from its fields (as a loaded run file does).
    for c in m.contacts:
        fields = ("t", "link", "body", "obstacle", "other_body", "impulse", "point", "normal")
        args = [getattr(c, f) for f in fields]
        assert br.ContactEvent(*args, c.gap) == c
    for h in m.bodies:
        back = br.BodyTrajectory(h.position, h.velocity, h.spin, h.radius, h.mass)
        assert len(back) == len(h) and (back.radius, back.mass) == (h.radius, h.mass)
        for f in ("position", "velocity", "spin"):
            np.testing.assert_array_equal(getattr(back, f), getattr(h, f))
    (va, vb) = (np.array(s.velocity) for s in m.body_states())
    # a stopped, b came back from the wall at 1 m/s and then hit a: a leaves at −1 m/s.
    np.testing.assert_allclose(va, [-1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(vb, [0.0, 0.0], atol=1e-12)


# --- continuous detection ---------------------------------------------------------------------


@pytest.mark.parametrize("speed", [1.0, 2.5, 5.0])
@pytest.mark.parametrize(("link_radius", "radius"), [(0.02, 0.05), (0.0, 0.002)])
def test_no_tunnelling_at_one_kilohertz(speed, link_radius, radius):
    r = br.Robot(
        [0.355] * 4, [0.35, 0.56, 0.56, 0.35], [0.2059, 0.1832, 0.1718, 0.1491],
        [0.015, 0.024, 0.024, 0.015], link_radius=link_radius,
    )  # fmt: skip
    # A 2 mm disc on a zero-thickness link moves 5 mm per step at 5 m/s: a check at the steps
    # alone would miss it.
    x = np.array([-math.pi / 2, 0, 0, 0, 0, 0, 0, 0])
    start = 0.3 + 0.41 * speed * DT
    body = br.FreeBody(center=(start, -0.5), radius=radius, mass=0.4, velocity=(-speed, 0.0))
    m = br.ContactModel(r, [body], restitution=0.8, friction=0.3)
    k = int(2 * start / speed / DT) + 20
    states = m.rollout(x, np.zeros((k, 3)), DT)
    traj = m.bodies[0]
    assert states.shape == (k + 1, 8) and traj.position.shape == (k + 1, 2)
    gaps = [
        r.clearance(states[i, :4], [br.Obstacle(center=traj.position[i], radius=radius)])
        for i in range(k + 1)
    ]
    assert min(gaps) > -1e-6
    assert np.all(traj.position[:, 0] > 0), "the disc passed through the chain"
    assert traj.velocity[-1, 0] > 0
    assert len(m.contacts) >= 1 and m.contacts[0].link in (1, 2)


# --- the closed loop --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def swing(robot):
    return br.plan(robot, q0=Q0, target=(0.8, 0.0))


def test_track_knocks_a_resting_disc_away(robot, swing):
    fine = swing.resample(0.001)
    k_hit = int(0.6 / 0.001)
    center = tuple(fine.tip[k_hit])  # on the planned tip path
    body = br.FreeBody(center=center, radius=0.05, mass=0.4)
    run = br.track(robot, swing, controller=br.OpenLoop(), bodies=[body], friction=0.0)
    free = br.track(robot, swing, controller=br.OpenLoop())
    K = run.tau.shape[0]
    traj = run.bodies[0]
    assert traj.position.shape == (K + 1, 2) and traj.velocity.shape == (K + 1, 2)
    assert run.contacts, "the swing hits the disc"
    first = run.contacts[0]
    assert first.link == 3 and first.body == 0 and 0.4 < first.t <= 0.6 + 1e-9
    # Before the hit the run is the contact-free one; after it they differ.
    k1 = round(first.t / 0.001)
    np.testing.assert_array_equal(run.q[:k1], free.q[:k1])
    assert np.abs(run.q[-1] - free.q[-1]).max() > 1e-3
    # The disc starts at rest, leaves with the summed impulses / m along the way the tip moved.
    np.testing.assert_array_equal(traj.velocity[:k1], 0.0)
    total = np.sum([c.impulse for c in run.contacts], axis=0)
    np.testing.assert_allclose(traj.velocity[-1], total / 0.4, atol=1e-12)
    tip_v = robot.tip_velocity(free.q[k1], free.qd[k1])
    assert traj.velocity[-1] @ tip_v > 0.5 * np.linalg.norm(traj.velocity[-1]) * np.linalg.norm(
        tip_v
    )
    # Floating (no gravity): straight line at constant speed once it is free.
    last = round(run.contacts[-1].t / 0.001)
    seg = traj.position[last:]
    steps = np.diff(seg, axis=0)
    np.testing.assert_allclose(
        steps, np.outer(np.ones(len(steps)), traj.velocity[-1] * 1e-3), atol=1e-12
    )


def test_track_with_a_wall_stays_out_of_it(robot, swing):
    fine = swing.resample(0.001)
    wall = br.Obstacle(center=tuple(fine.tip[500] + [0.0, -0.03]), radius=0.05)
    run = br.track(robot, swing, controller=br.PDFeedforward(robot), obstacles=[wall])
    assert run.contacts and all(c.obstacle == 0 and c.body is None for c in run.contacts)
    assert run.bodies == []
    # The PD controller keeps pushing the tip into the wall: a resting contact, whose overlap
    # stays at the model's slop (0.1 mm) plus what one step's acceleration adds.
    assert np.min(robot.clearance(run.q, [wall])) > -5e-4
    # The wall on the tip's path stops the swing short of the bar: the run says so.
    assert run.completed and run.fallbacks == 0
    assert run.status.startswith("missed the bar: the tip is ")


def test_gravity_on_a_free_body(robot, swing):
    body = br.FreeBody(center=(3.0, 1.0), radius=0.05, mass=0.4, velocity=(0.5, 2.0), gravity=True)
    run = br.track(robot, swing, controller=br.OpenLoop(), bodies=[body], duration=0.3)
    t = run.t
    p = run.bodies[0].position
    np.testing.assert_allclose(p[:, 0], 3.0 + 0.5 * t, atol=1e-12)
    np.testing.assert_allclose(p[:, 1], 1.0 + 2.0 * t - 0.5 * 9.81 * t**2, atol=1e-12)
    assert run.contacts == []


# --- bad input --------------------------------------------------------------------------------


def test_rebuilt_events_and_histories_reject_bad_fields():
    ok = dict(t=0.1, impulse=(1.0, 0.0), point=(0.0, 0.0), normal=(1.0, 0.0), gap=0.0)
    with pytest.raises(br.ParameterError, match="no contact pair"):
        br.ContactEvent(link=1, body=None, obstacle=None, other_body=None, **ok)
    with pytest.raises(br.ParameterError, match="no contact pair"):
        br.ContactEvent(link=1, body=0, obstacle=2, other_body=None, **ok)
    with pytest.raises(br.ShapeError, match="normal"):
        br.ContactEvent(0.1, 1, 0, None, None, (1.0, 0.0), (0.0, 0.0), (1.0,), 0.0)
    with pytest.raises(br.ParameterError, match="gap"):
        br.ContactEvent(link=1, body=0, obstacle=None, other_body=None, **{**ok, "gap": math.nan})
    p = np.zeros((3, 2))
    with pytest.raises(br.ShapeError, match="velocity"):
        br.BodyTrajectory(p, np.zeros((2, 2)), np.zeros(3), 0.05, 0.4)
    with pytest.raises(br.ShapeError, match="spin"):
        br.BodyTrajectory(p, p, np.zeros(4), 0.05, 0.4)
    with pytest.raises(br.ParameterError, match="mass"):
        br.BodyTrajectory(p, p, np.zeros(3), 0.05, 0.0)


def test_bad_bodies_raise_value_errors_naming_the_field(robot, swing):
    for kw, name in [
        ({"radius": 0.0}, "radius"),
        ({"radius": -0.05}, "radius"),
        ({"radius": math.nan}, "radius"),
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"mass": math.inf}, "mass"),
        ({"velocity": (math.nan, 0.0)}, "velocity"),
    ]:
        with pytest.raises(ValueError, match=name):
            br.FreeBody(center=(0.5, 0.0), **kw)
    with pytest.raises(ValueError, match="center"):
        br.FreeBody(center=(math.nan, 0.0))
    with pytest.raises(ValueError, match="center"):
        br.FreeBody(center=(0.0, 0.0, 1.0))
    ok = br.FreeBody(center=(0.5, 0.0))
    with pytest.raises(br.ParameterError, match=r"`bodies\[1\]`"):
        br.ContactModel(robot, [ok, br.Obstacle((0.0, 0.0), 0.1)])
    with pytest.raises(br.ParameterError, match="single FreeBody"):
        br.ContactModel(robot, ok)
    with pytest.raises(br.ParameterError, match=r"`obstacles\[0\]`"):
        br.ContactModel(robot, [ok], [ok])
    for kw in [{"restitution": 1.5}, {"restitution": -0.1}, {"friction": -0.2}, {"slop": math.nan}]:
        with pytest.raises(br.ParameterError, match=next(iter(kw))):
            br.ContactModel(robot, [ok], **kw)
    with pytest.raises(br.ParameterError, match=r"`bodies\[0\]`"):
        br.track(robot, swing, bodies=["disc"])
    with pytest.raises(br.ParameterError, match="restitution"):
        br.track(robot, swing, bodies=[ok], restitution=2.0)
    m = br.ContactModel(robot, [ok])
    with pytest.raises(br.ShapeError, match="`x`"):
        m.step(0.001, np.zeros(7))
    with pytest.raises(br.NonFiniteError, match="`x`"):
        m.step(0.001, [0, 0, math.nan, 0, 0, 0, 0, 0])
    with pytest.raises(br.ParameterError, match="`t`"):
        m.step(0.0, np.zeros(8))
    with pytest.raises(br.ParameterError, match="`dt`"):
        m.rollout(np.zeros(8), np.zeros((3, 3)), -1.0)
