"""The double-pendulum benchmark's robustness protocol on the swing: six categories of
imperfection, each swept over levels with several seeds, every controller scored by its mean
success rate (success = the gripper catches the bar).

The categories (after the benchmark of the DFKI underactuated lab, whose score is the mean
success rate over them):

1. ``model``: the plant's parameters off the controller's model, one at a time — a mass, a
   COM distance or an inertia of a link (chosen per seed) times 0.75 … 1.25 — and added
   viscous damping or Coulomb friction on every joint;
2. ``speed noise``: white noise on the measured joint speeds, rad/s;
3. ``torque noise``: white noise on the motor torques, N·m;
4. ``torque response``: the benchmark's torque-response factor of the motors
   (:class:`~brachiation.Actuators` ``response``);
5. ``delay``: measurement delay, s, known to the controller, which compensates it
   (:mod:`brachiation.sensing`; ``compensate=False`` measures without);
6. ``pushes``: a torque pulse of the level's size, random sign, 50 ms long, at a random time
   in the first 80 % of the swing, on every joint (the passive grip included).

Every success rate carries its Wilson 95 % interval (``scipy.stats.binomtest``). The
re-planning row uses a fixed latency, so that its outcome does not depend on the machine's
load.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from brachiation import plots
from brachiation._core import Bar, Robot
from brachiation.closedloop import Pulse, track
from brachiation.config import Scenario
from brachiation.control import MPC, TVLQR, PDFeedforward
from brachiation.errors import ParameterError
from brachiation.experiments.common import out_dir, write_csv, write_json
from brachiation.experiments.executor import run_tasks
from brachiation.experiments.tracking import make_plan
from brachiation.planning import Plan, Planner
from brachiation.replan import Replanner
from brachiation.sensing import Actuators, Sensors

CATEGORIES = ("model", "speed noise", "torque noise", "torque response", "delay", "pushes")
LEVELS: dict[str, tuple] = {
    "model": (
        ("scale", 0.75),
        ("scale", 0.85),
        ("scale", 0.95),
        ("scale", 1.05),
        ("scale", 1.15),
        ("scale", 1.25),
        ("damping", 0.05),
        ("damping", 0.2),
        ("friction", 0.05),
        ("friction", 0.2),
    ),
    "speed noise": (0.0, 0.2, 0.5, 1.0, 2.0, 4.0),
    "torque noise": (0.0, 0.5, 1.0, 2.0, 3.0, 5.0),
    "torque response": (0.1, 0.25, 0.5, 1.0, 1.5, 1.9),
    "delay": (0.0, 0.005, 0.01, 0.02, 0.03, 0.04),
    "pushes": (0.0, 2.0, 4.0, 6.0, 8.0, 12.0),
}
"""The levels of each category: a scale factor of one parameter, or an added damping
(N·m·s/rad) or Coulomb friction (N·m) on every joint; rad/s; N·m; factor; s; N·m."""
UNITS = {
    "model": "",
    "speed noise": "rad/s",
    "torque noise": "N·m",
    "torque response": "",
    "delay": "s",
    "pushes": "N·m",
}
SEEDS = 4
"""Seeds per level."""
CONTROLLERS = ("MPC", "MPC + re-planning", "TVLQR", "PD + feedforward")
LATENCY = 0.05
"""The re-planning row's fixed latency, s."""
PULSE = 0.05
"""Length of the pushes' torque pulses, s."""
HANG = 0.3
"""s past the swing's end that each run lasts: time for the catch."""


def wilson(successes: int, trials: int) -> tuple[float, float]:
    """The Wilson 95 % interval of a success rate (``(nan, nan)`` without trials)."""
    if trials == 0:
        return (float("nan"), float("nan"))
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def level_name(category: str, level) -> str:
    """A level as the table and the figure print it."""
    if category == "model":
        kind, v = level
        return f"×{v:g}" if kind == "scale" else f"+{kind} {v:g}"
    return f"{level:g} {UNITS[category]}".strip()


def _parameters(robot: Robot) -> list[tuple[str, int]]:
    return [(key, i) for key in ("masses", "coms", "inertias") for i in range(robot.n)]


def perturbation(category: str, level, robot: Robot, plan, rng: np.random.Generator) -> dict:
    """The :func:`~brachiation.track` arguments of one cell (``rng``: the cell's own)."""
    if category == "model":
        kind, v = level
        d = robot.to_dict()
        if kind == "scale":
            params = _parameters(robot)
            key, i = params[int(rng.integers(len(params)))]
            values = np.asarray(d[key], dtype=float)
            values[i] = values[i] * v  # a COM moves along its (x, y) direction
            d[key] = values.tolist()
        else:
            d[kind] = (np.asarray(d[kind], dtype=float) + v).tolist()
        return {"plant": Robot.from_dict(d)}
    if category == "speed noise":
        return {"noise": (0.0, float(level)), "seed": int(rng.integers(2**31))}
    if category == "torque noise":
        return {"actuators": Actuators(noise=float(level)), "seed": int(rng.integers(2**31))}
    if category == "torque response":
        return {"actuators": Actuators(response=float(level))}
    if category == "delay":
        return {"sensors": Sensors(delay=float(level))}
    if category == "pushes":
        if level == 0.0:
            return {}
        pulses = [
            Pulse(
                t=float(rng.uniform(0.0, 0.8 * plan.T)),
                joint=j,
                torque=float(level * rng.choice((-1.0, 1.0))),
                duration=PULSE,
            )
            for j in range(robot.n)
        ]
        return {"pulses": pulses}
    raise ParameterError(f"unknown category {category!r}; one of {CATEGORIES}")


