"""The command line's boundary rules, apart from its parser and commands (:mod:`brachiation.cli`):
how a settings flag is spelled, which flags a command refuses (and why), the warnings held back
until a command ends, and what an interrupted command leaves behind."""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from brachiation.config import SETTINGS_TABLES, Scenario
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
