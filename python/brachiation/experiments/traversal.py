"""Beyond the paper: travelling along a ladder of uneven bars (``brachiation ladder``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation.errors import TraversalError
from brachiation.experiments.common import out_dir, run_metrics, write_json
from brachiation.player import write_html
from brachiation.traversal import traverse


def world_stick(traversal, *, title="Ladder traversal"):
    """All swings of a traversal in the world frame (m), each in its own colour family."""
    fig, ax = plots.plt.subplots(figsize=(8.0, 3.8), layout="constrained")
    cmaps = ["Blues", "Reds", "Greens", "Purples", "Oranges"]
    for i, (run, robot, origin) in enumerate(
        zip(traversal, traversal.robots, traversal.origins, strict=True)
    ):
        cmap = plots.plt.get_cmap(cmaps[i % len(cmaps)])
        idx = np.unique(np.linspace(0, len(run.q) - 1, 8).round().astype(int))
        for j, k in enumerate(idx):
            p = robot.joint_positions(run.q[k]) + origin
            ax.plot(p[:, 0], p[:, 1], "-", color=cmap(0.35 + 0.6 * j / (len(idx) - 1)), lw=1.8)
        tip = run.tip + origin
        ax.plot(tip[:, 0], tip[:, 1], color="0.3", lw=0.8)
    plots.draw_bar(ax, (0.0, 0.0), "bar 0")
    for i, b in enumerate(traversal.bars):
        plots.draw_bar(ax, b, f"bar {i + 1}", color="C2")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    return fig


def ladder_experiment(
    robot, bars, q0, out: str | Path, *, quiet: bool = False, **traverse_options
) -> dict:
    """Travels along the ladder as one continuous simulation (:func:`~brachiation.traverse`,
    given ``traverse_options``: ``qd0``, ``controller_factory``, ``dt_plan``, ``method``,
    ``obstacles``, ``margin``, …),
    writes the whole traversal as one world-frame run (``ladder.npz``, grips in
    ``meta["grips"]``), per-swing runs (with their world origin), metrics with every catch,
    a world-frame stick figure and a chained replay page. Raises
    :class:`~brachiation.errors.TraversalError` at a miss (after writing what was done)."""
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    tr = traverse(robot, bars, q0, **traverse_options)
    swings = []
    paths = []
    for i, (run, origin, p) in enumerate(zip(tr, tr.origins, tr.plans, strict=True)):
        m = run_metrics(run)
        m |= {"origin_m": origin, "target_m": p.target, "T_s": p.T, "plan_energy_J": p.energy}
        c = tr.catches[i]
        m["catch"] = c.to_dict()
        swings.append(m)
        caught = (
            f"caught at t = {c.t:.3f} s, {1e3 * c.distance:.1f} mm off at {c.speed:.3f} m/s, "
            f"{1e3 * c.energy_lost:.1f} mJ lost"
            if c.caught
            else f"MISSED: {c.reason}"
        )
        say(f"swing {i + 1}: bar {i} → {i + 1}, T = {p.T:.3f} s, {caught}, E = {run.energy:.3f} J")
        paths.append(
            replace(run, meta={"origin": list(map(float, origin)), "swing": i + 1}).save(
                out / f"swing{i + 1}.npz"
            )
        )
    totals = {"energy_J": tr.energy, "energy_abs_J": tr.energy_abs, "time_s": tr.time}
    totals |= {"completed": tr.completed, "reason": tr.reason}
    tr.run.save(out / "ladder.npz")
    say(
        f"ladder: {sum(c.caught for c in tr.catches)} of {len(tr.bars)} bars caught in one run "
        f"of {tr.time:.3f} s, E = {tr.energy:.3f} J, E_abs = {tr.energy_abs:.3f} J"
    )
    write_json(out / "metrics.json", {"bars": tr.bars, "swings": swings, "total": totals})
    plots.save(world_stick(tr), out / "ladder.png")
    write_html(tr, out / "ladder.html", mode="chain")
    say(f"wrote {out}/metrics.json, ladder.npz, swing*.npz, ladder.png, ladder.html")
    if not tr.completed:
        raise TraversalError(tr.reason, traversal=tr)
    return {"swings": swings, "total": totals}
