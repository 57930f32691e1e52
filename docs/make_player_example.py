"""Regenerates docs/example_run.html and docs/player.png (the README's player example).

The paper's tracking swing (q0 = [−2.35, 0, −1.55, 0] → bar at (0.8, 0)) is planned, then run
on the 1 kHz RK4 plant twice: open loop (the planned torques alone) and with a joint-space PD
on the actuated joints on top of them. Run from the repository root:
``python docs/make_player_example.py`` (needs chromium for the screenshot).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
from brachiation._core import simulate

import brachiation as br
from brachiation.io import SavedRun
from brachiation.plan import plan
from brachiation.player import write_html

DOCS = Path(__file__).resolve().parent
KP, KD = 60.0, 4.0  # N·m/rad, N·m·s/rad on joints 2…n


def closed_loop(p, fine, pd: bool) -> SavedRun:
    robot = p.robot
    n, dt = robot.n, fine.dt
    k = len(fine.t) - 1
    x = np.zeros((k + 1, 2 * n))
    x[0] = np.r_[fine.q[0], fine.qd[0]]
    tau = np.zeros((k, n - 1))
    for i in range(k):
        u = fine.tau[i].copy()
        if pd:
            u += KP * (fine.q[i, 1:] - x[i, 1:n]) + KD * (fine.qd[i, 1:] - x[i, n + 1 :])
        tau[i] = np.clip(u, -robot.torque_limit, robot.torque_limit)
        x[i + 1] = simulate(robot, x[i], tau[i][None], dt)[-1]
    q, qd = x[:, :n], x[:, n:]
    tip = np.array([robot.tip(qi) for qi in q])
    ref = np.array([robot.tip(qi) for qi in fine.q])
    work = np.sum(tau * np.diff(q[:, 1:], axis=0))
    return SavedRun(
        t=fine.t,
        q=q,
        qd=qd,
        tau=tau,
        tip=tip,
        tip_error=tip - ref,
        solve_times=np.zeros(k),
        robot=robot,
        energy=float(work),
        energy_abs=float(np.sum(np.abs(tau * np.diff(q[:, 1:], axis=0)))),
        qp_failures=0,
        status="completed",
        target=tuple(p.target),
    )


def main() -> None:
    p = plan(br.Robot.paper(), [-2.35, 0.0, -1.55, 0.0], [0.8, 0.0])
    fine = p.resample(0.001)
    runs = [closed_loop(p, fine, pd=True), closed_loop(p, fine, pd=False)]
    page = write_html(
        runs,
        DOCS / "example_run.html",
        labels=["PD + feedforward", "open loop"],
        max_frames=400,
        title="Paper swing to the bar at (0.8, 0) m: PD + feedforward against open loop",
    )
    print(f"wrote {page} ({page.stat().st_size / 1024:.0f} kB)")
    # the screenshot shows mid-swing (the page reads #t=SECONDS)
    subprocess.run(
        [
            "chromium",
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--window-size=1000,900",
            f"--screenshot={DOCS / 'player.png'}",
            page.as_uri() + "#t=0.6",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    print(f"wrote {DOCS / 'player.png'}")


if __name__ == "__main__":
    main()
