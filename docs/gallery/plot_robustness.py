"""
Hit by a free disc
==================

The paper's robustness experiment (Section V-D): a free 0.4 kg disc (radius 5 cm, floating)
stands on the planned path of the swinging arm's elbow, placed so that the nominal swing first
touches it at 0.62 s. Contacts are impulses (restitution 0.5, friction 0.3) acting on both
bodies. The MPC, TVLQR, PD + feedforward and open loop each track the same plan through the hit.
"""

import os
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation import plots
from brachiation.experiments.robustness import place_body

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too


def keep(fig, name):
    if FIGURES:
        fig.savefig(Path(FIGURES) / name)
    return fig


robot = br.Robot.paper()
plan = br.plan(robot, np.array([-2.35, 0.0, -1.55, 0.0]), target=(0.8, 0.0))
center = place_body(robot, plan.resample(0.001), t_hit=0.62, radius=0.05, point=3)
print(f"disc placed at ({center[0]:.3f}, {center[1]:.3f}) m")

# %%
# The same plan and the same disc for every controller.
controllers = {
    "MPC": br.MPC(robot),
    "TVLQR": br.TVLQR(robot, plan),
    "PD + feedforward": br.PDFeedforward(robot),
    "open loop": br.OpenLoop(),
}
runs = {}
for name, controller in controllers.items():
    disc = br.FreeBody(center=center, radius=0.05, mass=0.4)
    run = br.track(robot, plan, controller=controller, bodies=[disc])
    runs[name] = run
    err = 1e3 * np.linalg.norm(run.tip_error[-1])
    speed = np.linalg.norm(run.bodies[0].velocity[-1])
    print(
        f"{name:>16}: first contact {run.contacts[0].t:.3f} s, final tip error {err:6.1f} mm, "
        f"disc leaves at {speed:.2f} m/s"
    )

# %%
# Only the MPC, which weighs the tip, brings it back under 2 cm by the end of the swing.
keep(
    plots.tip_error_comparison(runs, t_hit=0.62, title="Hit by a free 0.4 kg disc"),
    "robustness.png",
)
