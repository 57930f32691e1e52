"""The command line's boundary rules, apart from its parser and commands (:mod:`brachiation.cli`):
how a settings flag is spelled, which flags a command refuses (and why), the warnings held back
until a command ends, and what an interrupted command leaves behind."""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from brachiation.config import (
    JOINT_KEYS,
    SETTINGS_TABLES,
    Scenario,
    robot_from_table,
    robot_from_table_over,
    rod_table,
)
from brachiation.control import MPC
from brachiation.errors import ConfigError


def settings_flag(table: str, name: str) -> str:
    """The flag of field ``name`` of settings table ``table``: ``--mpc-clearance-margin``."""
    return f"--{table}-{name.replace('_', '-')}"


class HeldWarnings:
    """Holds back, while a command runs, the warnings that would come before its one-line
    error: Python warnings (numpy's ``RuntimeWarning``) and CasADi's ``WARNING`` lines (CasADi
    writes them to ``sys.stderr``). :meth:`release` replays them when the command ends with
    status 0; after an error or a miss they are dropped, so the error is the only line. Other
    writes to ``sys.stderr`` (progress bars) pass through at once, and so does everything a
    forked worker process writes."""

    def __init__(self):
        self.lines: list[str] = []
        self._pid = os.getpid()
        self._partial = ""

    def __enter__(self) -> HeldWarnings:
        self._stderr = sys.stderr
        self._catch = warnings.catch_warnings(record=True)
        self.records = self._catch.__enter__()
        sys.stderr = self
        return self

    def __exit__(self, *exc) -> None:
        sys.stderr = self._stderr
        self._catch.__exit__(*exc)

    def write(self, text: str) -> int:
        if os.getpid() != self._pid:
            return self._stderr.write(text)
        text = self._partial + text
        lines = text.splitlines(keepends=True)
        self._partial = lines.pop() if lines and not lines[-1].endswith("\n") else ""
        if self._partial and not self._partial.startswith("CasADi"):
            lines.append(self._partial)  # a progress bar redraws without a newline
            self._partial = ""
        for line in lines:
            if line.startswith("CasADi - ") and "WARNING" in line:
                self.lines.append(line)
            else:
                self._stderr.write(line)
        return len(text)

    def flush(self) -> None:
        self._stderr.flush()

    def __getattr__(self, name):  # isatty, fileno, encoding: the real stream's
        return getattr(self._stderr, name)

    def release(self, code: int) -> int:
        """Replays the held warnings on the real stderr when ``code`` is 0; returns ``code``."""
        if code == 0:
            for line in self.lines:
                self._stderr.write(line)
            for w in self.records:
                self._stderr.write(
                    warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line)
                )
        return code


def interrupted(a: argparse.Namespace) -> str:
    """What an interrupted command leaves behind (every file is written atomically, so a file
    is either complete or absent)."""
    out = getattr(a, "out", None)
    if a.command == "sweep":
        return f"the finished sweep cells are kept in {out}/cells: run the same command to resume"
    if a.command in ("animate", "player", "export"):
        return "no file was written"
    return f"{a.command}: the files already in {out} are complete; the rest were not written"


def refuse(a: argparse.Namespace, why: dict[str, str]) -> None:
    """Refuses, naming it and why, the first flag of ``why`` (its ``dest`` → the reason) that
    was given: a flag the command would not use must not be accepted silently."""
    for dest, reason in why.items():
        if getattr(a, dest, None) is not None:
            table, _, name = dest.partition("__")
            flag = settings_flag(table, name) if name else f"--{dest.replace('_', '-')}"
            raise ConfigError(f"{a.command}: {flag} is not taken: {reason}")


