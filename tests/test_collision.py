"""Collision queries (parry capsules and discs) against an independent exact numpy geometry."""

import math

import numpy as np
import pytest

import brachiation as br

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


# --- independent reference geometry (exact in the plane) -------------------------------------


def point_segment(p, a, b):
    """Euclidean distance from point p to the segment a–b."""
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def segments_cross(a, b, c, d):
    """Proper or touching intersection of segments a–b and c–d."""
    d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
    d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
    return d1 * d2 <= 0.0 and d3 * d4 <= 0.0


def segment_segment(a, b, c, d):
    """Distance between two planar segments: 0 if they meet, else the best endpoint distance."""
    if segments_cross(a, b, c, d):
        return 0.0
    return min(
        point_segment(a, c, d),
        point_segment(b, c, d),
        point_segment(c, a, b),
        point_segment(d, a, b),
    )


def joints(robot, q):
    th = np.cumsum(q)
    steps = np.asarray(robot.lengths)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def ref_distances(robot, q, obstacles):
    p = joints(robot, q)
    return np.array(
        [
            [
                point_segment(np.array(o.center), p[i], p[i + 1]) - robot.link_radius - o.radius
                for o in obstacles
            ]
            for i in range(robot.n)
        ]
    ).reshape(robot.n, len(obstacles))


def ref_self_clearance(robot, q):
    p = joints(robot, q)
    n = robot.n
    vals = [
        segment_segment(p[i], p[i + 1], p[j], p[j + 1]) - 2 * robot.link_radius
        for i in range(n)
        for j in range(i + 2, n)
    ]
    return min(vals, default=math.inf)


def random_discs(rng, m):
    return [
        br.Obstacle(center=rng.uniform(-1.5, 1.5, 2), radius=float(rng.uniform(0.02, 0.3)))
        for _ in range(m)
    ]


@pytest.fixture
def robot():
    return br.Robot.paper()


# --- link–disc distances ----------------------------------------------------------------------


def test_distances_match_exact_point_segment_geometry(robot):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, robot.n)
        obs = random_discs(rng, int(rng.integers(1, 6)))
        d = robot.distances(q, obs)
        assert d.shape == (robot.n, len(obs))
        np.testing.assert_allclose(d, ref_distances(robot, q, obs), rtol=0, atol=1e-12)
        assert robot.clearance(q, obs) == pytest.approx(d.min(), abs=1e-15)


def test_other_robots_and_zero_link_radius():
    rng = np.random.default_rng(1)
    for n, radius in [(2, 0.0), (3, 0.05), (6, 0.01)]:
        r = br.Robot(
            lengths=rng.uniform(0.1, 0.5, n),
            masses=np.ones(n),
            coms=np.full(n, 0.05),
            inertias=np.full(n, 0.01),
            link_radius=radius,
        )
        for _ in range(30):
            q = rng.uniform(-math.pi, math.pi, n)
            obs = random_discs(rng, 3)
            np.testing.assert_allclose(
                r.distances(q, obs), ref_distances(r, q, obs), rtol=0, atol=1e-12
            )


def test_penetration_is_negative_with_the_overlap_depth(robot):
    q = np.array([-math.pi / 2, 0.0, 0.0, 0.0])  # hanging straight down, tip at (0, −1.42)
    r_link = robot.link_radius
    for delta in [0.0, 0.01, 0.05, 0.1, 0.119, 0.121, 0.3]:
        obs = [br.Obstacle(center=(delta, -0.5), radius=0.1)]  # beside link 2's axis
        c = robot.clearance(q, obs)
        assert c == pytest.approx(delta - 0.1 - r_link, abs=1e-12)
        assert (c < 0) == (delta < 0.1 + r_link)
    # Beyond the tip: the capsule's round end.
    obs = [br.Obstacle(center=(0.03, -1.42 - 0.04), radius=0.01)]
    assert robot.clearance(q, obs) == pytest.approx(0.05 - 0.01 - r_link, abs=1e-12)


def test_empty_obstacles(robot):
    assert robot.clearance(Q0, []) == math.inf
    assert robot.distances(Q0, []).shape == (4, 0)
    qs = np.tile(Q0, (5, 1))
    np.testing.assert_array_equal(robot.clearance(qs, ()), np.full(5, math.inf))
    assert robot.distances(qs, []).shape == (5, 4, 0)


# --- self-collision ---------------------------------------------------------------------------


def test_self_clearance_matches_exact_segment_segment_geometry(robot):
    rng = np.random.default_rng(2)
    for _ in range(300):
        q = rng.uniform(-math.pi, math.pi, robot.n)
        assert robot.self_clearance(q) == pytest.approx(ref_self_clearance(robot, q), abs=1e-12)


def test_self_clearance_crossing_and_two_links():
    # Five links folded so that link 3 crosses link 1: axes meet, clearance −2·link_radius.
    r = br.Robot(
        lengths=[0.4, 0.2, 0.4, 0.2, 0.2],
        masses=np.ones(5),
        coms=np.full(5, 0.1),
        inertias=np.full(5, 0.01),
        link_radius=0.02,
    )
    q = np.array([0.0, 2.5, 2.0, 0.3, 0.3])
    p = joints(r, q)
    assert segments_cross(p[0], p[1], p[2], p[3])
    assert r.self_clearance(q) == pytest.approx(-0.04, abs=1e-12)
    two = br.Robot([0.3, 0.3], [1.0, 1.0], [0.1, 0.1], [0.01, 0.01])
    assert two.self_clearance([0.1, 3.1]) == math.inf
    np.testing.assert_array_equal(two.self_clearance(np.zeros((3, 2))), np.full(3, math.inf))


