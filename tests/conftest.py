"""Shared fixtures: the paper's robot, a seeded generator, random physical chains, and a
physically exact reference for the trackers."""

import types
from collections.abc import Callable

import numpy as np
import pytest

import brachiation as br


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