def ladder_options(a: argparse.Namespace, sc: Scenario) -> dict:
    """The :func:`~brachiation.traverse` options of the ``ladder`` flags. ``--dt``,
    ``--method``, ``--obstacle`` (world frame) and every ``--mpc-*`` flag act; the flags a
    ladder cannot take are refused, each with the reason."""
    why = {
        "target": "the targets of a ladder are its bars (--bars)",
        "T": "each swing's time is 2·T_freefall from the state its catch left (one T would "
        "not fit swings that start from different states)",
        "mpc__obstacles": "each swing runs in its own grip's frame; give world-frame discs "
        "with --obstacle (the planner and the simulation take them)",
    }
    for table in ("tvlqr", "monitor"):
        for name, _ in SETTINGS_TABLES[table].FIELDS:
            why[f"{table}__{name}"] = (
                "a ladder tracks every swing with the MPC, without re-planning"
            )
    refuse(a, why)
    mpc = sc.mpc
    return {
        "qd0": None if sc.qd0 is None else list(sc.qd0),
        "dt_plan": sc.dt,
        "method": sc.method,
        "obstacles": sc.obstacles,
        "margin": sc.margin,
        "controller_factory": lambda robot: MPC(robot, settings=mpc),
    }


def robot_flags(g) -> None:
    """The flags of a robot's file and of every parameter of the general chain (argument
    group ``g``); the rod arrays stay with the scenario flags."""
    g.add_argument(
        "--robot", metavar="FILE", help="the robot's model file: URDF (.urdf) or MJCF (.xml)"
    )
    g.add_argument("--tip", metavar="NAME", help="the gripper's link, body or site in --robot")
    g.add_argument(
        "--placements",
        type=float,
        nargs="+",
        metavar="V",
        help="joint placements x y α per joint [m m rad] (a general chain)",
    )
    g.add_argument(
        "--tip-offset", type=float, nargs=2, metavar=("X", "Y"), help="gripper in the last link [m]"
    )
    g.add_argument("--link-radius", type=float, metavar="M", help="capsule radius [m] (0.02)")
    g.add_argument(
        "--torque-limit", type=float, nargs="+", metavar="NM", help="actuator limit(s) [N·m] (5)"
    )
    g.add_argument(
        "--actuated", type=int, nargs="+", choices=[0, 1], metavar="0|1", help="motor per joint"
    )
    for flag, unit, what in (
        ("--armature", "KGM2", "rotor inertia per joint [kg·m²]"),
        ("--damping", "NMS", "viscous damping per joint [N·m·s/rad]"),
        ("--friction", "NM", "Coulomb friction per joint [N·m]"),
        ("--q-min", "RAD", "lower joint bounds [rad]"),
        ("--q-max", "RAD", "upper joint bounds [rad]"),
        ("--qd-max", "RADS", "joint speed bounds [rad/s]"),
    ):
        g.add_argument(flag, type=float, nargs="+", metavar=unit, help=what)
    g.add_argument("--g", type=float, metavar="MS2", help="gravity [m/s²] (9.81)")


def robot_table(a: argparse.Namespace) -> dict:
    """The robot flags of ``a`` as ``[robot]`` keys (``--robot`` → ``file``, ``--tip`` →
    ``tip``, placements as rows of three, one torque limit as a number)."""
    table = {}
    if getattr(a, "robot", None) is not None:
        table["file"] = a.robot
    if getattr(a, "tip", None) is not None:
        table["tip"] = a.tip
    keys = ("lengths", "masses", "coms", "inertias", "tip_offset", *JOINT_KEYS)
    for k in keys:
        v = getattr(a, k, None)
        if v is not None:
            table[k] = v
    if getattr(a, "placements", None) is not None:
        v = a.placements
        if len(v) % 3:
            raise ConfigError(f"--placements needs x y α per joint, got {len(v)} numbers")
        table["placements"] = [v[i : i + 3] for i in range(0, len(v), 3)]
    if "torque_limit" in table and len(table["torque_limit"]) == 1:
        table["torque_limit"] = table["torque_limit"][0]
    if "actuated" in table:
        table["actuated"] = [bool(x) for x in table["actuated"]]
    return table


def robot_from_flags(table: dict, robot):
    """The robot of the flags' ``table`` (keys as ``[robot]``'s): a new one for ``--r2``,
    ``--robot``, rod arrays or ``--placements``; otherwise the joint flags override the
    scenario's ``robot``."""
    if {"r2", "file", "placements"} & set(table):
        return robot_from_table(table)
    if {"lengths", "masses", "coms", "inertias"} & set(table):
        base = rod_table(robot) if robot.is_rod_chain else {}
        return robot_from_table({**base, **table})
    return robot_from_table_over(robot, table)
