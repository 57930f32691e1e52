"""
The arm-length study
====================

The paper's parameter study (Section V-A): the energy of the optimal swing over the arm-length
ratio r2 = L1/(L1 + L2) (each arm 0.71 m) and the swing time T = ``T*(r2)`` + dT around
``T*`` = 2·T_freefall, from the straight-arm pose with the tip at (−1, 0) m to the bar at (1, 0) m.

Each r2 is planned as a warm-started chain over dT, as ``brachiation sweep`` plans it. The
site runs a reduced 3 × 3 grid; ``BRACHIATION_FULL=1`` runs the paper's 5 × 5 grid (a few
minutes in one process), whose numbers, from ``brachiation sweep``, are on :doc:`/results`.
"""

import os
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation.experiments.sweep import DEFAULT_DT, DEFAULT_R2, solve_chain, t_star

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too
FULL = os.environ.get("BRACHIATION_FULL") == "1"


def keep(fig, name):
    if FIGURES:
        fig.savefig(Path(FIGURES) / name)
    return fig


r2s, dTs = (DEFAULT_R2, DEFAULT_DT) if FULL else ((0.2, 0.5, 0.8), (-0.25, 0.0, 0.25))
rows = [row for r2 in r2s for row in solve_chain(r2, dTs)]
for row in rows:
    state = f"E = {row['energy_J']:+.2f} J, E_abs = {row['energy_abs_J']:.2f} J"
    print(
        f"r2 = {row['r2']:.2f}, dT = {row['dT_s']:+.2f} s: {state if row['success'] else 'no plan'}"
    )

# %%
# The least energy of every row is at dT = 0, i.e. near ``T*``, as the paper finds.
grid = {(row["r2"], row["dT_s"]): row for row in rows}
E = np.array([[grid[r, d]["energy_J"] for d in dTs] for r in r2s])
E_abs = np.array([[grid[r, d]["energy_abs_J"] for d in dTs] for r in r2s])
r2, dT = np.array(r2s), np.array(dTs)
keep(plots.energy_heatmap(r2, dT, E, title="Net actuator work E (paper's measure)"), "heatmap.png")

# %%
# The absolute work, what motors without regeneration spend: here the *longest* lower arm
# (r2 = 0.8) is the cheapest, against the paper's third conclusion.
keep(
    plots.energy_heatmap(r2, dT, E_abs, title="Absolute actuator work E_abs", label="E_abs [J]"),
    "heatmap_abs.png",
)

# %%
# ``T*`` is least at r2 = 0.5: it does not grow monotonically with the lower arm.
keep(plots.freefall_vs_ratio(r2, np.array([t_star(r) for r in r2s])), "t_star.png")