def _controller(name: str, robot: Robot, plan):
    if name.startswith("MPC"):
        return MPC(robot)
    if name == "TVLQR":
        return TVLQR(robot, plan)
    if name == "PD + feedforward":
        return PDFeedforward(robot)
    raise ParameterError(f"unknown controller {name!r}; one of {CONTROLLERS}")


def protocol_cells(
    controller: str,
    category: str,
    plan_file: str,
    levels: tuple,
    seeds: int,
    seed: int,
    compensate: bool,
) -> list[dict]:
    """Every (level, seed) cell of one controller in one category (a task on a worker)."""
    plan = Plan.load(plan_file)
    robot = plan.robot
    bar = Bar(tuple(plan.target))
    replanner = None
    if controller.endswith("re-planning"):
        planner = Planner(robot, obstacles=plan.obstacles, margin=plan.margin, method=plan.method)
        replanner = Replanner(planner, plan.target, latency=LATENCY)
    c = CATEGORIES.index(category)
    rows = []
    for li, level in enumerate(levels):
        for s in range(seeds):
            rng = np.random.default_rng([seed, c, li, s])
            kw = perturbation(category, level, robot, plan, rng)
            run = track(
                robot,
                plan,
                controller=_controller(controller, robot, plan),
                grasp=bar,
                duration=None if replanner else plan.T + HANG,
                replan=replanner,
                compensate=compensate,
                **kw,
            )
            rows.append(
                {
                    "controller": controller,
                    "category": category,
                    "level": level_name(category, level),
                    "level_index": li,
                    "seed": s,
                    "caught": bool(run.grasp.caught),
                }
            )
    return rows


def score(rows: list[dict], controllers, categories) -> dict:
    """Success rates with Wilson intervals: per controller, per category and level, per
    category (the mean over its cells) and overall (the mean over the categories)."""
    out = {}
    for ctrl in controllers:
        mine = [r for r in rows if r["controller"] == ctrl]
        per_cat = {}
        for cat in categories:
            cells = [r for r in mine if r["category"] == cat]
            k, n = sum(r["caught"] for r in cells), len(cells)
            levels = {}
            for r in cells:
                levels.setdefault(r["level"], []).append(r["caught"])
            per_cat[cat] = {
                "success": k / n if n else float("nan"),
                "caught": k,
                "runs": n,
                "wilson95": wilson(k, n),
                "levels": {name: sum(v) / len(v) for name, v in levels.items()},
            }
        k = sum(v["caught"] for v in per_cat.values())
        n = sum(v["runs"] for v in per_cat.values())
        out[ctrl] = {
            "score": float(np.mean([v["success"] for v in per_cat.values()])),
            "caught": k,
            "runs": n,
            "wilson95": wilson(k, n),
            "categories": per_cat,
        }
    return out


def robustness_protocol(
    sc: Scenario,
    out: str | Path,
    *,
    controllers=CONTROLLERS,
    categories=CATEGORIES,
    levels: dict | None = None,
    seeds: int = SEEDS,
    seed: int = 0,
    compensate: bool = True,
    workers: int = 2,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    """Runs the protocol on the scenario's swing and writes ``protocol.csv`` (one row per
    run), ``protocol.json`` (the score table) and ``protocol.png`` (success against level,
    one panel per category, one line per controller) to ``out``. ``levels`` overrides
    :data:`LEVELS` per category (a reduced protocol); ``compensate`` is the delay
    compensation of every run. One task per controller and category, on ``workers`` local
    processes or the Dask cluster at ``scheduler``."""
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    for cat in categories:
        if cat not in CATEGORIES:
            raise ParameterError(f"unknown category {cat!r}; one of {CATEGORIES}")
    for ctrl in controllers:
        if ctrl not in CONTROLLERS:
            raise ParameterError(f"unknown controller {ctrl!r}; one of {CONTROLLERS}")
    table = {**LEVELS, **(levels or {})}
    plan = make_plan(sc)
    with tempfile.TemporaryDirectory() as tmp:
        plan_file = str(plan.save(Path(tmp) / "plan.npz"))
        tasks = [
            (ctrl, cat, plan_file, tuple(table[cat]), seeds, seed, compensate)
            for ctrl in controllers
            for cat in categories
        ]
        results = run_tasks(protocol_cells, tasks, workers=workers, scheduler=scheduler)
    rows = [r for rs in results for r in rs]
    write_csv(out / "protocol.csv", rows, list(rows[0]))
    scores = score(rows, controllers, categories)
    result = {
        "scenario": {"q0": sc.q0, "target": sc.target, "method": plan.method, "T_s": plan.T},
        "seeds": seeds,
        "seed": seed,
        "compensate": compensate,
        "levels": {cat: [level_name(cat, v) for v in table[cat]] for cat in categories},
        "scores": scores,
    }
    write_json(out / "protocol.json", result)
    fig = plots.protocol(scores, result["levels"])
    plots.save(fig, out / "protocol.png")
    for ctrl, s in scores.items():
        lo, hi = s["wilson95"]
        say(
            f"{ctrl:>18}: score {100 * s['score']:.0f} % ({s['caught']}/{s['runs']} caught, "
            f"95 % {100 * lo:.0f}–{100 * hi:.0f} %)"
        )
    return result
