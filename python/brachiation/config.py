"""Scenarios and robots from TOML files or flags, with the paper's values as defaults.

A config file has up to six tables (every key optional)::

    [robot]          # r2 = 0.5 (the paper's arm-length family), a model file, or arrays
    file = "my_robot.urdf"                     # URDF (.urdf) or MJCF (.xml, .mjcf), relative
    tip = "hook"                               # to this file; tip: the gripper's link/site
    lengths = [0.355, 0.355, 0.355, 0.355]     # m (rods; not with file)
    masses = [0.35, 0.56, 0.56, 0.35]          # kg
    coms = [0.2059, 0.1832, 0.1718, 0.1491]    # m from the proximal joint, or [[x, y], …]
    inertias = [0.015, 0.024, 0.024, 0.015]    # kg·m² about the COM
    placements = [[0, 0, 0], [0.3, 0, 0.1]]    # joint (x m, y m, α rad) in the parent frame
    tip_offset = [0.3, 0.0]                    # m, the gripper in the last link's frame
    link_radius = 0.02                         # m
    torque_limit = 5.0                         # N·m, one value or one per motor
    actuated = [false, true, true, true]       # which joints have a motor
    armature = [0, 0.001, 0.001, 0.001]        # kg·m² rotor inertia per joint
    damping = [0, 0.04, 0.04, 0.04]            # N·m·s/rad (−b·q̇), per joint
    friction = [0, 0, 0, 0]                    # N·m (−c·tanh(q̇/ε)), per joint
    q_min = [-4.71, -2.8, -2.8, -2.8]          # rad
    q_max = [1.57, 2.8, 2.8, 2.8]              # rad
    qd_max = [15, 15, 15, 15]                  # rad/s
    g = 9.81                                   # m/s² along −y of the plane

    Joint keys (link_radius … g) may also override a file's values. Without ``file`` or
    ``placements`` the table's keys go on top of the paper's robot.

    [scenario]
    q0 = [-2.35, 0.0, -1.55, 0.0]   # rad (q1 absolute from +x, the rest relative)
    qd0 = [0, 0, 0, 0]              # rad/s
    target = [0.8, 0.0]             # m, tip target (the next bar)
    T = 0                           # s; 0 or absent: T = 2·T_freefall
    dt = 0.01                       # s, planner knot spacing
    method = "paper"                # "paper" | "trapezoidal" (default: the paper's for the
                                    # paper's robot family, "trapezoidal" for a model file or
                                    # a general chain, see planning.DEFAULT_METHOD)
    margin = 0.01                   # m, obstacle clearance margin
    obstacles = [[0.55, -0.2, 0.1]] # [x, y, radius] in m

    [mpc]                           # any field of brachiation.MPCSettings (MPCSettings.FIELDS)
    horizon = 20                    # prediction steps
    dt = 0.001                      # s, prediction step
    W = 1e5                         # a weight: a number (times I), a list (the diagonal) or rows
    obstacles = [[0.55, -0.2, 0.1]] # [x, y, radius] in m: discs the QP keeps clear

    [tvlqr]                         # any field of brachiation.TVLQRSettings
    terminal_scale = 100

    [monitor]                       # any field of brachiation.MonitorSettings (re-planning)
    rate_jump = 0.5                 # rad/s

The ``[mpc]``, ``[tvlqr]`` and ``[monitor]`` tables take exactly the fields of the core's
settings classes (their ``FIELDS``); the core checks the values, and an unknown key is refused
with the list of valid ones.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from brachiation._core import MonitorSettings, MPCSettings, Obstacle, Robot, TVLQRSettings
from brachiation.errors import BrachiationError, ConfigError
from brachiation.planning.limits import DEFAULT_KNOT_DT, DEFAULT_MARGIN
from brachiation.planning.trajectory import DEFAULT_METHOD, METHODS
from brachiation.schema import clip, short

PAPER_Q0 = (-2.35, 0.0, -1.55, 0.0)
PAPER_TARGET = (0.8, 0.0)
AVOID_TARGET = (0.5, 0.0)
AVOID_OBSTACLE = ((0.55, -0.2), 0.1)
SWEEP_Q0 = (-2.35213, 0.0, -1.57893, 0.0)
SWEEP_TARGET = (1.0, 0.0)
LOW_TIP_WEIGHT = 1e5
"""1/m²: a tenth of the MPC's default tip weight ``W``. The joints stay nearer the plan under
pushes and model error (obstacle pushes, Monte-Carlo), but the tip reaches the bar less gently
after a disc hit (hit map): the experiments run it as a row of its own (docs' tracking guide,
"Near obstacles")."""
LOW_TIP_WEIGHT_ROW = f"MPC, W = {LOW_TIP_WEIGHT:.0e} + re-planning".replace("e+0", "e")
"""The name of that row in the hit map and the Monte-Carlo."""

MAX_BYTES = 1 << 20
"""Largest config file read, bytes (1 MiB); a larger one is refused before it is parsed
(parsing a 20 MB string took 6 s)."""

_ROD_KEYS = {"lengths", "masses", "coms", "inertias"}
_GENERAL_KEYS = {"placements", "tip_offset"}
JOINT_KEYS = (
    "link_radius", "torque_limit", "q_min", "q_max", "qd_max", "damping", "friction",
    "armature", "actuated", "g",
)  # fmt: skip
_ROBOT_KEYS = {"r2", "file", "tip", *_ROD_KEYS, *_GENERAL_KEYS, *JOINT_KEYS}
_SCENARIO_KEYS = {"q0", "qd0", "target", "T", "dt", "method", "margin", "obstacles"}
#: The settings tables: their name in the file (and the flags' prefix) → the core's class.
SETTINGS_TABLES = {"mpc": MPCSettings, "tvlqr": TVLQRSettings, "monitor": MonitorSettings}


@dataclass(frozen=True)
class Scenario:
    """One swing: start state, target bar, swing time and surroundings (SI units)."""

    robot: Robot = field(default_factory=Robot.paper)
    q0: tuple[float, ...] = PAPER_Q0
    qd0: tuple[float, ...] | None = None
    target: tuple[float, float] = PAPER_TARGET
    T: float | None = None
    dt: float = DEFAULT_KNOT_DT
    method: str = "paper"  # the paper's scenario reproduces the paper's transcription
    margin: float = DEFAULT_MARGIN
    obstacles: tuple[Obstacle, ...] = ()
    mpc: MPCSettings = field(default_factory=MPCSettings)
    tvlqr: TVLQRSettings = field(default_factory=TVLQRSettings)
    monitor: MonitorSettings = field(default_factory=MonitorSettings)

    def with_(self, **kw) -> Scenario:
        return replace(self, **{k: v for k, v in kw.items() if v is not None})


def own_robot_method(table, method: str) -> str:
    """The transcription of a scenario whose robot is ``table`` (``[robot]``'s keys, or the
    flags'), when none is given: a model file or a general chain gets the library's default
    (:data:`~brachiation.planning.DEFAULT_METHOD`), the paper's rods keep ``method``."""
    own = isinstance(table, dict) and bool({"file", "placements"} & set(table))
    return DEFAULT_METHOD if own and method == Scenario.method else method


def robot_file(path: str | Path, tip: str | None = None, link_radius=None) -> Robot:
    """The robot of a model file: URDF (``.urdf``) or MJCF (``.xml``, ``.mjcf``), by its
    suffix; ``tip`` names the gripper's link, body, frame or site (:meth:`Robot.from_urdf`)."""
    p = Path(path)
    kw = {} if tip is None else {"tip": tip}
    if link_radius is not None:
        kw["link_radius"] = link_radius
    loaders = {".urdf": Robot.from_urdf, ".xml": Robot.from_mjcf, ".mjcf": Robot.from_mjcf}
    loader = loaders.get(p.suffix.lower())
    if loader is None:
        raise ConfigError(
            f"robot file {short(str(p))}: unknown format {short(p.suffix)}; use .urdf (URDF) "
            "or .xml / .mjcf (MJCF)"
        )
    if not p.is_file():
        raise ConfigError(f"robot file not found: {short(str(p))}")
    return loader(str(p), **kw)


def robot_from_table(t: dict, base_dir: Path | None = None) -> Robot:
    """A Robot from a ``[robot]`` table (see the module docstring); a relative ``file`` is
    found from ``base_dir`` (the config file's folder; default the working directory)."""
    if not isinstance(t, dict):
        raise ConfigError(f"`robot` must be a table ([robot]), got {short(t)}")
    unknown = set(t) - _ROBOT_KEYS
    if unknown:
        raise ConfigError(
            f"[robot]: unknown key(s) {short(sorted(unknown))}; allowed {sorted(_ROBOT_KEYS)}"
        )
    if "r2" in t:
        extra = set(t) - {"r2"}
        if extra:
            raise ConfigError(f"[robot]: r2 cannot be combined with {short(sorted(extra))}")
        return Robot.paper_with_ratio(_number("robot.r2", t["r2"]))
    for k in ("lengths", "masses", "inertias", "q_min", "q_max", "qd_max", "damping"):
        if k in t:
            _floats(f"robot.{k}", t[k])
    for k in ("friction", "armature", "tip_offset"):
        if k in t:
            _floats(f"robot.{k}", t[k])
    for k in ("link_radius", "g"):
        if k in t:
            _number(f"robot.{k}", t[k])
    if "torque_limit" in t and not isinstance(t["torque_limit"], list):
        _number("robot.torque_limit", t["torque_limit"])
    if "actuated" in t and not (
        isinstance(t["actuated"], list) and all(isinstance(a, bool) for a in t["actuated"])
    ):
        raise ConfigError(f"robot.actuated must be a list of booleans, got {short(t['actuated'])}")
    for k in ("file", "tip"):
        if k in t and not isinstance(t[k], str):
            raise ConfigError(f"robot.{k} must be a string, got {short(t[k])}")
    keys = {k: v for k, v in t.items() if k not in ("file", "tip")}
    if "file" in t:
        clash = set(t) & (_ROD_KEYS | _GENERAL_KEYS)
        if clash:
            raise ConfigError(
                f"[robot]: {sorted(clash)} come from the model file; only the joint keys "
                f"{', '.join(JOINT_KEYS)} may override it"
            )
        path = Path(t["file"])
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        robot = robot_file(path, t.get("tip"), t.get("link_radius"))
        return Robot.from_dict({**robot.to_dict(), **keys}) if keys else robot
    if "tip" in t:
        raise ConfigError("[robot]: `tip` names the gripper in a model file: give `file` too")
    if set(t) & _GENERAL_KEYS:
        return Robot.from_dict(keys)  # a general chain: every geometry key from the table
    # The paper's robot with the table's keys on top, through the one robot serialisation
    # (joint limits stay the constructor's defaults, sized for the table's links).
    return Robot.from_dict({**rod_table(Robot.paper()), **keys})


def robot_from_table_over(robot: Robot, t: dict) -> Robot:
    """``robot`` with the joint keys of a ``[robot]``-like table ``t`` on top (``damping``,
    ``torque_limit``, …): the keys a flag may change on any robot, a file's included."""
    bad = set(t) - set(JOINT_KEYS)
    if bad:
        raise ConfigError(f"only the joint keys {', '.join(JOINT_KEYS)} override a robot")
    return Robot.from_dict({**robot.to_dict(), **t})


def rod_table(robot: Robot) -> dict:
    """The ``[robot]`` keys (but ``r2``) of a rod chain: ``lengths``, COM distances ``coms``
    along the links (m), ``masses``, ``inertias``, ``link_radius`` and one ``torque_limit``
    (N·m). Raises :class:`ConfigError` for a robot these keys cannot describe (a general
    chain, or torque limits that differ between joints)."""
    limits = np.asarray(robot.torque_limit, dtype=float)
    if not robot.is_rod_chain or not np.all(limits == limits[0]):
        raise ConfigError(
            "the [robot] keys describe a rod chain with one torque limit; this robot is a "
            "general chain or has a torque limit per joint"
        )
    return {
        "lengths": [float(v) for v in robot.lengths],
        "masses": [float(v) for v in robot.masses],
        "coms": [float(v) for v in np.asarray(robot.coms)[:, 0]],
        "inertias": [float(v) for v in robot.inertias],
        "link_radius": float(robot.link_radius),
        "torque_limit": float(limits[0]),
    }


def _floats(name: str, v, length: int | None = None) -> tuple[float, ...]:
    """``v`` as a tuple of finite floats (ints and floats only: a string, a bool or a complex
    number is refused naming the key ``name``)."""
    if not isinstance(v, list | tuple) or not all(_is_real(x) for x in v):
        raise ConfigError(f"{name} must be a list of numbers, got {short(v)}") from None
    out = tuple(float(x) for x in v)
    if length is not None and len(out) != length:
        raise ConfigError(f"{name} must have {length} entries, got {len(out)}")
    if not all(np.isfinite(out)):
        raise ConfigError(f"{name} must be finite, got {short(out)}")
    return out


def _is_real(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _number(name: str, v, *, minimum: float | None = None, positive: bool = False) -> float:
    """``v`` as a finite float (ints and floats only), ``> 0`` with ``positive``, ``≥ minimum``
    when given; errors name the key ``name``."""
    if not _is_real(v) or not math.isfinite(float(v)):
        raise ConfigError(f"{name} must be a finite number, got {short(v)}")
    v = float(v)
    if positive and v <= 0.0:
        raise ConfigError(f"{name} must be > 0, got {short(v)}")
    if minimum is not None and v < minimum:
        raise ConfigError(f"{name} must be ≥ {minimum}, got {short(v)}")
    return v


def settings_value(kind: str, value):
    """A value of a settings field of ``kind`` (see ``MPCSettings.FIELDS``) as a file or a flag
    spells it, turned into what the core's constructor takes: ``obstacles`` from
    ``[[x, y, radius], …]`` (m); every other kind as it is (the core converts and checks)."""
    if kind != "obstacles" or not isinstance(value, list | tuple):
        return value
    out = []
    for o in value:
        if isinstance(o, Obstacle):
            out.append(o)
            continue
        x, y, r = _floats("obstacles[]", o, 3)
        out.append(Obstacle(center=(x, y), radius=r))
    return out


def settings_from(name: str, values: dict, base=None, where: str | None = None):
    """The settings of table ``name`` (``"mpc"``, ``"tvlqr"``, ``"monitor"``): ``base`` (default:
    the core's defaults) with ``values`` on top. Raises :class:`ConfigError` naming an unknown
    key (and listing the valid ones) or, with the core's message, a value the core refuses;
    ``where`` names the source in the message (default ``[name]``)."""
    where = f"[{name}]" if where is None else where
    cls = SETTINGS_TABLES[name]
    kinds = dict(cls.FIELDS)
    unknown = sorted(set(values) - set(kinds))
    if unknown:
        valid = ", ".join(kinds)
        raise ConfigError(f"{where}: unknown key(s) {short(unknown)}; valid keys: {valid}")
    try:
        given = {k: settings_value(kinds[k], v) for k, v in values.items()}
        return cls(**{**(cls() if base is None else base).to_dict(), **given})
    except BrachiationError as e:
        msg = str(e)
        for v in values.values():  # the core echoes a refused value whole: shorten it
            if isinstance(v, str | list) and len(repr(v)) > 80:
                msg = msg.replace(repr(v), short(v))
        raise ConfigError(f"{where}: {clip(msg, 300)}") from None


def _table(data: dict, name: str, path) -> dict:
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise ConfigError(f"`{name}` must be a table ([{name}]), got {short(t)}", path=path)
    return t


def load(path: str | Path | None, base: Scenario | None = None) -> Scenario:
    """Reads a TOML scenario on top of ``base`` (default: the paper's tracking scenario; keys
    absent from the file keep ``base``'s values); ``path=None`` gives ``base``. Raises
    :class:`~brachiation.errors.ConfigError` naming the file and the key for a missing, empty,
    unreadable or malformed file and for every value of the wrong type or range."""
    base = Scenario() if base is None else base
    if path is None:
        return base
    try:
        with Path(path).open("rb") as f:  # at most the limit: /dev/zero never ends
            raw = f.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError("config file not found", path=path) from None
    except OSError as e:
        raise ConfigError(f"cannot read the config file ({e.strerror})", path=path) from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(
            f"more than config.MAX_BYTES = {MAX_BYTES:,} bytes: not a configuration (the "
            "largest one the package writes is under 2 kB)",
            path=path,
        )
    if not raw.strip():
        raise ConfigError(
            "empty config file (expected [robot], [scenario], [mpc], [tvlqr] or [monitor])",
            path=path,
        )
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"not a UTF-8 text file ({e.reason} at byte {e.start})", path=path
        ) from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"malformed config ({clip(str(e), 300)})", path=path) from None
    except RecursionError:  # tomllib recurses once per nesting level
        raise ConfigError("malformed config (nested too deep)", path=path) from None
    try:
        return _scenario(data, base, Path(path).parent)
    except ConfigError as e:
        if e.path is not None:
            raise
        raise ConfigError(e.problem, path=path) from None
    except ValueError as e:  # the core's checks of a robot table (ParameterError, ShapeError)
        raise ConfigError(f"[robot]: {clip(str(e), 300)}", path=path) from None
    except (RecursionError, OverflowError, MemoryError) as e:  # a hostile value in a table
        raise ConfigError(f"malformed config ({type(e).__name__})", path=path) from None


