"""Scenarios and robots from TOML files or flags, with the paper's values as defaults.

A config file has up to three tables (every key optional)::

    [robot]          # either r2 = 0.5 (the paper's arm-length family) or explicit arrays
    lengths = [0.355, 0.355, 0.355, 0.355]     # m
    masses = [0.35, 0.56, 0.56, 0.35]          # kg
    coms = [0.2059, 0.1832, 0.1718, 0.1491]    # m from the proximal joint
    inertias = [0.015, 0.024, 0.024, 0.015]    # kg·m² about the COM
    link_radius = 0.02                         # m
    torque_limit = 5.0                         # N·m

    [scenario]
    q0 = [-2.35, 0.0, -1.55, 0.0]   # rad (q1 absolute from +x, the rest relative)
    qd0 = [0, 0, 0, 0]              # rad/s
    target = [0.8, 0.0]             # m, tip target (the next bar)
    T = 0                           # s; 0 or absent: T = 2·T_freefall
    dt = 0.01                       # s, planner knot spacing
    method = "paper"                # "paper" | "trapezoidal"
    margin = 0.01                   # m, obstacle clearance margin
    obstacles = [[0.55, -0.2, 0.1]] # [x, y, radius] in m

    [mpc]
    horizon = 20                    # prediction steps
    dt = 0.001                      # s, prediction step
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from brachiation._core import Obstacle, Robot
from brachiation.errors import ConfigError
from brachiation.planning.limits import DEFAULT_KNOT_DT, DEFAULT_MARGIN

PAPER_Q0 = (-2.35, 0.0, -1.55, 0.0)
PAPER_TARGET = (0.8, 0.0)
AVOID_TARGET = (0.5, 0.0)
AVOID_OBSTACLE = ((0.55, -0.2), 0.1)
SWEEP_Q0 = (-2.35213, 0.0, -1.57893, 0.0)
SWEEP_TARGET = (1.0, 0.0)

_ROBOT_KEYS = {"r2", "lengths", "masses", "coms", "inertias", "link_radius", "torque_limit"}
_SCENARIO_KEYS = {"q0", "qd0", "target", "T", "dt", "method", "margin", "obstacles"}
_MPC_KEYS = {"horizon", "dt"}


@dataclass(frozen=True)
class Scenario:
    """One swing: start state, target bar, swing time and surroundings (SI units)."""

    robot: Robot = field(default_factory=Robot.paper)
    q0: tuple[float, ...] = PAPER_Q0
    qd0: tuple[float, ...] | None = None
    target: tuple[float, float] = PAPER_TARGET
    T: float | None = None
    dt: float = DEFAULT_KNOT_DT
    method: str = "paper"
    margin: float = DEFAULT_MARGIN
    obstacles: tuple[Obstacle, ...] = ()
    mpc_horizon: int | None = None
    mpc_dt: float | None = None

    def with_(self, **kw) -> Scenario:
        return replace(self, **{k: v for k, v in kw.items() if v is not None})


def robot_from_table(t: dict) -> Robot:
    """A Robot from a ``[robot]`` table (see the module docstring)."""
    unknown = set(t) - _ROBOT_KEYS
    if unknown:
        raise ConfigError(
            f"[robot]: unknown key(s) {sorted(unknown)}; allowed {sorted(_ROBOT_KEYS)}"
        )
    if "r2" in t:
        extra = set(t) - {"r2"}
        if extra:
            raise ConfigError(f"[robot]: r2 cannot be combined with {sorted(extra)}")
        return Robot.paper_with_ratio(float(t["r2"]))
    # The paper's robot with the table's keys on top, through the one robot serialisation
    # (joint limits stay the constructor's defaults, sized for the table's links).
    base = {k: v for k, v in Robot.paper().to_dict().items() if k in _ROBOT_KEYS}
    return Robot.from_dict({**base, **t})


def _floats(name: str, v, length: int | None = None) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a list of numbers, got {v!r}") from None
    if length is not None and len(out) != length:
        raise ConfigError(f"{name} must have {length} entries, got {len(out)}")
    if not all(np.isfinite(out)):
        raise ConfigError(f"{name} must be finite, got {out}")
    return out


def load(path: str | Path | None) -> Scenario:
    """Reads a TOML scenario; ``None`` gives the paper's tracking scenario."""
    if path is None:
        return Scenario()
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError("config file not found", path=path) from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"malformed config ({e})", path=path) from None
    unknown = set(data) - {"robot", "scenario", "mpc"}
    if unknown:
        raise ConfigError(
            f"unknown table(s) {sorted(unknown)} in {path}; allowed robot, scenario, mpc"
        )
    robot = robot_from_table(data.get("robot", {}))
    s = data.get("scenario", {})
    bad = set(s) - _SCENARIO_KEYS
    if bad:
        raise ConfigError(
            f"[scenario]: unknown key(s) {sorted(bad)}; allowed {sorted(_SCENARIO_KEYS)}"
        )
    m = data.get("mpc", {})
    bad = set(m) - _MPC_KEYS
    if bad:
        raise ConfigError(f"[mpc]: unknown key(s) {sorted(bad)}; allowed {sorted(_MPC_KEYS)}")
    n = robot.n
    q0 = _floats("scenario.q0", s["q0"], n) if "q0" in s else None
    if q0 is None:
        if n != 4:
            raise ConfigError(f"scenario.q0 is required for a {n}-link robot")
        q0 = PAPER_Q0
    obstacles = []
    for i, o in enumerate(s.get("obstacles", [])):
        x, y, r = _floats(f"scenario.obstacles[{i}]", o, 3)
        obstacles.append(Obstacle(center=(x, y), radius=r))
    T = s.get("T")
    return Scenario(
        robot=robot,
        q0=q0,
        qd0=_floats("scenario.qd0", s["qd0"], n) if "qd0" in s else None,
        target=_floats("scenario.target", s.get("target", PAPER_TARGET), 2),
        T=float(T) if T else None,
        dt=float(s.get("dt", DEFAULT_KNOT_DT)),
        method=str(s.get("method", "paper")),
        margin=float(s.get("margin", DEFAULT_MARGIN)),
        obstacles=tuple(obstacles),
        mpc_horizon=int(m["horizon"]) if "horizon" in m else None,
        mpc_dt=float(m["dt"]) if "dt" in m else None,
    )
