"""One owner per setting: the core's settings types (``MPCSettings``, ``TVLQRSettings``,
``MonitorSettings``) hold the fields, their defaults and their checks; the config's tables and
the command line's flags are generated from their ``FIELDS``, and Python does not check again.

Every test enumerates the fields from ``FIELDS``, so a field added to the core without a value
here fails them."""

import inspect
import pickle

import numpy as np
import pytest

import brachiation as br
from brachiation import _core, cli, config, validate
from brachiation.experiments.tracking import make_mpc

ROBOT = br.Robot.paper()
DISC = [0.55, -0.2, 0.1]

#: A non-default value of every field, as a TOML file spells it (`None`: not representable).
NON_DEFAULT = {
    "mpc": {
        "horizon": 10,
        "dt": 0.002,
        "blocks": [4, 6],
        "Q": [5.0, 5, 5, 5, 2, 2, 2, 2],
        "W": 2e5,
        "R": [[0.02, 0, 0], [0, 0.03, 0], [0, 0, 0.04]],
        "discretization": "euler",
        "prediction": "linear",
        "linearize_about": "reference",
        "tol": 1e-6,
        "max_iter": 30,
        "obstacles": [DISC],
        "clearance_margin": 0.02,
        "slack_weight": 1e6,
        "clearance_steps": [2, 7, 10],
        "activation_distance": 0.1,
        "max_clearance_rows": 4,
    },
    "tvlqr": {
        "Q": 3.0,
        "R": [0.05, 0.06, 0.07],
        "W": 4e4,
        "Qf": [7.0] * 8,
        "terminal_scale": 50.0,
        "discretization": "euler",
    },
    "monitor": {"rate_jump": 0.7, "tip_deviation": 0.05, "settle": 0.02, "min_interval": 0.1},
}

#: A value the core refuses for every field (the message must name the field).
INVALID = {
    "mpc": {
        "horizon": 0,
        "dt": -1e-3,
        "blocks": [5, 5],
        "Q": float("nan"),
        "W": float("inf"),
        "R": [float("nan")] * 3,
        "discretization": "rk4",
        "prediction": "quadratic",
        "linearize_about": "nothing",
        "tol": 2.0,
        "max_iter": 0,
        "obstacles": 3,
        "clearance_margin": -0.01,
        "slack_weight": 0.0,
        "clearance_steps": [0, 5],
        "activation_distance": -1.0,
        "max_clearance_rows": 0,
    },
    "tvlqr": {
        "Q": float("nan"),
        "R": [float("inf")] * 3,
        "W": float("nan"),
        "Qf": float("nan"),
        "terminal_scale": -1.0,
        "discretization": "rk4",
    },
    "monitor": {"rate_jump": 0.0, "tip_deviation": -1.0, "settle": -1.0, "min_interval": -0.1},
}

TABLES = list(config.SETTINGS_TABLES)
ALL_FIELDS = [(t, name) for t, cls in config.SETTINGS_TABLES.items() for name, _ in cls.FIELDS]


def _names(cls):
    return [name for name, _ in cls.FIELDS]


def _toml(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, float) and not np.isfinite(v):
        return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")
    return repr(v)


def _size(table: str, name: str) -> int:
    return {"Q": 8, "Qf": 8, "W": 2, "R": 3}[name]


def _expected(table: str, name: str, v):
    """What the controller reports for a value given as ``v`` (weights as matrices)."""
    if name in ("Q", "W", "R", "Qf"):
        a = np.asarray(v, float)
        k = _size(table, name)
        return a * np.eye(k) if a.ndim == 0 else (np.diag(a) if a.ndim == 1 else a)
    if name == "obstacles":
        return [(tuple(o[:2]), o[2]) for o in v]
    if name in ("blocks", "clearance_steps"):
        return list(v)
    return v


def _reported(value, name):
    if value is None:
        return None
    if name == "obstacles":
        return [(tuple(o.center), o.radius) for o in value]
    if name in ("blocks", "clearance_steps"):
        return list(value)
    return value


def _controller_settings(table: str, sc: config.Scenario):
    """The settings a controller built from the scenario ``sc`` runs with."""
    if table == "mpc":
        return make_mpc(sc).settings
    if table == "tvlqr":
        return _core.TvlqrCore(sc.robot, sc.tvlqr).settings
    return _core.Monitor(sc.robot, sc.monitor).settings


