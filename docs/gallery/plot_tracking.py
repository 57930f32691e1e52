"""
Tracking the paper's swing
==========================

The paper's tracking experiment (Section V-B): plan the energy-optimal swing from
``q0 = [−2.35, 0, −1.55, 0]`` rad at rest to the bar at (0.8, 0) m in T = 2·T_freefall, then track
it with the MPC at 1 kHz on the RK4 plant. This is what ``brachiation demo`` does.
"""

import os
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation import plots

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too


def keep(fig, name):
    if FIGURES:
        fig.savefig(Path(FIGURES) / name)
    return fig


# %%
# Plan: CasADi collocation (the paper's transcription, 10 ms knots), checked by the Rust core.
robot = br.Robot.paper()
q0 = np.array([-2.35, 0.0, -1.55, 0.0])  # rad
plan = br.plan(robot, q0, target=(0.8, 0.0))
print(f"T = {plan.T:.3f} s, {len(plan.t)} knots, cost {plan.cost:.1f}")
print(f"E = {plan.energy:.3f} J, E_abs = {plan.energy_abs:.3f} J")
print(f"torques in [{plan.tau.min():.2f}, {plan.tau.max():.2f}] N·m")

# %%
# Track: the closed loop runs entirely in Rust (MPC, 20 steps of 1 ms, Clarabel).
run = br.track(robot, plan, controller=br.MPC(robot))
ex, ey = 1e3 * run.tip_error[-1]
print(f"final tip error ({ex:+.2f}, {ey:+.2f}) mm")
print(f"MPC step median {1e6 * np.median(run.solve_times):.0f} µs")

fine = plan.resample(0.001)
keep(
    plots.stick_diagram(
        robot,
        run.q,
        target=plan.target,
        tip_ref=fine.tip,
        tip_path=run.tip,
        title="Tracking swing (MPC at 1 kHz)",
    ),
    "stick.png",
)

# %%
# The tip follows the plan to within millimetres and ends on the bar.
keep(plots.tip_tracking(run, plan, title="Tip tracking"), "tip_tracking.png")

# %%
# Joint space: the run (solid) against the plan (dashed).
keep(plots.joints(plan, run, title="Joint space: plan vs run"), "joints.png")
