"""Regenerates docs/example_run.html and docs/player.png (the README's player example).

The paper's tracking swing (q0 = [−2.35, 0, −1.55, 0] → bar at (0.8, 0) m) is planned, then
tracked on the 1 kHz RK4 plant by the MPC and by two baselines (PD + feedforward, open loop);
the page overlays the three. Run from the repository root: ``python docs/make_player_example.py``
(the screenshot needs Debian's chromium).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import brachiation as br
from brachiation.closedloop import track
from brachiation.control import MPC, OpenLoop, PDFeedforward
from brachiation.planning import plan
from brachiation.player import write_html

DOCS = Path(__file__).resolve().parent


def main() -> None:
    robot = br.Robot.paper()
    p = plan(robot, [-2.35, 0.0, -1.55, 0.0], [0.8, 0.0])
    controllers = {
        "MPC": MPC(robot),
        "PD + feedforward": PDFeedforward(robot),
        "open loop": OpenLoop(),
    }
    runs = [track(robot, p, controller=c) for c in controllers.values()]
    for name, run in zip(controllers, runs, strict=True):
        print(f"{name}: {run}")
    page = write_html(
        runs,
        DOCS / "example_run.html",
        labels=list(controllers),
        robots=[robot] * len(runs),
        targets=[p.target] * len(runs),
        max_frames=400,
        title="The paper's swing to the bar at (0.8, 0) m: MPC against two baselines",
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
            "--window-size=1000,930",
            f"--screenshot={DOCS / 'player.png'}",
            page.as_uri() + "#t=0.9",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    print(f"wrote {DOCS / 'player.png'}")


if __name__ == "__main__":
    main()
