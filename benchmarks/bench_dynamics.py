"""Dynamics speed of the paper's robot, side by side with MuJoCo and Pinocchio in one run.

Scenario (CONVENTIONS.md / MEASUREMENTS.md): the paper's robot (Table I), start pose
q0 = [-2.35, 0, -1.55, 0] at rest, unforced, RK4 at dt = 1 ms. Timed (medians of repeated
blocks, wall clock):

- forward dynamics per call: ``Robot.forward_dynamics`` through the binding, the Rust
  ``forward_dynamics_into`` (criterion), MuJoCo ``mj_forward`` and Pinocchio ``aba`` from Python;
- one RK4 step: ``simulate`` with one step (binding), ``Rk4::step`` (criterion), ``mj_step``,
  and four ``aba`` + RK4 arithmetic in numpy;
- a 2000-step rollout (2 s): ``simulate``, the Rust ``rollout`` (criterion), MuJoCo's C
  ``rollout`` and an ``mj_step`` loop in Python, Pinocchio ``aba`` + RK4 in a Python loop.

Before timing, every simulator's end state is checked against ``simulate`` (agreement to 1e-9),
so that all of them integrate the same robot the same way. The MuJoCo model is written inline
below (hinges about z, gravity (0, −9.81, 0), RK4, no damping, armature or contacts); the
Pinocchio model is built programmatically. The criterion numbers come from
``cargo bench --bench hot_paths`` run by this script (``--no-criterion`` reuses the last run's
``target/criterion`` estimates if present).

Writes ``benchmarks/results/dynamics.json`` with its provenance (``provenance.stamp``: the
digest of the Rust sources the timed extension is built from, and the load before and after;
``tests/test_readme_numbers.py`` fails when the digest is not the tree's). Run:
``python benchmarks/bench_dynamics.py`` after ``maturin develop --release`` or a wheel
install of the same tree (``--quick`` for fewer repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

import brachiation as br
from provenance import load, speed_probe, stamp

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "dynamics.json"
Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
DT = 1e-3
STEPS = 2000
# A state with velocity and torque for the per-call numbers (the criterion bench uses the same).
QD = np.array([0.3, -0.7, 1.1, -0.4])
TAU = np.array([0.5, -1.0, 0.25])


# --- the same robot in MuJoCo and Pinocchio ------------------------------------------------------


def mjcf(robot: br.Robot) -> str:
    """MJCF of the planar chain: link i's body frame at joint i, x along the link, hinges about z
    in the x-y plane with gravity along −y; the planar inertia sits on the hinge axis."""

    def num(x) -> str:
        return repr(float(x))  # shortest round-trip decimal: the same double in MuJoCo

    body = ""
    for i in reversed(range(robot.n)):
        pos = "0 0 0" if i == 0 else f"{num(robot.lengths[i - 1])} 0 0"
        inertia = num(robot.inertias[i])
        body = (
            f'<body name="link{i + 1}" pos="{pos}">'
            f'<joint name="q{i + 1}" type="hinge" axis="0 0 1" damping="0" armature="0"/>'
            f'<inertial pos="{num(robot.coms[i][0])} 0 0" mass="{num(robot.masses[i])}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>{body}</body>'
        )
    return (
        '<mujoco model="brachiation_paper">'
        '<option timestep="0.001" integrator="RK4" gravity="0 -9.81 0">'
        '<flag contact="disable" constraint="disable"/></option>'
        f"<worldbody>{body}</worldbody></mujoco>"
    )


def pinocchio_model(robot: br.Robot):
    """Revolute-z chain; q1 absolute from +x (joint 1 unrotated at the origin), the rest
    relative; inertia at the COM (com, 0, 0), planar inertia about z."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    parent, placement = 0, pin.SE3.Identity()
    for i in range(robot.n):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"q{i + 1}")
        inertia = np.diag([robot.inertias[i]] * 3)
        body = pin.Inertia(robot.masses[i], np.array([*robot.coms[i], 0.0]), inertia)
        model.appendBodyToJoint(jid, body, pin.SE3.Identity())
        parent, placement = jid, pin.SE3(np.eye(3), np.array([robot.lengths[i], 0.0, 0.0]))
    return model, model.createData()


def pinocchio_rk4(model, data, x, tau, dt, steps):
    """RK4 with ZOH torques, ``aba`` as the vector field, in a Python loop; the end state."""
    n = model.nq
    u = np.r_[0.0, tau]

    def f(x):
        return np.concatenate((x[n:], pin.aba(model, data, x[:n], x[n:], u)))

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def mujoco_step_loop(model, data, q0, steps):
    mujoco.mj_resetData(model, data)
    data.qpos[:] = q0
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return np.r_[data.qpos, data.qvel]


