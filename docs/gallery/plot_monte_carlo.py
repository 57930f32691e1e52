"""
Robustness in numbers
=====================

A seeded Monte-Carlo study of the trackers on the paper's swing: model mismatch (masses and
COMs × U[0.9, 1.1] per link), sensor noise (2 mrad, 20 mrad/s), a one-step measurement delay,
a push of up to 50 N for 10 ms at T/2, and all of them together. A trial succeeds when the
final tip error is below 2 cm in x and y.

This page runs the study of ``examples/monte_carlo.py`` — the same disturbances, seeds and
controllers — with 4 trials per scenario instead of 50 (``BRACHIATION_FULL=1``: 50);
:doc:`/results` shows the full study's numbers.
"""

import importlib.util
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import brachiation as br

FIGURES = os.environ.get("BRACHIATION_FIGURES")  # set: write the figures there as PNG too
TRIALS = 50 if os.environ.get("BRACHIATION_FULL") == "1" else 4

# The study's own code, loaded from the repository's examples/ folder (sphinx-gallery runs this
# script in docs/gallery/ without setting __file__).
here = Path(globals().get("__file__", "plot_monte_carlo.py")).resolve().parent
path = here.parents[1] / "examples" / "monte_carlo.py"
spec = importlib.util.spec_from_file_location("monte_carlo", path)
mc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mc)

# %%
# Every controller sees the same draws (plant, push, noise seed) in every trial.
robot = br.Robot.paper()
plan = br.plan(robot, mc.Q0, mc.TARGET)
scenarios = ("nominal", "mismatch", "noise", "delay", "push", "all")
errors = {}
for name, make in mc.controllers(robot, plan).items():
    for scenario in scenarios:
        trials = 1 if scenario == "nominal" else TRIALS
        err = []
        for trial in range(trials):
            kw = mc.track_kwargs(scenario, robot, plan, seed=0, trial=trial)
            run = br.track(robot, plan, controller=make(), **kw)
            err.append(np.abs(run.tip_error[-1]).max())
        errors[name, scenario] = np.array(err)
    rates = [np.mean(errors[name, s] < mc.SUCCESS) for s in scenarios]
    cells = [f"{s} {100 * r:3.0f} %" for s, r in zip(scenarios, rates, strict=True)]
    print(f"{name:>16}: " + "  ".join(cells))

# %%
# Final tip error of every trial (log scale); the dashed line is the 2 cm success threshold.
fig, ax = plt.subplots(figsize=(8.0, 3.8), layout="constrained")
names = list(mc.controllers(robot, plan))
for i, name in enumerate(names):
    for j, scenario in enumerate(scenarios):
        e = 1e3 * errors[name, scenario]
        x = j + (i - (len(names) - 1) / 2) * 0.8 / len(names) + np.zeros_like(e)
        ax.semilogy(
            x, np.maximum(e, 1e-2), "o", ms=3.5, color=f"C{i}", label=name if j == 0 else None
        )
ax.axhline(1e3 * mc.SUCCESS, color="0.4", ls="--", lw=0.8)
ax.set_xticks(range(len(scenarios)), scenarios)
ax.set_ylabel("final tip error, max of |x|, |y| [mm]")
ax.legend(fontsize=8, ncol=4, loc="upper left")
ax.set_title(f"Monte-Carlo, {TRIALS} trials per disturbed scenario")
if FIGURES:
    fig.savefig(Path(FIGURES) / "monte_carlo.png")
