"""The paper's robustness experiment (Section V-D): a free 0.4 kg disc stands on the nominal path,
the robot hits it mid-swing and knocks it away; the MPC and the baselines must still reach the bar.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation._core import FreeBody, Obstacle
from brachiation.closedloop import track
from brachiation.config import Scenario
from brachiation.control import TVLQR, OpenLoop, PDFeedforward
from brachiation.errors import ParameterError
from brachiation.experiments.common import out_dir, run_metrics, write_csv, write_json
from brachiation.experiments.tracking import make_mpc, make_plan
from brachiation.planning import Planner
from brachiation.replan import Replanner


def place_body(
    robot, fine_plan, t_hit: float, radius: float, point: int = 3
) -> tuple[float, float]:
    """A disc centre on the planned path of joint ``point`` (index into ``joint_positions``:
    0 is the grip, n the tip) whose first contact with the nominal swing is at ``t_hit`` (s),
    found by bisection over the points of that path."""
    if not 1 <= point <= robot.n:
        raise ParameterError(f"point must be a joint index in [1, {robot.n}], got {point}")
    t, q = fine_plan.t, fine_plan.q
    path = np.array([robot.joint_positions(qk)[point] for qk in q])

    def first_contact(k: int) -> float:
        c = robot.clearance(q, [Obstacle(center=tuple(path[k]), radius=radius)])
        hit = np.flatnonzero(np.asarray(c) <= 0.0)
        return t[hit[0]] if hit.size else np.inf

    lo, hi = int(np.searchsorted(t, t_hit)), len(t) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if first_contact(mid) <= t_hit:
            lo = mid
        else:
            hi = mid
    return float(path[lo, 0]), float(path[lo, 1])


def post_impact_state(
    robot,
    plan,
    fraction: float,
    point: int,
    *,
    radius: float = 0.05,
    mass: float = 0.4,
    after: float = 0.02,
):
    """``(t, q, qd)`` (s, rad, rad/s) ``after`` s past the first contact of a free disc
    (``radius`` m, ``mass`` kg) placed on joint ``point``'s planned path at ``fraction`` of the
    swing, ``plan`` tracked by the MPC alone; ``None`` if the disc is never touched. The states
    a re-planner starts from after a hit (the re-plan benchmark's and the tests')."""
    center = place_body(robot, plan.resample(0.001), fraction * plan.T, radius, point)
    run = track(robot, plan, bodies=[FreeBody(center=center, radius=radius, mass=mass)])
    if not run.contacts:
        return None
    k = round((run.contacts[0].t + after) / run.dt)
    return float(run.t[k]), run.q[k], run.qd[k]


def robustness(
    sc: Scenario,
    out: str | Path,
    *,
    t_hit: float = 0.62,
    mass: float = 0.4,
    radius: float = 0.05,
    point: int = 3,
    latency: float | None = None,
    quiet: bool = False,
) -> dict:
    """Places a free disc on the nominal path of joint ``point`` (default 3: the elbow of the
    swinging arm) so that the swing hits it at ``t_hit``, then tracks with every controller.
    ``point = n`` puts it on the tip path (the hardest hit: the tip moves fastest). The row
    "MPC + re-planning" re-plans inside the loop (:class:`~brachiation.Replanner`, its
    ``latency``: ``None`` for the measured solve times); its final error is taken at the end of
    the last plan."""
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    p = make_plan(sc)
    fine = p.resample(0.001)
    if not 0.0 < t_hit < p.T:
        raise ParameterError(f"t_hit = {t_hit} s must lie inside the swing (0, {p.T:.3f}) s")
    center = place_body(sc.robot, fine, t_hit, radius, point)
    say(f"free disc ({mass} kg, r = {radius} m) placed at ({center[0]:.3f}, {center[1]:.3f}) m")
    replanner = Replanner(
        Planner(sc.robot, obstacles=sc.obstacles, margin=sc.margin, method=sc.method),
        sc.target,
        latency=latency,
        settings=sc.monitor,
    )
    controllers = {
        "MPC": make_mpc(sc),
        "MPC + re-planning": make_mpc(sc),
        "TVLQR": TVLQR(sc.robot, p, settings=sc.tvlqr),
        "PD + feedforward": PDFeedforward(sc.robot),
        "open loop": OpenLoop(),
    }
    runs, rows = {}, []
    for name, ctrl in controllers.items():
        body = FreeBody(center=center, radius=radius, mass=mass)
        rp = replanner if name.endswith("re-planning") else None
        run = track(sc.robot, p, controller=ctrl, dt=0.001, bodies=[body], replan=rp)
        runs[name] = run
        m = run_metrics(run)
        hits = [c.t for c in run.contacts]
        err = float(np.linalg.norm(run.tip_error[-1]))
        rows.append(
            {
                "controller": name,
                "first_contact_s": min(hits) if hits else float("nan"),
                "contacts": len(hits),
                "final_tip_error_mm": 1e3 * err,
                "max_tip_error_mm": 1e3 * m["max_tip_error_m"],
                "success": err < 0.02,
                "energy_J": m["energy_J"],
                "energy_abs_J": m["energy_abs_J"],
                "body_speed_after_m_s": float(np.linalg.norm(run.bodies[0].velocity[-1])),
                "replans": len(run.replans),
                "t_end_s": float(run.t[-1]),
            }
        )
        tag = name.split()[0].lower() + ("_replan" if rp is not None else "")
        run.save(out / f"run_{tag}.npz")
        r = rows[-1]
        say(
            f"{name:>16}: first contact {r['first_contact_s']:.3f} s, final tip error "
            f"{r['final_tip_error_mm']:.1f} mm, max {r['max_tip_error_mm']:.1f} mm, "
            f"disc leaves at {r['body_speed_after_m_s']:.2f} m/s"
        )
    write_csv(out / "robustness.csv", rows, list(rows[0]))
    fig = plots.tip_error_comparison(runs, t_hit=t_hit, title="Hit by a free 0.4 kg disc")
    plots.save(fig, out / "tip_error.png")
    mpc_run = runs["MPC"]
    fig = plots.stick_diagram(
        sc.robot,
        mpc_run.q,
        target=sc.target,
        tip_ref=fine.tip,
        tip_path=mpc_run.tip,
        title="MPC through the hit (disc: start, path, end)",
    )
    ax = fig.axes[0]
    b = mpc_run.bodies[0]
    ax.plot(b.position[:, 0], b.position[:, 1], color="C4", lw=1, ls=":", label="disc path")
    for k in (0, -1):
        ax.add_patch(
            plots.Circle(tuple(b.position[k]), radius, color="C4", alpha=0.55 if k == 0 else 0.3)
        )
    plots.save(fig, out / "stick_mpc.png")
    result = {"body_center": center, "t_hit_s": t_hit, "point": point, "controllers": rows}
    write_json(out / "metrics.json", result)
    return result
