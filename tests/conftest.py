"""Shared fixtures: the paper's robot and its tracking swing, a seeded generator, random
physical chains, a physically exact reference for the trackers, and a headless browser."""

import types
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import brachiation as br

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


@pytest.fixture
def paper() -> br.Robot:
    """The paper's four-link robot (Table I)."""
    return br.Robot.paper()


@pytest.fixture(scope="module")
def swing() -> tuple[br.Robot, br.Plan]:
    """The paper's robot and its tracking swing (CONVENTIONS.md: q0 = [−2.35, 0, −1.55, 0] at
    rest → the bar at (0.8, 0) m, T = 2·T_freefall), planned with the defaults."""
    robot = br.Robot.paper()
    return robot, br.plan(robot, [-2.35, 0.0, -1.55, 0.0], (0.8, 0.0))


@pytest.fixture
def rng() -> np.random.Generator:
    """A generator with a fixed seed, fresh for every test."""
    return np.random.default_rng(20240611)


@pytest.fixture
def make_robot(rng: np.random.Generator) -> Callable[[int], br.Robot]:
    """Factory of random n-link chains: lengths 0.1–0.6 m, masses 0.1–1.5 kg, COM anywhere in
    the middle 80 % of the link, inertia f·m·L² about the COM with f ∈ [0.02, 0.2]."""

    def make(n: int) -> br.Robot:
        lengths = rng.uniform(0.1, 0.6, n)
        masses = rng.uniform(0.1, 1.5, n)
        coms = rng.uniform(0.1, 0.9, n) * lengths
        inertias = rng.uniform(0.02, 0.2, n) * masses * lengths**2
        return br.Robot(lengths, masses, coms, inertias, link_radius=0.02)

    return make


def general_robot(
    rng: np.random.Generator, n: int, *, actuated=None, g: float = 9.81, **kw
) -> br.Robot:
    """A random general chain of ``n`` links (not a rod chain): joint placements
    (x, y, α) with x ∈ [0.15, 0.4] m, |y| ≤ 0.08 m, |α| ≤ 1 rad (joint 1 at the grip, turned by
    its α), COMs off the link axes, armature 0–0.02 kg·m², a tip off the last link's x axis, and
    ``actuated`` joints (default: a random mix with joint 2 passive and joint 1 random, never
    all passive), each with its own torque limit 2–8 N·m."""
    place = np.c_[rng.uniform(0.15, 0.4, n), rng.uniform(-0.08, 0.08, n), rng.uniform(-1, 1, n)]
    place[0, :2] = 0.0
    if actuated is None:
        actuated = rng.uniform(size=n) < 0.6
        actuated[1] = False
        if not actuated.any():
            actuated[-1] = True
    actuated = [bool(a) for a in actuated]
    masses = rng.uniform(0.1, 1.5, n)
    coms = np.c_[rng.uniform(0.0, 0.3, n), rng.uniform(-0.06, 0.06, n)]
    params = {
        "placements": place,
        "tip_offset": [rng.uniform(0.15, 0.4), rng.uniform(-0.08, 0.08)],
        "masses": masses,
        "coms": coms,
        "inertias": rng.uniform(0.05, 0.2, n) * masses * 0.3**2,
        "armature": rng.uniform(0.0, 0.02, n),
        "actuated": actuated,
        "torque_limit": rng.uniform(2.0, 8.0, sum(actuated)),
        "link_radius": 0.02,
        "g": g,
    }
    return br.Robot(**{**params, **kw})


@pytest.fixture
def make_general(rng: np.random.Generator) -> Callable[..., br.Robot]:
    """Factory of random general chains (see :func:`general_robot`)."""

    def make(n: int, **kw) -> br.Robot:
        return general_robot(rng, n, **kw)

    return make


@pytest.fixture(scope="module")
def exact_plan() -> types.SimpleNamespace:
    """A physically exact plan-like object of the paper's robot at 1 ms, 0.6 s: the RK4 states
    under smooth torques from q0 = [−2.35, 0, −1.55, 0] at rest (``t, q, qd, tau``)."""
    robot = br.Robot.paper()
    dt, steps = 1e-3, 600
    t = np.arange(steps + 1) * dt
    tau = np.stack([0.4 * np.sin((2 + j) * t + j) for j in range(3)], axis=1)
    x0 = np.array([-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0])
    xs = br.simulate(robot, x0, tau[:-1], dt)
    return types.SimpleNamespace(t=t, q=xs[:, :4], qd=xs[:, 4:], tau=tau)


@pytest.fixture(scope="module")
def browser():
    """Headless chromium; fails (never skips) when it is missing, since CI installs it."""
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not Path(p).exists()]
    if missing:
        pytest.fail(
            f"browser tests need Debian's chromium and chromium-driver ({', '.join(missing)} "
            "missing): apt-get install -y chromium chromium-driver (.ci/run does this)",
            pytrace=False,
        )
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.fail("browser tests need selenium: pip install -e '.[test]'", pytrace=False)
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--force-device-scale-factor=1",
        "--window-size=1100,1000",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    drv.set_page_load_timeout(30)
    yield drv
    drv.quit()
