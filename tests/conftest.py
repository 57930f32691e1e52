"""Shared fixtures: the paper's robot, a seeded generator, random physical chains, a
physically exact reference for the trackers, and a headless browser."""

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