def _assert_same(got, want):
    if isinstance(want, np.ndarray) or isinstance(got, np.ndarray):
        np.testing.assert_allclose(np.asarray(got), want, rtol=0, atol=0)
    else:
        assert got == pytest.approx(want) if isinstance(want, float) else got == want


def _consistent(table: str, name: str) -> dict:
    """The field's non-default value, with what it needs to be valid (blocks and clearance
    steps for a shorter horizon need it; clearance steps only count with obstacles)."""
    given = {name: NON_DEFAULT[table][name]}
    if table == "mpc" and name in ("blocks", "clearance_steps"):
        given["horizon"] = NON_DEFAULT["mpc"]["horizon"]
    if table == "mpc" and name == "clearance_steps":
        given["obstacles"] = [DISC]
    return given


# ------------------------------------------------------------------ one list of fields
@pytest.mark.parametrize("table", TABLES)
def test_the_test_values_cover_every_field(table):
    cls = config.SETTINGS_TABLES[table]
    assert set(NON_DEFAULT[table]) == set(_names(cls)) == set(INVALID[table])


@pytest.mark.parametrize("table", TABLES)
def test_fields_are_the_constructor_and_the_getters(table):
    cls = config.SETTINGS_TABLES[table]
    params = list(inspect.signature(cls).parameters)
    assert params == _names(cls)
    s = cls()
    for name in _names(cls):
        assert getattr(cls, name).__doc__, f"{cls.__name__}.{name} has no docstring"
        assert name in s.to_dict()
    assert cls(**s.to_dict()) == s
    given = cls(**{n: config.settings_value(k, NON_DEFAULT[table][n]) for n, k in cls.FIELDS})
    assert pickle.loads(pickle.dumps(given)) == given != s
    first = _names(cls)[0]
    with pytest.raises(AttributeError, match=f"attribute '{first}' .* is not writable"):
        setattr(s, first, 1)  # frozen


def test_the_python_controllers_take_exactly_the_core_fields():
    mpc = list(inspect.signature(br.MPC).parameters)
    assert mpc[0] == "robot" and mpc[-1] == "settings"
    assert mpc[1:-1] == [
        *["horizon", "dt", "Q", "W", "R"],
        *[n for n in _names(_core.MPCSettings) if n not in ("horizon", "dt", "Q", "W", "R")],
    ]
    tvlqr = set(inspect.signature(br.TVLQR).parameters) - {"robot", "plan", "dt", "settings"}
    assert tvlqr == set(_names(_core.TVLQRSettings))


