"""Robustness of the trackers in numbers: a seeded Monte-Carlo on the paper's tracking swing.

The plan is the tracking scenario (CONVENTIONS.md: q0 = [-2.35, 0, -1.55, 0] → tip (0.8, 0),
T = 2·T_freefall, 10 ms knots); every controller tracks it at 1 kHz on an RK4 plant under

- ``mismatch``: plant masses and COM distances each off by a uniform factor in [0.9, 1.1] per link
  (inertias scale with the mass: same shape, different density);
- ``noise``: Gaussian sensor noise, σ = 2e-3 rad on q and 2e-2 rad/s on q̇, every step;
- ``delay``: the controller sees the measurement one step (1 ms) late;
- ``push``: at mid-swing, a 10 ms force of random direction and magnitude up to 50 N (an impulse
  up to 0.5 N·s) on a random link, at its centre of mass;
- ``all``: all four at once (the issue's robustness case);
- ``all ×3``: a stress level past it: ±30 % mismatch, 3× the noise, a 3-step delay, pushes up to
  150 N — where the controllers start to separate.

A trial succeeds when the final tip error is below 2 cm in both x and y (the paper's measure) —
for "MPC + re-planning" at the end of the last plan (``br.Replanner``, measured latencies).
The second re-planning row is the same loop with a tenth of the MPC's default tip weight
(``W = 1e5``), which keeps the joints nearer the plan under pushes and model error. The NMPC
row (``br.NMPC``) re-optimises the rest of the swing every 5 ms from the measured state, with
no re-planner and no wall-clock dependence.
Each trial draws from its own generator ``default_rng([seed, trial])`` (plant, push) and uses the
trial index as the sensor-noise seed, so every number here is reproducible. The same draws are
used for every controller.

The re-planning rows run ``--replan-runs`` times (3; the counts vary with the measured solve
times): the table and the CSV are the first run, ``replan_runs`` in the JSON has every run's
successes per scenario.

Writes ``monte_carlo.json`` and ``monte_carlo.csv`` to ``--out`` (default ``out/monte_carlo``) and
prints the table. The (controller, scenario) groups run on
:func:`brachiation.experiments.executor.run_tasks`: ``--workers`` local processes (2), or the
Dask cluster at ``--scheduler ADDRESS``. Locally the re-planning groups run one at a time after
the others: their latencies are measured solve times, which a second worker on the same cores
would lengthen. Run:
``python examples/monte_carlo.py [--trials 50] [--seed 0] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import time
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation.config import LOW_TIP_WEIGHT, LOW_TIP_WEIGHT_ROW

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)
SUCCESS = 0.02  # m, per axis
NOISE = (2e-3, 2e-2)  # rad, rad/s
MISMATCH = 0.10
PUSH_FORCE = 50.0  # N, maximum
PUSH_DURATION = 0.01  # s
SCENARIOS = ("nominal", "mismatch", "noise", "delay", "push", "all", "all ×3")
STRESS = 3.0


def controllers(robot: br.Robot, plan) -> dict:
    """Fresh controllers (each run resets them anyway)."""
    return {
        "MPC": lambda: br.MPC(robot),
        "MPC + re-planning": lambda: br.MPC(robot),
        LOW_TIP_WEIGHT_ROW: lambda: br.MPC(robot, W=LOW_TIP_WEIGHT),
        "NMPC": lambda: br.NMPC(robot, TARGET),
        "TVLQR": lambda: br.TVLQR(robot, plan),
        "PD + feedforward": lambda: br.PDFeedforward(robot),
        "open loop": lambda: br.OpenLoop(),
    }


def perturbed_plant(robot: br.Robot, rng: np.random.Generator, scale: float = 1.0) -> br.Robot:
    m = scale * MISMATCH
    fm = 1.0 + rng.uniform(-m, m, robot.n)
    fc = 1.0 + rng.uniform(-m, m, robot.n)
    if not robot.is_rod_chain:  # every COM moved along its own direction in the link frame
        coms = np.asarray(robot.coms) * fc[:, None]
        d = robot.to_dict()
        return br.Robot.from_dict(
            {**d, "masses": list(robot.masses * fm), "coms": coms.tolist(),
             "inertias": list(robot.inertias * fm)}
        )  # fmt: skip
    coms = np.minimum(np.asarray(robot.coms)[:, 0] * fc, robot.lengths)  # rods: along the link
    return br.Robot(
        robot.lengths,
        robot.masses * fm,
        coms,
        robot.inertias * fm,
        link_radius=robot.link_radius,
        torque_limit=robot.torque_limit,
    )


def random_push(robot: br.Robot, t: float, rng: np.random.Generator, scale=1.0) -> br.Push:
    angle = rng.uniform(0.0, 2.0 * np.pi)
    magnitude = rng.uniform(0.0, scale * PUSH_FORCE)
    return br.Push(
        t=t,
        link=int(rng.integers(0, robot.n)),
        force=(magnitude * np.cos(angle), magnitude * np.sin(angle)),
        duration=PUSH_DURATION,
    )


def track_kwargs(scenario: str, robot: br.Robot, plan, seed: int, trial: int) -> dict:
    """The disturbances of one trial (identical for every controller)."""
    scale = STRESS if scenario == "all ×3" else 1.0
    rng = np.random.default_rng([seed, trial])
    plant = perturbed_plant(robot, rng, scale)
    push = random_push(robot, 0.5 * plan.T, rng, scale)
    every = scenario.startswith("all")
    kw: dict = {"seed": trial}
    if scenario == "mismatch" or every:
        kw["plant"] = plant
    if scenario == "noise" or every:
        kw["noise"] = (scale * NOISE[0], scale * NOISE[1])
    if scenario == "delay" or every:
        kw["delay"] = round(scale)
    if scenario == "push" or every:
        kw["pushes"] = [push]
    return kw


@functools.cache
def tracking_plan():
    """The tracking scenario's plan (planned once per process: every worker makes its own)."""
    robot = br.Robot.paper()
    planner = br.Planner(robot, method="paper")  # the paper's swing, as the study measured it
    plan = planner.solve(Q0, TARGET)
    # One re-planner for the re-planning row (its NLPs are built once); measured latencies.
    return robot, plan, br.Replanner(planner, TARGET)


