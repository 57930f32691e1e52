"""br.Log: readers (CSV, npz, Run), the checks that name the column and row, resampling,
segments and the Savitzky–Golay derivatives."""

import csv
import math
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brachiation as br
from brachiation.logs import window_samples

DT = 0.001


def swing_log(k=600, n=4, seed=0):
    """A smooth synthetic log: sines per joint, torques on joints 2…n."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(k)
    w = rng.uniform(2, 6, n)
    q = 0.4 * np.sin(np.outer(t, w) + rng.uniform(0, 1, n))
    q[:, 0] -= 1.5
    tau = rng.normal(0, 0.3, (k, n - 1))
    return br.Log(t=t, q=q, tau=tau)


@pytest.fixture
def paper_run(exact_plan):
    """The arrays of a Run (K + 1 states, K torques held over their steps)."""
    p = exact_plan
    return types.SimpleNamespace(t=p.t, q=p.q, qd=p.qd, tau=p.tau[:-1])


def write_csv(path, log, *, qcols=None, taucols=None, time="time", mutate=None):
    qcols = qcols or [f"pos{i + 1}" for i in range(log.n)]
    taucols = taucols or [f"tau{j + 2}" for j in range(log.tau.shape[1])]
    data = zip(log.t, log.q, log.tau, strict=True)
    rows = [[repr(float(x)) for x in (t, *q, *u)] for t, q, u in data]
    if mutate:
        mutate(rows)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([time, *qcols, "unused", *taucols])
        for r in rows:
            w.writerow([r[0], *r[1 : 1 + log.n], "x", *r[1 + log.n :]])
    return qcols, taucols


def read(path, log, **kw):
    qcols = kw.pop("q", [f"pos{i + 1}" for i in range(log.n)])
    taucols = kw.pop("tau", [f"tau{j + 2}" for j in range(log.tau.shape[1])])
    return br.Log.from_csv(path, time=kw.pop("time", "time"), q=qcols, tau=taucols, **kw)


def test_csv_round_trip_reads_the_named_columns_in_their_order(tmp_path):
    log = swing_log()
    qcols = ["shoulder", "elbow", "wrist", "hand"]
    write_csv(tmp_path / "a.csv", log, qcols=qcols, taucols=["e_tau", "w_tau", "h_tau"])
    # Columns named out of file order are read in the order given.
    got = br.Log.from_csv(tmp_path / "a.csv", time="time", q=qcols, tau=["e_tau", "w_tau", "h_tau"])
    np.testing.assert_array_equal(got.q, log.q)
    np.testing.assert_array_equal(got.tau, log.tau)
    np.testing.assert_array_equal(got.t, log.t)
    assert got.names == tuple(qcols) and got.qd is None
    swapped = br.Log.from_csv(
        tmp_path / "a.csv", time="time", q=qcols[::-1], tau=["e_tau", "w_tau", "h_tau"]
    )
    np.testing.assert_array_equal(swapped.q, log.q[:, ::-1])


def test_npz_round_trip_and_foreign_npz(tmp_path):
    log = swing_log()
    log.qd = np.gradient(log.q, DT, axis=0)
    back = br.Log.from_npz(log.to_npz(tmp_path / "log.npz"))
    for a in ("t", "q", "qd", "tau"):
        np.testing.assert_array_equal(getattr(back, a), getattr(log, a))
    assert back.names == log.names
    np.savez(tmp_path / "mine.npz", time=log.t, pos=log.q, torque=log.tau)
    other = br.Log.from_npz(tmp_path / "mine.npz", time="time", q="pos", tau="torque")
    np.testing.assert_array_equal(other.q, log.q)
    with pytest.raises(br.LogError, match="no array `tau`"):
        br.Log.from_npz(tmp_path / "mine.npz", time="time", q="pos")
    np.savez(tmp_path / "obj.npz", t=np.array([object()] * 3), q=log.q, tau=log.tau)
    with pytest.raises(br.LogError, match="not a readable"):
        br.Log.from_npz(tmp_path / "obj.npz")


def test_from_run_drops_the_final_state_that_has_no_torque(paper_run):
    log = br.Log.from_run(paper_run)
    k = len(paper_run.tau)
    assert len(log) == k and log.n == 4 and log.tau.shape == (k, 3)
    np.testing.assert_array_equal(log.q, paper_run.q[:k])
    np.testing.assert_array_equal(log.qd, paper_run.qd[:k])
    with pytest.raises(br.LogError, match="needs a Run"):
        br.Log.from_run(object())


def test_non_monotonic_time_names_the_row(tmp_path):
    log = swing_log()

    def swap(rows):
        rows[100][0], rows[101][0] = rows[101][0], rows[100][0]

    write_csv(tmp_path / "a.csv", log, mutate=swap)
    with pytest.raises(br.LogError, match=r"`time` is not strictly increasing at row 102") as e:
        read(tmp_path / "a.csv", log)
    assert e.value.column == "time" and e.value.row == 102  # data index 101
    assert "a.csv" in str(e.value)
    # Arrays count rows from 0.
    t = log.t.copy()
    t[50] = t[49]
    with pytest.raises(br.LogError, match="at row 50"):
        br.Log(t=t, q=log.q, tau=log.tau)


def test_nan_run_names_the_column_and_rows(tmp_path):
    log = swing_log()

    def blank(rows):
        for r in range(200, 205):
            rows[r][3] = ""  # pos3: an empty cell reads as NaN

    write_csv(tmp_path / "a.csv", log, mutate=blank)
    with pytest.raises(br.LogError, match=r"column `pos3` has a run of 5 .* rows 201–205") as e:
        read(tmp_path / "a.csv", log)
    assert e.value.column == "pos3" and e.value.row == 201
    tau = log.tau.copy()
    tau[7, 1] = np.inf
    with pytest.raises(br.LogError, match=r"tau\[:, 1\]` has a run of 1 .* row 7"):
        br.Log(t=log.t, q=log.q, tau=tau)


def test_non_numeric_cell_and_missing_column(tmp_path):
    log = swing_log()

    def word(rows):
        rows[9][5] = "n/a"  # tau2

    write_csv(tmp_path / "a.csv", log, mutate=word)
    with pytest.raises(br.LogError, match=r"column `tau2` row 10: 'n/a' is not a number"):
        read(tmp_path / "a.csv", log)
    with pytest.raises(br.LogError, match=r"no column `pos9` \(for `q`\)") as e:
        read(tmp_path / "a.csv", log, q=["pos1", "pos2", "pos3", "pos9"])
    assert e.value.column == "pos9"
    with pytest.raises(br.LogError, match="file not found"):
        read(tmp_path / "nope.csv", log)


def test_columns_that_do_not_match_the_robot_are_named(tmp_path):
    log = swing_log()
    write_csv(tmp_path / "a.csv", log)
    got = read(tmp_path / "a.csv", log)
    robot = br.Robot.paper()
    assert got.check(robot) is got
    three = read(tmp_path / "a.csv", log, q=["pos1", "pos2", "pos3"], tau=["tau2", "tau3"])
    with pytest.raises(br.LogError, match=r"3 position columns \['pos1', 'pos2', 'pos3'\].*4 jo"):
        three.check(robot)
    # A torque column for the passive grip: four torques for three motors.
    four = read(tmp_path / "a.csv", log, tau=["tau2", "tau3", "tau4", "pos1"])
    with pytest.raises(br.LogError, match=r"4 torque columns .* 3 actuated joints \(joints \[2"):
        four.check(robot)
    with pytest.raises(br.LogError, match="at least 2 joints"):
        br.Log(t=log.t, q=log.q[:, :1], tau=log.tau)


def test_degrees_are_refused_by_column():
    log = swing_log()
    with pytest.raises(br.LogError, match=r"column `q\[:, 2\]` reaches .* looks like degrees"):
        br.Log(t=log.t, q=np.c_[log.q[:, :2], np.rad2deg(log.q[:, 2:])], tau=log.tau)
    # A slow joint in degrees: small values, but a range beyond a full turn.
    q = log.q.copy()
    q[:, 1] = np.linspace(-5.0, 5.0, len(q))  # ±5 "rad" = ±286°: a ±5° sweep in degrees
    with pytest.raises(br.LogError, match="q\\[:, 1\\]"):
        br.Log(t=log.t, q=q, tau=log.tau)
    # A joint that really turns: the check can be switched off.
    assert br.Log(t=log.t, q=q, tau=log.tau, check_degrees=False).n == 4
    # A real swing's q1 (−2.35 rad … −0.8 rad) passes.
    ok = np.c_[np.linspace(-2.35, -0.8, len(q)), log.q[:, 1:]]
    assert br.Log(t=log.t, q=ok, tau=log.tau).n == 4


def test_wrong_shapes_are_named():
    log = swing_log()
    with pytest.raises(br.LogError, match=r"`q` has 599 rows but `t` has 600"):
        br.Log(t=log.t, q=log.q[1:], tau=log.tau)
    with pytest.raises(br.LogError, match=r"`q` must have shape \(K, columns\)"):
        br.Log(t=log.t, q=log.q[:, 0], tau=log.tau)
    with pytest.raises(br.LogError, match=r"`qd` has 3 columns but `q` has 4"):
        br.Log(t=log.t, q=log.q, qd=log.q[:, :3], tau=log.tau)
    with pytest.raises(br.LogError, match="at least 2 samples"):
        br.Log(t=log.t[:1], q=log.q[:1], tau=log.tau[:1])
    assert issubclass(br.LogError, br.FileFormatError) and issubclass(br.LogError, ValueError)


def test_resample_interpolates_positions_and_holds_torques():
    t = np.array([0.0, 0.004, 0.01, 0.02])
    q = np.c_[[0.0, 0.4, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0]]
    tau = np.array([[1.0], [2.0], [3.0], [4.0]])
    r = br.Log(t=t, q=q, tau=tau).resample(0.002)
    np.testing.assert_allclose(r.t, 0.002 * np.arange(11), atol=1e-15)
    np.testing.assert_allclose(r.q[:, 0], 100 * r.t, atol=1e-12)  # q = 100·t throughout
    np.testing.assert_array_equal(r.tau[:, 0], [1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 4])
    assert r.dt() == pytest.approx(0.002)
    with pytest.raises(br.LogError, match=r"not uniformly sampled: step 0\.01 s at row 3"):
        br.Log(t=t, q=q, tau=tau).dt()


def test_segments_cut_at_times_gaps_and_catches():
    log = swing_log(k=1000)
    parts = log.segments([0.2, 0.5])
    assert [len(p) for p in parts] == [200, 300, 500]
    assert parts[1].t[0] == pytest.approx(0.2)
    # A recording pause and a re-rooting jump (q1 jumps by π at a catch).
    t = log.t.copy()
    t[600:] += 1.0
    q = log.q.copy()
    q[300:, 0] += math.pi / 2
    cut = br.Log(t=t, q=q, tau=log.tau).segments()
    assert [len(p) for p in cut] == [300, 300, 400]


def test_derivatives_of_a_sine_are_accurate_and_have_no_lag():
    t = DT * np.arange(2000)
    w = 2 * np.pi * 1.5
    q = np.c_[np.sin(w * t), 0.5 * np.cos(w * t)]
    log = br.Log(t=t, q=q, tau=np.zeros((len(t), 1)))
    _, qd, qdd = log.derivatives(window=0.05, order=3)
    inner = slice(100, -100)
    np.testing.assert_allclose(qd[inner, 0], w * np.cos(w * t[inner]), atol=2e-3 * w)
    np.testing.assert_allclose(qdd[inner, 0], -(w**2) * np.sin(w * t[inner]), atol=0.02 * w**2)
    # No lag: the estimate's best-matching shift against the true speed is zero samples.
    true = w * np.cos(w * t)
    shifts = range(-10, 11)
    err = [np.abs(np.roll(qd[:, 0], s)[inner] - true[inner]).mean() for s in shifts]
    assert list(shifts)[int(np.argmin(err))] == 0
    assert window_samples(0.05, DT, 3) == 51 and window_samples(0.0, DT, 3) == 5
    with pytest.raises(br.LogError, match="order"):
        log.derivatives(order=1)
    with pytest.raises(br.LogError, match="longer than the log"):
        log.derivatives(window=5.0)


@settings(max_examples=40, deadline=None)
@given(
    row=st.integers(1, 98),
    col=st.integers(0, 3),
    length=st.integers(1, 5),
)
def test_any_nan_run_is_reported_at_its_first_row_and_column(row, col, length):
    log = swing_log(k=100)
    q = log.q.copy()
    q[row : row + length, col] = np.nan
    with pytest.raises(br.LogError) as e:
        br.Log(t=log.t, q=q, tau=log.tau)
    assert e.value.row == row and e.value.column == f"q[:, {col}]"
    assert f"a run of {min(length, 100 - row)} " in str(e.value)


@settings(max_examples=40, deadline=None)
@given(row=st.integers(1, 99), back=st.floats(0.0, 1.0))
def test_any_backward_step_is_reported_at_its_row(row, back):
    log = swing_log(k=100)
    t = log.t.copy()
    t[row] = t[row - 1] - back * DT
    with pytest.raises(br.LogError) as e:
        br.Log(t=t, q=log.q, tau=log.tau)
    assert e.value.row == row
