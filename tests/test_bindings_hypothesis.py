"""Property tests of the binding layer: whatever array-like arrives, the answer is either a
finite result of the documented shape or a ``ValueError`` subclass naming the argument — never a
``TypeError``, a Rust panic (``PanicException``) or a silent NaN."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import brachiation as br
from conftest import general_robot

SETTINGS = settings(
    max_examples=50,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
PAPER = br.Robot.paper()


@st.composite
def robots(draw) -> br.Robot:
    """The paper's robot, a random physical rod chain of 2–7 links, or a random general chain
    of 2–6 links (rotated frames, off-axis COMs, armature, mixed actuation: torque arrays of
    n_actuated, not n − 1, entries)."""
    n = draw(st.sampled_from([0, 2, 3, 5, 7, -2, -4, -6]))
    if n == 0:
        return PAPER
    if n < 0:
        return general_robot(np.random.default_rng(draw(st.integers(0, 2**32 - 1))), -n)
    unit = st.floats(0.1, 0.9)
    lengths = np.array(draw(st.lists(st.floats(0.1, 0.6), min_size=n, max_size=n)))
    masses = np.array(draw(st.lists(st.floats(0.1, 1.5), min_size=n, max_size=n)))
    coms = np.array(draw(st.lists(unit, min_size=n, max_size=n))) * lengths
    f = np.array(draw(st.lists(st.floats(0.02, 0.2), min_size=n, max_size=n)))
    return br.Robot(lengths, masses, coms, f * masses * lengths**2)


def finite_vectors(k: int, bound: float):
    """A valid (k,) vector in any of the forms users pass: float64, float32, ints, a list."""
    values = st.lists(st.floats(-bound, bound), min_size=k, max_size=k)
    return st.one_of(
        values.map(np.array),
        values.map(lambda v: np.array(v, dtype=np.float32)),
        values.map(lambda v: [round(x) for x in v]),
        values,
        st.lists(st.integers(-3, 3), min_size=k, max_size=k).map(np.array),
    )


def bad_vectors(k: int):
    """Anything that is not a finite (k,) vector: other shapes (including 2-D (k, 1) and (1, k)),
    NaN or inf in the right shape, scalars, nested or ragged lists, strings, None."""
    floats = st.floats(-1e3, 1e3)
    wrong_shape = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6).filter(
        lambda s: s != (k,)
    )
    non_finite = st.lists(floats, min_size=k, max_size=k).flatmap(
        lambda v: st.tuples(st.integers(0, k - 1), st.sampled_from([np.nan, np.inf, -np.inf])).map(
            lambda iv: [iv[1] if i == iv[0] else x for i, x in enumerate(v)]
        )
    )
    return st.one_of(
        hnp.arrays(np.float64, wrong_shape, elements=floats),
        st.just(np.zeros((k, 1))),
        st.just(np.zeros((1, k))),
        non_finite,
        non_finite.map(np.array),
        st.integers(-5, 5),
        floats,
        st.lists(floats, max_size=2 * k + 2).filter(lambda v: len(v) != k),
        st.lists(st.lists(floats, min_size=1, max_size=3), min_size=1, max_size=3),
        st.just([[0.0] * k, [0.0]]),
        st.text(max_size=4),
        st.none(),
    )


# name → the array arguments in order, as (argument name, expected length for the robot).
N = lambda robot: robot.n  # noqa: E731
NU = lambda robot: robot.n_actuated  # noqa: E731
METHODS = {
    "mass_matrix": [("q", N)],
    "bias": [("q", N), ("qd", N)],
    "gravity": [("q", N)],
    "forward_dynamics": [("q", N), ("qd", N), ("tau", NU)],
    "inverse_dynamics": [("q", N), ("qd", N), ("qdd", N)],
    "joint_positions": [("q", N)],
    "tip": [("q", N)],
    "tip_jacobian": [("q", N)],
    "tip_velocity": [("q", N), ("qd", N)],
    "energy": [("q", N), ("qd", N)],
    "linearize": [("q", N), ("qd", N), ("tau", NU)],
}
BOUNDS = {"q": 10.0, "qd": 20.0, "tau": 50.0, "qdd": 100.0}


def expected_shapes(name: str, robot):
    n = robot.n
    return {
        "mass_matrix": [(n, n)],
        "bias": [(n,)],
        "gravity": [(n,)],
        "forward_dynamics": [(n,)],
        "inverse_dynamics": [(n,)],
        "joint_positions": [(n + 1, 2)],
        "tip": [(2,)],
        "tip_jacobian": [(2, n)],
        "tip_velocity": [(2,)],
        "energy": [(), ()],
        "linearize": [(2 * n, 2 * n), (2 * n, robot.n_actuated)],
    }[name]


def assert_clean_value_error(excinfo, arg: str):
    err = excinfo.value
    assert isinstance(err, br.ShapeError | br.NonFiniteError | br.ParameterError), repr(err)
    assert f"`{arg}`" in str(err), str(err)


@SETTINGS
@given(data=st.data(), robot=robots(), name=st.sampled_from(sorted(METHODS)))
def test_malformed_array_argument_is_a_clean_value_error(data, robot, name):
    spec = METHODS[name]
    args = [data.draw(finite_vectors(size(robot), BOUNDS[a])) for a, size in spec]
    which = data.draw(st.integers(0, len(spec) - 1))
    arg, size = spec[which]
    args[which] = data.draw(bad_vectors(size(robot)), label=arg)
    with pytest.raises(ValueError) as excinfo:
        getattr(robot, name)(*args)
    assert_clean_value_error(excinfo, arg)


@SETTINGS
@given(data=st.data(), robot=robots(), name=st.sampled_from(sorted(METHODS)))
def test_valid_input_gives_finite_output_of_the_documented_shape(data, robot, name):
    args = [data.draw(finite_vectors(size(robot), BOUNDS[a])) for a, size in METHODS[name]]
    out = getattr(robot, name)(*args)
    outs = out if isinstance(out, tuple) else (out,)
    for o, shape in zip(outs, expected_shapes(name, robot), strict=True):
        o = np.asarray(o)
        assert o.shape == shape
        assert o.dtype == np.float64
        assert np.all(np.isfinite(o))


@SETTINGS
@given(data=st.data(), robot=robots())
def test_simulate_rejects_malformed_input_cleanly(data, robot):
    n, nu = robot.n, robot.n_actuated
    x0 = data.draw(finite_vectors(2 * n, 1.0))
    k = data.draw(st.integers(0, 5))
    tau = np.zeros((k, nu))
    dt = 1e-3
    which = data.draw(st.sampled_from(["x0", "tau", "dt"]))
    if which == "x0":
        x0 = data.draw(bad_vectors(2 * n))
    elif which == "tau":
        shapes = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5).filter(
            lambda s: len(s) != 2 or s[1] != nu
        )
        tau = data.draw(
            st.one_of(
                hnp.arrays(np.float64, shapes),
                st.just(np.full((2, nu), np.nan)),
                st.just(np.r_[np.zeros(nu - 1), np.inf][None]),
                st.just([[0.0] * nu, [0.0] * (nu + 1)]),
                st.text(max_size=3),
            )
        )
    else:
        dt = data.draw(st.sampled_from([0.0, -1e-3, np.nan, np.inf, -np.inf]))
    with pytest.raises(ValueError) as excinfo:
        br.simulate(robot, x0, tau, dt)
    assert_clean_value_error(excinfo, which)


@SETTINGS
@given(
    robot=robots(),
    data=st.data(),
    dt=st.floats(1e-4, 1e-2),
)
def test_simulate_valid_input_gives_finite_states(robot, data, dt):
    n = robot.n
    x0 = np.r_[data.draw(finite_vectors(n, 3.0)), data.draw(finite_vectors(n, 1.0))]
    k = data.draw(st.integers(0, 20))
    tau = data.draw(hnp.arrays(np.float64, (k, robot.n_actuated), elements=st.floats(-0.5, 0.5)))
    xs = br.simulate(robot, x0, tau, dt)
    assert xs.shape == (k + 1, 2 * n) and xs.dtype == np.float64
    assert np.all(np.isfinite(xs))
    np.testing.assert_array_equal(xs[0], np.asarray(x0, dtype=np.float64))


PARAMS = ["lengths", "masses", "coms", "inertias"]


@SETTINGS
@given(data=st.data(), field=st.sampled_from(PARAMS), n=st.integers(2, 6))
def test_robot_constructor_rejects_bad_parameters_cleanly(data, field, n):
    params = {
        "lengths": np.full(n, 0.3),
        "masses": np.full(n, 0.5),
        "coms": np.full(n, 0.15),
        "inertias": np.full(n, 0.01),
    }
    params[field] = data.draw(
        st.one_of(
            bad_vectors(n),
            # Non-physical values in the right shape: zero, negative, or a COM off the link
            # (a COM at the joint, 0, is physical: for coms only negative values).
            st.lists(st.floats(-1.0, 0.0, exclude_max=field == "coms"), min_size=n, max_size=n).map(
                np.array
            ),
            st.lists(st.floats(0.31, 10.0), min_size=n, max_size=n).map(np.array)
            if field == "coms"
            else st.just(np.r_[np.ones(n - 1), 0.0]),
        )
    )
    with pytest.raises(ValueError) as excinfo:
        br.Robot(**params)
    err = excinfo.value
    assert isinstance(err, br.ShapeError | br.ParameterError), repr(err)
    # Mismatched lengths may be reported against the field or against `lengths`.
    assert field in str(err) or "lengths" in str(err), str(err)


@SETTINGS
@given(
    radius=st.one_of(st.floats(max_value=0.0), st.sampled_from([np.nan, np.inf])),
    center=bad_vectors(2),
)
def test_scene_constructors_reject_bad_input_cleanly(radius, center):
    with pytest.raises(ValueError, match="center"):
        br.Obstacle(center, 0.1)
    with pytest.raises(ValueError, match="center"):
        br.FreeBody(center)
    with pytest.raises(br.ParameterError, match="radius"):
        br.Obstacle((0.0, 0.0), radius)
    with pytest.raises(br.ParameterError, match="radius"):
        br.FreeBody((0.0, 0.0), radius=radius)


@SETTINGS
@given(data=st.data(), robot=robots())
def test_generalized_force_rejects_malformed_input_cleanly(data, robot):
    n = robot.n
    q = data.draw(finite_vectors(n, 10.0))
    link = data.draw(st.integers(0, n - 1))
    s = data.draw(st.floats(0.0, 1.0)) * robot.lengths[link]
    force = data.draw(finite_vectors(2, 100.0))
    out = robot.generalized_force(q, link, s, force)
    assert out.shape == (n,) and np.all(np.isfinite(out))
    which = data.draw(st.sampled_from(["q", "force", "link"]))
    if which == "q":
        q = data.draw(bad_vectors(n))
    elif which == "force":
        force = data.draw(bad_vectors(2))
    else:
        link = data.draw(st.integers(n, 10 * n))
    with pytest.raises(ValueError) as excinfo:
        robot.generalized_force(q, link, s, force)
    assert_clean_value_error(excinfo, which)


def test_every_error_is_a_brachiation_error_and_a_builtin():
    import brachiation as br

    for cls in (br.ShapeError, br.NonFiniteError, br.ParameterError, br.UnreachableTargetError):
        assert issubclass(cls, ValueError)
    for cls in (br.SolverError, br.PlanningError):
        assert issubclass(cls, RuntimeError) and issubclass(cls, br.BrachiationError)
    for cls in (br.ShapeError, br.NonFiniteError, br.ParameterError, br.UnreachableTargetError):
        assert issubclass(cls, br.BrachiationError)
    with pytest.raises(br.BrachiationError, match="`q`"):
        br.Robot.paper().tip([1.0, 2.0])
