"""A three-bar ladder as one continuous simulation: three catches in one run."""

import itertools

import numpy as np
import pytest

import brachiation as br
from brachiation.traversal import regrasp_state

Q0 = [-2.35, 0.0, -1.55, 0.0]
BARS = [(0.8, 0.0), (1.55, 0.05), (2.3, -0.05)]


@pytest.fixture(scope="module")
def trav():
    return br.traverse(br.Robot.paper(), bars=BARS, q0=Q0)


def test_three_catches_in_one_run(trav):
    assert trav.completed and trav.reason is None
    assert len(trav.catches) == 3 and all(c.caught for c in trav.catches)
    run = trav.run
    assert isinstance(run, br.Run) and run.status == "ok"
    dt = np.diff(run.t)
    np.testing.assert_allclose(dt, 1e-3, atol=1e-12)  # one clock, no repeated sample
    assert run.q.shape == (run.t.size, 4) and run.tau.shape == (run.t.size - 1, 3)
    for c, bar in zip(trav.catches, BARS, strict=True):
        assert c.speed <= 0.2 and c.distance <= 0.02 and c.energy_lost >= 0.0
        # From the catch to the release the tip stays on the bar (world frame).
        grip = next(g for g in run.meta["grips"] if g["t0"] <= c.t <= g["t1"])
        hang = (run.t >= c.t) & (run.t <= grip["t1"])
        assert hang.sum() > 250
        assert np.linalg.norm(run.tip[hang] - bar, axis=1).max() < 1e-3
    assert [g["reversed"] for g in run.meta["grips"]] == [False, True, False]
    assert run.energy == pytest.approx(sum(r.energy for r in trav))


def test_each_swing_starts_from_the_state_at_the_release(trav):
    for a, b in itertools.pairwise(trav):
        q, qd = regrasp_state(a.q[-1], a.qd[-1])
        np.testing.assert_allclose(b.q[0], q, atol=1e-12)
        np.testing.assert_allclose(b.qd[0], qd, atol=1e-12)
        assert np.abs(a.qd[-1]).max() < 0.05  # the hold law has brought the chain to rest


def test_a_miss_stops_the_traversal_with_the_reason():
    robot = br.Robot.paper()
    tr = br.traverse(robot, bars=BARS[:2], q0=Q0, capture_speed=1e-4)
    assert not tr.completed and len(tr.catches) == 1 and not tr.catches[0].caught
    assert tr.reason.startswith("swing 0 missed bar 0: the tip was within 20 mm")
    assert tr.run.t.size == tr[0].t.size
    with pytest.raises(br.TraversalError, match="swing 0 missed bar 0"):
        br.ladder(robot, bars=BARS[:2], q0=Q0, capture_speed=1e-4)


def test_world_run_round_trips(trav, tmp_path):
    back = br.Run.load(trav.run.save(tmp_path / "ladder.npz"))
    np.testing.assert_array_equal(back.tip, trav.run.tip)
    assert back.meta["grips"] == trav.run.meta["grips"]
    assert back.grasp == trav.catches[-1]


def test_hang_must_be_non_negative():
    with pytest.raises(br.ParameterError, match="`hang`"):
        br.traverse(br.Robot.paper(), bars=BARS[:1], q0=Q0, hang=-1.0)


def test_the_player_shows_the_world_run_as_swings_with_changing_grips(trav, tmp_path):
    from brachiation.player import page_data

    path = trav.run.save(tmp_path / "ladder.npz")
    doc = page_data(path)
    assert doc["mode"] == "chain" and len(doc["runs"]) == 3
    assert [r["origin"] for r in doc["runs"]] == [[0.0, 0.0], [0.8, 0.0], [1.55, 0.05]]
    chained = page_data(trav, mode="chain")
    for a, b in zip(doc["runs"], chained["runs"], strict=True):
        assert a["lengths"] == b["lengths"] and a["origin"] == b["origin"]