# ------------------------------------------------------- TOML → settings → controller
@pytest.mark.parametrize(("table", "name"), ALL_FIELDS)
def test_every_field_round_trips_from_the_config_file_to_the_controller(tmp_path, table, name):
    given = _consistent(table, name)
    path = tmp_path / "c.toml"
    path.write_text(f"[{table}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in given.items()))
    sc = config.load(path)
    settings = getattr(sc, table)
    assert isinstance(settings, config.SETTINGS_TABLES[table])
    for other, default in config.SETTINGS_TABLES[table]().to_dict().items():
        if other not in given:
            _assert_same(_reported(getattr(settings, other), other), _reported(default, other))
    got = _reported(getattr(_controller_settings(table, sc), name), name)
    _assert_same(got, _expected(table, name, given[name]))


# ---------------------------------------------------- refused once, by the core
@pytest.mark.parametrize(("table", "name"), ALL_FIELDS)
def test_an_invalid_value_is_refused_by_the_core_naming_the_field(tmp_path, table, name):
    cls = config.SETTINGS_TABLES[table]
    value = config.settings_value(dict(cls.FIELDS)[name], INVALID[table][name])
    with pytest.raises(br.BrachiationError) as e:
        cls(**{name: value})
    assert isinstance(e.value, ValueError)
    message = str(e.value)
    assert f"`{name}`" in message, message
    # the config file reports the core's message, naming the table
    path = tmp_path / "c.toml"
    path.write_text(f"[{table}]\n{name} = {_toml(INVALID[table][name])}\n")
    with pytest.raises(br.ConfigError) as c:
        config.load(path)
    assert c.value.problem == f"[{table}]: {message}"


@pytest.mark.parametrize("name", _names(_core.MPCSettings))
def test_python_does_not_check_the_mpc_options_again(monkeypatch, name):
    """Only the core checks: with every Python check disabled the core still refuses, and its
    message is the one the user gets."""

    def forbidden(*_a, **_k):
        raise AssertionError("a Python check ran")

    for f in ("count", "positive", "nonnegative", "weight", "obstacles"):
        monkeypatch.setattr(validate, f, forbidden)
    value = config.settings_value(dict(_core.MPCSettings.FIELDS)[name], INVALID["mpc"][name])
    with pytest.raises(br.BrachiationError) as e:
        br.MPC(ROBOT, **{name: value})
    with pytest.raises(br.BrachiationError) as core:
        _core.MPCSettings(**{name: value})
    assert str(e.value) == str(core.value) and type(e.value) is type(core.value)


def test_a_weight_of_the_wrong_size_is_refused_when_the_controller_is_built():
    s = _core.MPCSettings(W=[1.0, 2.0, 3.0])  # no robot yet: the size is unknown
    with pytest.raises(br.ShapeError, match="`W` has the wrong shape"):
        br.MPC(ROBOT, settings=s)
    with pytest.raises(br.ParameterError, match=r"must be a brachiation\.MPCSettings"):
        br.MPC(ROBOT, settings={"horizon": 5})


def test_wrong_types_are_typed_errors_naming_the_field():
    with pytest.raises(br.ParameterError, match="`horizon` must be a non-negative integer"):
        br.MPC(ROBOT, horizon=2.5)
    with pytest.raises(br.ParameterError, match="`dt` must be a number"):
        _core.MPCSettings(dt="fast")
    with pytest.raises(br.ParameterError, match="`blocks` must be a sequence of integers"):
        _core.MPCSettings(blocks=3)
    with pytest.raises(br.ShapeError, match="`Q`"):
        _core.MPCSettings(Q="big")
    with pytest.raises(br.ParameterError, match="`settle` must be a number"):
        _core.MonitorSettings(settle=True)


# ------------------------------------------------------------------ flags
def _flag_values(kind: str, v) -> list[str]:
    if kind == "obstacles":
        return [str(x) for x in v[0]]
    if kind == "weight":
        a = np.asarray(v, float)
        return [str(x) for x in (np.diag(a) if a.ndim == 2 else np.atleast_1d(a))]
    if kind == "ints":
        return [str(x) for x in v]
    return [str(v)]


@pytest.mark.parametrize(("table", "name"), ALL_FIELDS)
def test_every_field_has_a_flag_that_reaches_the_settings(table, name):
    kind = dict(config.SETTINGS_TABLES[table].FIELDS)[name]
    given = _consistent(table, name)
    argv = ["plan"]
    for k, v in given.items():
        k_kind = dict(config.SETTINGS_TABLES[table].FIELDS)[k]
        argv += [cli.settings_flag(table, k), *_flag_values(k_kind, v)]
    a = cli.build_parser().parse_args(argv)
    sc = cli.scenario_from_args(a)
    got = _reported(getattr(_controller_settings(table, sc), name), name)
    want = given[name]
    if kind == "weight" and np.ndim(want) == 2:
        want = np.diag(np.diag(want))  # a flag gives the diagonal
    _assert_same(got, _expected(table, name, want))


def test_a_flag_overrides_the_config_file_and_keeps_its_other_keys(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[mpc]\nhorizon = 10\nslack_weight = 1e5\n")
    a = cli.build_parser().parse_args(["plan", "--config", str(path), "--mpc-horizon", "12"])
    sc = cli.scenario_from_args(a)
    assert sc.mpc.horizon == 12 and sc.mpc.slack_weight == 1e5
    assert cli.build_parser().parse_args(["plan", "--horizon", "7"]).mpc__horizon == 7


def test_a_bad_flag_value_is_one_line_naming_the_field(capsys):
    assert cli.run(["plan", "--mpc-tol", "3"]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--mpc-* flags: invalid parameter `tol`" in err
