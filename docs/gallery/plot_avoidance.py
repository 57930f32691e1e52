"""
Avoiding an obstacle
====================

The paper's obstacle experiment (Section V-C): a disc of radius 0.1 m at (0.55, −0.2) m lies on
the way to the bar at (0.5, 0) m. Planned without the constraint, the swing goes through it;
with it, every link keeps ``radius + link_radius + margin`` from the centre, checked again by
parry on the 1 ms trajectory. Both plans are tracked by the MPC.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import brachiation as br
from brachiation import plots

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too


def keep(fig, name):
    if FIGURES:
        fig.savefig(Path(FIGURES) / name)
    return fig


robot = br.Robot.paper()
q0 = np.array([-2.35, 0.0, -1.55, 0.0])
target = (0.5, 0.0)
disc = br.Obstacle(center=(0.55, -0.2), radius=0.1)

# %%
# One planner per obstacle set (the NLP is built once per planner); each plan is tracked.
runs, plans, clearances = {}, {}, {}
for name, obstacles in (("without avoidance", []), ("with avoidance", [disc])):
    plan = br.Planner(robot, obstacles=obstacles).solve(q0, target)
    run = br.track(robot, plan, controller=br.MPC(robot))
    c_plan = robot.clearance(plan.resample(0.001).q, [disc])
    c_run = robot.clearance(run.q, [disc])
    runs[name], plans[name], clearances[name] = run, plan, c_run
    print(
        f"{name}: cost {plan.cost:.0f}, E_abs {plan.energy_abs:.2f} J, least clearance "
        f"plan {1e3 * c_plan.min():+.1f} mm, run {1e3 * c_run.min():+.1f} mm"
    )

# %%
# Without the constraint the links sweep through the disc; with it the arm near the grip folds
# while the swinging arm stretches around the disc late in the swing.
fig, axes = plt.subplots(1, 2, figsize=(12.8, 4.2), layout="constrained")
for ax, (name, run) in zip(axes, runs.items(), strict=True):
    plots.stick_diagram(
        robot,
        run.q,
        ax=ax,
        target=target,
        obstacles=[disc],
        tip_ref=plans[name].resample(0.001).tip,
        tip_path=run.tip,
        title=f"Obstacle scenario, {name}",
    )
keep(fig, "avoid.png")

# %%
# Clearance between the links and the disc over the tracked runs (negative: inside it).
keep(
    plots.clearance(
        run.t,
        {f"{k} (run)": v for k, v in clearances.items()},
        margin=0.01,
        title="Clearance between links and obstacle",
    ),
    "clearance.png",
)
