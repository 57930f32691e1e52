"""
A ladder of uneven bars
=======================

Beyond the paper: three swings along bars at (0.8, 0), (1.55, 0.05) and (2.3, −0.05) m. Each
swing is planned from the measured end state of the previous one after re-grasping: the chain
is re-rooted at the new bar (``robot.reversed()``), its state mapped so that joint positions and
kinetic energy are unchanged, and the next swing is planned and tracked from there.
"""

import os
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation.experiments.traversal import world_stick

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too


def keep(fig, name):
    if FIGURES:
        fig.savefig(Path(FIGURES) / name)
    return fig


robot = br.Robot.paper()
bars = [(0.8, 0.0), (1.55, 0.05), (2.3, -0.05)]  # m, world frame: the first grip is the origin
traversal = br.ladder(robot, bars=bars, q0=np.array([-2.35, 0.0, -1.55, 0.0]))
for i, (run, plan) in enumerate(zip(traversal, traversal.plans, strict=True)):
    ex, ey = 1e3 * run.tip_error[-1]
    print(f"swing {i + 1}: T = {plan.T:.3f} s, final tip error ({ex:+.2f}, {ey:+.2f}) mm")
print(
    f"{len(traversal)} swings in {traversal.time:.2f} s, E = {traversal.energy:.2f} J, "
    f"E_abs = {traversal.energy_abs:.2f} J"
)

# %%
# All swings in the world frame; each swing has its own colour family.
keep(world_stick(traversal), "ladder.png")

# %%
# A bar out of reach is refused before any motion, with an error naming it.
try:
    br.ladder(robot, bars=[(0.8, 0.0), (3.5, 0.0)], q0=np.array([-2.35, 0.0, -1.55, 0.0]))
except ValueError as e:
    print(f"ValueError: {e}")