def test_self_clearance_of_the_paper_start_pose_is_large(robot):
    # The start pose is a wide open chain: its non-adjacent links are far apart.
    assert robot.self_clearance(Q0) == pytest.approx(ref_self_clearance(robot, Q0), abs=1e-12)
    assert robot.self_clearance(Q0) > 0.3


# --- batching ---------------------------------------------------------------------------------


def test_batched_equals_looped(robot):
    rng = np.random.default_rng(3)
    qs = rng.uniform(-math.pi, math.pi, (50, robot.n))
    obs = random_discs(rng, 10)
    c = robot.clearance(qs, obs)
    d = robot.distances(qs, obs)
    s = robot.self_clearance(qs)
    assert c.shape == (50,) and d.shape == (50, robot.n, 10) and s.shape == (50,)
    for k, q in enumerate(qs):
        assert c[k] == robot.clearance(q, obs)
        np.testing.assert_array_equal(d[k], robot.distances(q, obs))
        assert s[k] == robot.self_clearance(q)
    # Lists of lists work like arrays; a batch of one stays a batch.
    np.testing.assert_array_equal(robot.clearance(qs[:3].tolist(), obs), c[:3])
    assert robot.clearance(qs[:1], obs).shape == (1,)
    assert robot.clearance(np.empty((0, robot.n)), obs).shape == (0,)


# --- the paper's obstacle scenario (CONVENTIONS.md) ---------------------------------------------


def ik_three_links_then_vertical(robot, target, up):
    """A pose whose last link is vertical and ends at `target` (from below if `up`)."""
    L = robot.lengths[0]
    j4 = np.array(target) - np.array([0.0, L if up else -L])
    th1 = -math.pi / 2 if up else 0.0
    j2 = L * np.array([math.cos(th1), math.sin(th1)])
    v = j4 - j2
    dist = np.linalg.norm(v)
    half = math.acos(dist / (2 * L))
    th2 = math.atan2(v[1], v[0]) + half
    th3 = math.atan2(v[1], v[0]) - half
    th4 = math.pi / 2 if up else -math.pi / 2
    th = np.array([th1, th2, th3, th4])
    return np.concatenate([[th[0]], np.diff(th)])


def test_paper_obstacle_scenario_geometry(robot):
    obs = [br.Obstacle(center=(0.55, -0.2), radius=0.1)]
    target = (0.5, 0.0)
    # The start pose keeps well clear of the disc; the target itself lies outside it.
    c0 = robot.clearance(Q0, obs)
    assert c0 == pytest.approx(ref_distances(robot, Q0, obs).min(), abs=1e-12)
    # The chain hangs away from the disc, so the nearest point is the grip itself.
    assert c0 == pytest.approx(math.hypot(0.55, 0.2) - 0.1 - 0.02, abs=1e-12)
    assert math.dist(target, (0.55, -0.2)) - 0.1 > 0.1
    # Reaching the target with the last link from below passes through the disc …
    q_up = ik_three_links_then_vertical(robot, target, up=True)
    np.testing.assert_allclose(robot.tip(q_up), target, atol=1e-12)
    assert robot.clearance(q_up, obs) == pytest.approx(0.05 - 0.1 - 0.02, abs=1e-12)
    assert np.argmin(robot.distances(q_up, obs)[:, 0]) == 3
    # … from above it does not.
    q_down = ik_three_links_then_vertical(robot, target, up=False)
    np.testing.assert_allclose(robot.tip(q_down), target, atol=1e-12)
    assert robot.clearance(q_down, obs) > 0.0


# --- bad input --------------------------------------------------------------------------------


def test_bad_input_names_the_argument(robot):
    obs = [br.Obstacle(center=(0.5, 0.0), radius=0.1)]
    with pytest.raises(br.ShapeError, match="`q`"):
        robot.clearance([0.0, 0.0, 0.0], obs)
    with pytest.raises(br.ShapeError, match="`q`"):
        robot.distances(np.zeros((3, 5)), obs)
    with pytest.raises(br.ShapeError, match="`q`"):
        robot.self_clearance(np.zeros((2, 2, 4)))
    with pytest.raises(br.ShapeError, match="`q`"):
        robot.clearance("abc", obs)
    with pytest.raises(br.NonFiniteError, match="`q`"):
        robot.clearance([0.0, math.nan, 0.0, 0.0], obs)
    with pytest.raises(br.NonFiniteError, match="`q`"):
        robot.self_clearance(np.array([[0.0, 0.0, math.inf, 0.0]]))
    with pytest.raises(br.ParameterError, match=r"`obstacles\[1\]`"):
        robot.clearance(Q0, [obs[0], (0.5, 0.1)])
    with pytest.raises(br.ParameterError, match=r"`obstacles`.*single Obstacle"):
        robot.distances(Q0, obs[0])
    with pytest.raises(br.ParameterError, match="`obstacles`"):
        robot.clearance(Q0, 3.0)
    for bad in [{"radius": 0.0}, {"radius": -0.1}, {"radius": math.nan}]:
        with pytest.raises(ValueError, match="radius"):
            br.Obstacle(center=(0.0, 0.0), **bad)
    with pytest.raises(ValueError, match="center"):
        br.Obstacle(center=(math.nan, 0.0), radius=0.1)
    assert issubclass(br.ParameterError, ValueError) and issubclass(br.ShapeError, ValueError)