def mujoco_initial_state(model, data, q0):
    mujoco.mj_resetData(model, data)
    data.qpos[:] = q0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def mujoco_rollout_end(model, data, state0, steps):
    """End state [q, qd] of MuJoCo's C rollout (``mujoco.rollout``), or None if unavailable."""
    try:
        from mujoco import rollout
    except ImportError:
        return None
    states, _ = rollout.rollout(model, data, state0[None], nstep=steps)
    nq, nv = model.nq, model.nv
    # FULLPHYSICS = [time, qpos, qvel, ...].
    return np.r_[states[0, -1, 1 : 1 + nq], states[0, -1, 1 + nq : 1 + nq + nv]]


# --- timing -----------------------------------------------------------------------------------


def per_call(fn, calls: int, repeats: int) -> float:
    """Median over ``repeats`` blocks of ``calls`` calls of ``fn()``, in µs per call."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter_ns() - t0) / calls / 1e3)
    return statistics.median(times)


def criterion_estimates(run: bool) -> dict[str, float]:
    """Median ns of each hot_paths bench from target/criterion (running the bench first)."""
    if run:
        subprocess.run(
            [
                "cargo",
                "bench",
                "--bench",
                "hot_paths",
                "--",
                "--warm-up-time",
                "1",
                "--measurement-time",
                "3",
            ],
            cwd=ROOT,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    out = {}
    names = ["mass_matrix", "forward_dynamics_into", "linearize_into", "rk4_step", "rollout_2000"]
    for name in names:
        path = ROOT / "target" / "criterion" / name / "new" / "estimates.json"
        if path.exists():
            out[name] = json.loads(path.read_text())["median"]["point_estimate"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument(
        "--no-criterion", action="store_true", help="reuse target/criterion, do not run cargo"
    )
    args = parser.parse_args()
    rep = 5 if args.quick else 15

    robot = br.Robot.paper()
    x0 = np.r_[Q0, np.zeros(4)]
    tau_zero = np.zeros((STEPS, 3))
    mj_model = mujoco.MjModel.from_xml_string(mjcf(robot))
    mj_data = mujoco.MjData(mj_model)
    pin_model, pin_data = pinocchio_model(robot)

    # Same robot, same integrator: check before timing.
    ours = br.simulate(robot, x0, tau_zero, DT)[-1]
    mj_loop = mujoco_step_loop(mj_model, mj_data, Q0, STEPS)
    state0 = mujoco_initial_state(mj_model, mj_data, Q0)
    mj_roll = mujoco_rollout_end(mj_model, mj_data, state0, STEPS)
    pin_end = pinocchio_rk4(pin_model, pin_data, x0.copy(), np.zeros(3), DT, STEPS)
    agreement = {
        "mujoco_mj_step": float(np.abs(mj_loop - ours).max()),
        "pinocchio_aba_rk4": float(np.abs(pin_end - ours).max()),
    }
    if mj_roll is not None:
        agreement["mujoco_rollout"] = float(np.abs(mj_roll - ours).max())
    mujoco.mj_resetData(mj_model, mj_data)
    mj_data.qpos[:] = Q0
    mj_data.qvel[:] = QD
    mujoco.mj_forward(mj_model, mj_data)
    agreement["forward_dynamics_vs_mujoco"] = float(
        np.abs(mj_data.qacc - robot.forward_dynamics(Q0, QD, np.zeros(3))).max()
    )
    qdd_pin = pin.aba(pin_model, pin_data, Q0, QD, np.r_[0.0, TAU])
    agreement["forward_dynamics_vs_pinocchio"] = float(
        np.abs(qdd_pin - robot.forward_dynamics(Q0, QD, TAU)).max()
    )
    for key, err in agreement.items():
        print(f"agreement {key:32s} max |Δ| = {err:.1e}")
        if err > 1e-9:
            raise SystemExit(f"{key} disagrees with brachiation by {err:.2e} > 1e-9")

    crit = criterion_estimates(run=not args.no_criterion)
    load_before, probe_before = load(), speed_probe()

    # (table, method, fn, calls per block, units per call): µs per unit. The methods are timed in
    # interleaved rounds, so that load from other processes hits all of them alike.
    one = TAU[None]
    jobs = [
        (
            "fd",
            "brachiation (Python binding)",
            lambda: robot.forward_dynamics(Q0, QD, TAU),
            2000,
            1,
        ),
        ("fd", "MuJoCo mj_forward (Python)", lambda: mujoco.mj_forward(mj_model, mj_data), 2000, 1),
        (
            "fd",
            "Pinocchio aba (Python)",
            lambda: pin.aba(pin_model, pin_data, Q0, QD, np.r_[0.0, TAU]),
            2000,
            1,
        ),
        (
            "step",
            "brachiation simulate, 1 step (Python binding)",
            lambda: br.simulate(robot, x0, one, DT),
            2000,
            1,
        ),
        ("step", "MuJoCo mj_step RK4 (Python)", lambda: mujoco.mj_step(mj_model, mj_data), 2000, 1),
        (
            "step",
            "Pinocchio 4×aba + RK4 (Python)",
            lambda: pinocchio_rk4(pin_model, pin_data, x0, TAU, DT, 1),
            500,
            1,
        ),
        (
            "roll",
            "brachiation simulate (Python binding)",
            lambda: br.simulate(robot, x0, tau_zero, DT),
            20,
            STEPS,
        ),
        (
            "roll",
            "MuJoCo mj_step loop (Python)",
            lambda: mujoco_step_loop(mj_model, mj_data, Q0, STEPS),
            2,
            STEPS,
        ),
        (
            "roll",
            "Pinocchio aba + RK4 loop (Python)",
            lambda: pinocchio_rk4(pin_model, pin_data, x0, np.zeros(3), DT, STEPS),
            1,
            STEPS,
        ),
    ]
    if mj_roll is not None:
        jobs.append(
            (
                "roll",
                "MuJoCo rollout (C loop)",
                lambda: mujoco_rollout_end(mj_model, mj_data, state0, STEPS),
                5,
                STEPS,
            )
        )
    samples: dict[tuple[str, str], list[float]] = {(t, m): [] for t, m, *_ in jobs}
    for _ in range(rep):
        for table, method, fn, calls, units in jobs:
            samples[(table, method)].append(per_call(fn, calls, 1) / units)
    med = {key: statistics.median(v) for key, v in samples.items()}
    fd = {m: v for (t, m), v in med.items() if t == "fd"}
    step = {m: v for (t, m), v in med.items() if t == "step"}
    roll = {m: v for (t, m), v in med.items() if t == "roll"}
    if "forward_dynamics_into" in crit:
        fd["brachiation Rust (criterion)"] = crit["forward_dynamics_into"] / 1e3
    if "rk4_step" in crit:
        step["brachiation Rk4::step (criterion)"] = crit["rk4_step"] / 1e3
    if "rollout_2000" in crit:
        roll["brachiation Rust rollout (criterion)"] = crit["rollout_2000"] / 1e3 / STEPS

    ours_key = {
        "forward_dynamics_us": "brachiation (Python binding)",
        "rk4_step_us": "brachiation simulate, 1 step (Python binding)",
        "rollout_us_per_step": "brachiation simulate (Python binding)",
    }
    tables = {"forward_dynamics_us": fd, "rk4_step_us": step, "rollout_us_per_step": roll}
    print(f"\nPaper robot, RK4 at {DT * 1e3:g} ms, medians of {rep} interleaved rounds")
    for title, table in tables.items():
        base = table[ours_key[title]]
        print(f"\n{title}")
        print(f"  {'method':48s} {'µs':>9s} {'× brachiation':>14s}")
        for name, us in sorted(table.items(), key=lambda kv: kv[1]):
            print(f"  {name:48s} {us:9.3f} {us / base:14.2f}")
    speedup = (
        roll["MuJoCo rollout (C loop)"] / roll["brachiation simulate (Python binding)"]
        if ("MuJoCo rollout (C loop)" in roll)
        else roll["MuJoCo mj_step loop (Python)"] / roll["brachiation simulate (Python binding)"]
    )
    print(f"\nrollout: brachiation simulate is {speedup:.1f}× faster than MuJoCo's RK4 rollout")

    provenance = stamp(load_before, probe_before)
    if not provenance["quiet"]:
        print(
            f"warning: load {provenance['load_before']} → {provenance['load_after']}: another "
            "process shared the cores; re-run on a quiet machine"
        )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "scenario": "paper robot, q0=[-2.35,0,-1.55,0] at rest, unforced, RK4, dt=1 ms, 2000 steps",
        "per_call_state": {"q": Q0.tolist(), "qd": QD.tolist(), "tau": TAU.tolist()},
        "agreement_max_abs": agreement,
        **tables,
        "criterion_ns": crit,
        "rollout_speedup_vs_mujoco": speedup,
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "brachiation": br.__version__,
            "mujoco": mujoco.__version__,
            "pinocchio": pin.__version__,
            "numpy": np.__version__,
        },
        "repeats": rep,
        "provenance": provenance,
    }
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2, ensure_ascii=False) + "\n")
    tmp.replace(RESULTS)
    print(f"wrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
