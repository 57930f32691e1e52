"""Saving and loading closed-loop runs: one ``.npz`` of arrays plus JSON metadata, lossless.

A saved run carries everything needed to replay it without re-simulating (the player and the
animations read only this): time, states, torques, tip and reference tip, the robot's
parameters, the target bar, obstacles, free bodies and their histories, contact events.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brachiation._core import Obstacle, Robot

FORMAT = "brachiation.run/1"


class RunFileError(ValueError):
    """A run file is missing, truncated, or not a brachiation run."""


def robot_to_dict(robot: Robot) -> dict:
    return {
        "lengths": robot.lengths.tolist(),
        "masses": robot.masses.tolist(),
        "coms": robot.coms.tolist(),
        "inertias": robot.inertias.tolist(),
        "link_radius": robot.link_radius,
        "torque_limit": robot.torque_limit,
    }


def robot_from_dict(d: dict) -> Robot:
    return Robot(**d)


@dataclass
class BodyHistory:
    """Trajectory of one free body: ``position``, ``velocity`` (K+1, 2) in m, m/s."""

    position: np.ndarray
    velocity: np.ndarray
    radius: float
    mass: float


@dataclass
class Contact:
    """One contact event: time [s], link index (0-based; None for a disc–wall or disc–disc
    contact), body index (None for a link–wall contact), impulse of the first participant on
    the second [N·s]."""

    t: float
    link: int | None
    body: int | None
    impulse: tuple[float, float]


@dataclass
class SavedRun:
    """A run read back from disk; the same attribute names as :class:`brachiation.Run`."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    tip: np.ndarray
    tip_error: np.ndarray
    solve_times: np.ndarray
    robot: Robot
    energy: float
    energy_abs: float
    qp_failures: int
    status: str
    target: tuple[float, float] | None = None
    obstacles: list = field(default_factory=list)
    bodies: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    @property
    def ref_tip(self) -> np.ndarray:
        return self.tip - self.tip_error

    def to_html(self, path: str | Path, **kw) -> Path:
        """Writes a self-contained replay page (see :func:`brachiation.player.write_html`)."""
        from brachiation.player import write_html

        return write_html(self, path, **kw)


def save_run(
    run, path: str | Path, *, robot: Robot | None = None, target=None, obstacles=None, meta=None
) -> Path:
    """Writes ``run`` (a :class:`brachiation.Run` or :class:`SavedRun`) to ``path`` (.npz).

    ``robot``, ``target`` and ``obstacles`` default to the run's own (a ``Run`` from
    :func:`brachiation.track` carries them); pass them for runs that do not, or to draw
    obstacles the run was not simulated with."""
    robot = robot if robot is not None else getattr(run, "robot", None)
    if robot is None:
        raise ValueError("save_run needs the run's robot: pass robot= (the run carries none)")
    target = target if target is not None else getattr(run, "target", None)
    obstacles = obstacles if obstacles is not None else (getattr(run, "obstacles", None) or ())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {
        k: np.asarray(getattr(run, k), dtype=float)
        for k in ("t", "q", "qd", "tau", "tip", "tip_error", "solve_times")
    }
    bodies = list(getattr(run, "bodies", []) or [])
    for i, b in enumerate(bodies):
        arrays[f"body{i}_position"] = np.asarray(b.position, dtype=float)
        arrays[f"body{i}_velocity"] = np.asarray(b.velocity, dtype=float)
    contacts = [
        {
            "t": float(c.t),
            "link": None if c.link is None else int(c.link),
            "body": None if c.body is None else int(c.body),
            "impulse": list(map(float, c.impulse)),
        }
        for c in (getattr(run, "contacts", []) or [])
    ]
    info = {
        "format": FORMAT,
        "robot": robot_to_dict(robot),
        "energy": float(run.energy),
        "energy_abs": float(run.energy_abs),
        "qp_failures": int(run.qp_failures),
        "status": str(run.status),
        "target": None if target is None else [float(x) for x in target],
        "obstacles": [[*map(float, o.center), float(o.radius)] for o in obstacles],
        "bodies": [
            {"radius": float(getattr(b, "radius", 0.05)), "mass": float(getattr(b, "mass", 0.0))}
            for b in bodies
        ],
        "contacts": contacts,
        "meta": meta or {},
    }
    arrays["info_json"] = np.frombuffer(json.dumps(info).encode(), dtype=np.uint8)
    with path.open("wb") as f:
        np.savez_compressed(f, **arrays)
    return path


def load_run(path: str | Path) -> SavedRun:
    """Reads a run written by :func:`save_run`; raises :class:`RunFileError` naming the problem."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"run file not found: {path}")
    try:
        with path.open("rb") as fh, np.load(fh, allow_pickle=False) as z:  # numpy leaks fh
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        raise RunFileError(f"{path} is not a readable .npz run file ({e})") from None
    if "info_json" not in data:
        raise RunFileError(f"{path} is an .npz file but not a brachiation run (no metadata)")
    try:
        info = json.loads(bytes(data["info_json"]).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFileError(f"{path}: corrupt metadata ({e})") from None
    if info.get("format") != FORMAT:
        raise RunFileError(f"{path}: unknown run format {info.get('format')!r}, expected {FORMAT}")
    missing = [k for k in ("t", "q", "qd", "tau", "tip", "tip_error") if k not in data]
    if missing:
        raise RunFileError(f"{path}: missing arrays {missing}")
    robot = robot_from_dict(info["robot"])
    n, k1 = robot.n, len(data["t"])
    shapes = {"q": (k1, n), "qd": (k1, n), "tau": (k1 - 1, n - 1), "tip": (k1, 2)}
    shapes["tip_error"] = (k1, 2)
    for name, shape in shapes.items():
        if data[name].shape != shape:
            raise RunFileError(f"{path}: `{name}` has shape {data[name].shape}, expected {shape}")
    for name in shapes:
        if not np.all(np.isfinite(data[name])):
            raise RunFileError(f"{path}: `{name}` contains NaN or inf")
    bodies = [
        BodyHistory(
            position=data[f"body{i}_position"],
            velocity=data[f"body{i}_velocity"],
            radius=b["radius"],
            mass=b["mass"],
        )
        for i, b in enumerate(info.get("bodies", []))
    ]
    return SavedRun(
        t=data["t"],
        q=data["q"],
        qd=data["qd"],
        tau=data["tau"],
        tip=data["tip"],
        tip_error=data["tip_error"],
        solve_times=data.get("solve_times", np.zeros(k1 - 1)),
        robot=robot,
        energy=info["energy"],
        energy_abs=info["energy_abs"],
        qp_failures=info["qp_failures"],
        status=info["status"],
        target=tuple(info["target"]) if info.get("target") else None,
        obstacles=[Obstacle(center=(o[0], o[1]), radius=o[2]) for o in info.get("obstacles", [])],
        bodies=bodies,
        contacts=[
            Contact(c["t"], c["link"], c["body"], tuple(c["impulse"])) for c in info["contacts"]
        ],
        meta=info.get("meta", {}),
    )
