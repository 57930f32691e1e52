"""Ladder traversal: plan, track, re-grasp, repeat — on uneven bars."""

import numpy as np
import pytest

import brachiation as br
from brachiation.traversal import regrasp_state

Q0 = [-2.35, 0.0, -1.55, 0.0]


@pytest.fixture(scope="module")
def traversal():
    return br.ladder(br.Robot.paper(), bars=[(0.8, 0.0), (1.5, 0.06)], q0=Q0)


def test_every_swing_reaches_its_bar(traversal):
    assert len(traversal) == 2
    for run in traversal:
        assert np.abs(run.tip_error[-1]).max() < 5e-3
        assert np.abs(run.tau).max() <= 5.0 + 1e-9
    assert traversal.time == pytest.approx(sum(r.t[-1] for r in traversal))
    assert traversal.energy == pytest.approx(sum(r.energy for r in traversal))


def test_swings_chain_physically(traversal):
    """Each swing starts from the measured end state of the previous one, re-rooted."""
    first, second = traversal[0], traversal[1]
    q, qd = regrasp_state(first.q[-1], first.qd[-1])
    np.testing.assert_allclose(second.q[0], q, atol=1e-12)
    np.testing.assert_allclose(second.qd[0], qd, atol=1e-12)
    assert traversal.robots[1] == traversal.robots[0].reversed()
    # The second swing's tip ends on the second bar in the world frame.
    world_tip = second.tip[-1] + traversal.origins[1]
    np.testing.assert_allclose(world_tip, (1.5, 0.06), atol=5e-3)


def test_unreachable_bar_refused_before_motion():
    with pytest.raises(ValueError, match=r"bar 1 .*out of reach"):
        br.ladder(br.Robot.paper(), bars=[(0.8, 0.0), (2.5, 0.0)], q0=Q0)


def test_bad_bars():
    with pytest.raises(ValueError, match="bars"):
        br.ladder(br.Robot.paper(), bars=[0.8, 0.0], q0=Q0)
    with pytest.raises(ValueError, match="NaN"):
        br.ladder(br.Robot.paper(), bars=[(np.nan, 0.0)], q0=Q0)