def _scenario(data: dict, base: Scenario, base_dir: Path | None = None) -> Scenario:
    tables = ["robot", "scenario", *SETTINGS_TABLES]
    unknown = set(data) - set(tables)
    if unknown:
        raise ConfigError(f"unknown table(s) {short(sorted(unknown))}; allowed {', '.join(tables)}")
    robot = (
        robot_from_table(_table(data, "robot", None), base_dir) if "robot" in data else base.robot
    )
    s = _table(data, "scenario", None)
    bad = set(s) - _SCENARIO_KEYS
    if bad:
        raise ConfigError(
            f"[scenario]: unknown key(s) {short(sorted(bad))}; allowed {sorted(_SCENARIO_KEYS)}"
        )
    settings = {
        name: settings_from(name, _table(data, name, None), getattr(base, name))
        for name in SETTINGS_TABLES
        if name in data
    }
    n = robot.n
    q0 = _floats("scenario.q0", s["q0"], n) if "q0" in s else base.q0
    if len(q0) != n:
        raise ConfigError(f"scenario.q0 is required for a {n}-link robot")
    obstacles = base.obstacles
    if "obstacles" in s:
        if not isinstance(s["obstacles"], list):
            raise ConfigError(
                f"scenario.obstacles must be a list of [x, y, radius], got {short(s['obstacles'])}"
            )
        obstacles = []
        for i, o in enumerate(s["obstacles"]):
            x, y, r = _floats(f"scenario.obstacles[{i}]", o, 3)
            obstacles.append(
                Obstacle(
                    center=(x, y),
                    radius=_number(f"scenario.obstacles[{i}] radius", r, positive=True),
                )
            )
    T = _number("scenario.T", s["T"], minimum=0.0) if "T" in s else base.T
    method = s.get("method", own_robot_method(data.get("robot"), base.method))
    if method not in METHODS:
        raise ConfigError(f"scenario.method must be one of {METHODS}, got {short(method)}")
    return replace(
        base,
        robot=robot,
        q0=q0,
        qd0=_floats("scenario.qd0", s["qd0"], n) if "qd0" in s else base.qd0,
        target=_floats("scenario.target", s["target"], 2) if "target" in s else base.target,
        T=T if T else None,
        dt=_number("scenario.dt", s["dt"], positive=True) if "dt" in s else base.dt,
        method=method,
        margin=_number("scenario.margin", s["margin"], minimum=0.0)
        if "margin" in s
        else base.margin,
        obstacles=tuple(obstacles),
        **settings,
    )