def run_group(name: str, scenario: str, trials: int, seed: int) -> list[dict]:
    """The rows of one controller under one scenario (a task of ``run_tasks``)."""
    robot, plan, replanner = tracking_plan()
    make = controllers(robot, plan)[name]
    rp = replanner if name.endswith("re-planning") else None
    rows = []
    for trial in range(1 if scenario == "nominal" else trials):
        kw = track_kwargs(scenario, robot, plan, seed, trial)
        run = br.track(robot, plan, controller=make(), replan=rp, **kw)
        ex, ey = run.tip_error[-1]
        rows.append(
            {
                "controller": name,
                "scenario": scenario,
                "trial": trial,
                "final_ex_m": float(ex),
                "final_ey_m": float(ey),
                "final_error_m": float(np.hypot(ex, ey)),
                "success": bool(max(abs(ex), abs(ey)) < SUCCESS),
                "max_abs_tau_Nm": float(np.abs(run.tau).max()),
                "energy_abs_J": run.energy_abs,
                "fallbacks": run.fallbacks,
                "completed": run.completed,
                "replans": len(run.replans),
            }
        )
    return rows


def run_all(
    trials: int,
    seed: int,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    names=None,
    scenarios=SCENARIOS,
) -> tuple[list[dict], dict]:
    """Every (controller, scenario) group on ``run_tasks`` (``workers`` local processes or
    the Dask cluster at ``scheduler``); rows in the order of the groups."""
    from brachiation.experiments.common import timed_by_the_clock
    from brachiation.experiments.executor import run_tasks

    robot, plan, _ = tracking_plan()
    names = list(controllers(robot, plan)) if names is None else list(names)
    tasks = [(name, sc, trials, seed) for name in names for sc in scenarios]
    # The re-planning rows time their solves on the wall clock: they run alone.
    groups = run_tasks(
        run_group, tasks, workers=workers, scheduler=scheduler, alone=timed_by_the_clock
    )
    rows = [row for g in groups for row in g]
    meta = {"T_s": plan.T, "plan_energy_abs_J": plan.energy_abs}
    return rows, meta


def summarise(rows: list[dict]) -> dict:
    table: dict = {}
    for r in rows:
        table.setdefault(r["controller"], {}).setdefault(r["scenario"], []).append(r)
    out = {}
    for ctrl, by in table.items():
        out[ctrl] = {}
        for scenario, rs in by.items():
            err = np.array([r["final_error_m"] for r in rs])
            out[ctrl][scenario] = {
                "trials": len(rs),
                "success_rate": float(np.mean([r["success"] for r in rs])),
                "median_error_mm": float(1e3 * np.median(err)),
                "p95_error_mm": float(1e3 * np.percentile(err, 95)),
                "fallbacks": int(sum(r["fallbacks"] for r in rs)),
            }
    return out


def print_table(summary: dict) -> None:
    print("\nsuccess rate (final tip error < 2 cm in x and y) | median final error, mm")
    head = "".join(f"{s:>17s}" for s in SCENARIOS)
    width = max(len(c) for c in summary) + 2
    print(f"{'controller':{width}s}{head}")
    for ctrl, by in summary.items():
        cells = "".join(
            f"{100 * by[s]['success_rate']:6.0f} % {by[s]['median_error_mm']:7.1f}"
            for s in SCENARIOS
        )
        print(f"{ctrl:{width}s}{cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50, help="trials per disturbed scenario")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2, help="local worker processes (2)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="dask scheduler (tcp://host:port)")
    parser.add_argument("--out", type=Path, default=Path("out/monte_carlo"))
    parser.add_argument(
        "--replan-runs", type=int, default=3, help="runs of the re-planning rows (3)"
    )
    args = parser.parse_args()
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    if args.replan_runs < 1:
        parser.error("--replan-runs must be at least 1")
    t0 = time.perf_counter()
    rows, meta = run_all(args.trials, args.seed, workers=args.workers, scheduler=args.scheduler)
    summary = summarise(rows)
    print_table(summary)
    # The re-planning rows vary from run to run (measured solve times): run them again and
    # store every run's successes per scenario (the table above is the first run).
    robot, plan, _ = tracking_plan()
    timed = [c for c in controllers(robot, plan) if c.endswith("re-planning")]
    successes = {c: {s: [] for s in SCENARIOS} for c in timed}
    for k in range(args.replan_runs):
        again = rows if k == 0 else run_all(args.trials, args.seed, names=timed, workers=1)[0]
        for c in timed:
            for s in SCENARIOS:
                mine = [r for r in again if r["controller"] == c and r["scenario"] == s]
                successes[c][s].append(sum(r["success"] for r in mine))
    for c in timed:
        print(f"{c}, successes in all ×3 over {args.replan_runs} runs: {successes[c]['all ×3']}")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {
        "scenario": "tracking swing q0=[-2.35,0,-1.55,0] → (0.8,0), T=2·T_freefall, 1 kHz",
        "disturbances": {
            "mismatch": f"masses and COMs × U[{1 - MISMATCH}, {1 + MISMATCH}] per link",
            "noise": {"sigma_q_rad": NOISE[0], "sigma_qd_rad_s": NOISE[1]},
            "delay_steps": 1,
            "push": {"max_force_N": PUSH_FORCE, "duration_s": PUSH_DURATION, "at": "T/2"},
            "all ×3": f"all four at {STRESS}× (delay {round(STRESS)} steps)",
        },
        "success_criterion_m": SUCCESS,
        "trials": args.trials,
        "seed": args.seed,
        **meta,
        "summary": summary,
        "replan_runs": successes,
        "wall_time_s": time.perf_counter() - t0,
    }
    (args.out / "monte_carlo.json").write_text(json.dumps(result, indent=2) + "\n")
    with (args.out / "monte_carlo.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(
        f"\nwrote {args.out}/monte_carlo.json and monte_carlo.csv ({result['wall_time_s']:.0f} s)"
    )


if __name__ == "__main__":
    main()
