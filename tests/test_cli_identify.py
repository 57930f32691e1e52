"""`brachiation identify`: logs in, the identified robot (TOML and URDF), the table and the
prediction figure out; bad columns refused with a one-line error."""

import csv
import json

import numpy as np
import pytest

import brachiation as br
from brachiation import config
from brachiation.cli import run

DT = 0.001


def truth():
    r = br.Robot.paper()
    pi = r.parameters().copy()
    pi[20:24] = [0.01, 0.03, 0.03, 0.02]  # damping, N·m·s/rad
    return r.with_parameters(pi)


def write_log(path, robot, seed, seconds=3.0, header=None):
    """An open-loop swing of ``robot`` under smooth torques, logged as the double-pendulum
    benchmark names its columns (time, pos1…, tau2…), 4096-count encoders."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(int(seconds / DT))
    tau = np.stack(
        [0.3 * np.sin(rng.uniform(2, 7) * t + rng.uniform(0, 6)) for _ in range(3)], axis=1
    )
    x = br.simulate(robot, np.array([-2.35, 0.0, -1.55, 0.0, 0, 0, 0, 0]), tau, DT)[:-1]
    step = 2 * np.pi / 4096
    q = np.round(x[:, :4] / step) * step
    header = header or ["time", "pos1", "pos2", "pos3", "pos4", "tau2", "tau3", "tau4"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in zip(t, *q.T, *tau.T, strict=True):
            w.writerow([repr(float(v)) for v in row])
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    r = truth()
    # Seeds whose swings keep every joint within a turn (seeds 2 and 4 spin the hand).
    return [write_log(d / f"swing{i}.csv", r, seed=s) for i, s in enumerate((0, 1, 3))]


def test_identify_writes_robot_table_figure(logs, tmp_path, capsys):
    out = tmp_path / "out"
    # The prior: the paper's robot with every mass 20 % heavier, no damping.
    argv = ["identify", *map(str, logs), "--masses", "0.42", "0.672", "0.672", "0.42"]
    assert run([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "residual RMS per joint" in printed and "wrote" in printed
    for name in ("robot.toml", "robot.urdf", "parameters.csv", "parameters.txt"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "prediction.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The TOML is a [robot] table the config reads back into the identified robot.
    robot = config.load(out / "robot.toml").robot
    with (out / "parameters.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [r["name"] for r in table] == robot.parameter_names()
    values = np.array([float(r["value"]) for r in table])
    np.testing.assert_allclose(robot.parameters(), values, rtol=1e-12, atol=1e-15)
    # ... and so does the URDF, up to the file's decimal digits.
    urdf = br.Robot.from_urdf(str(out / "robot.urdf"))
    np.testing.assert_allclose(urdf.parameters()[:16], values[:16], rtol=1e-6, atol=1e-9)
    # The damping was found, and the held-out log (the last) is predicted better.
    damping = {r["name"]: float(r["value"]) for r in table if r["name"].startswith("damping")}
    assert abs(damping["damping_3"] - 0.03) < 0.012, damping
    v = json.loads((out / "validation.json").read_text())
    assert not v["in_sample"] and v["horizons_s"] == [0.05, 0.1, 0.2, 0.5]
    assert (np.array(v["identified_rad"]) < np.array(v["prior_rad"])).all(), v


def test_identify_reads_named_columns_and_fits_a_group(tmp_path):
    names = ["t", "shoulder", "elbow", "wrist", "hand", "m_elbow", "m_wrist", "m_hand"]
    log = write_log(tmp_path / "named.csv", truth(), seed=5, header=names)
    cols = ["time=t", "q=shoulder,elbow,wrist,hand", "tau=m_elbow,m_wrist,m_hand"]
    out = tmp_path / "out"
    argv = ["identify", str(log), "--columns", *cols, "--params", "friction", "--out", str(out)]
    assert run(argv) == 0
    with (out / "parameters.csv").open() as f:
        table = list(csv.DictReader(f))
    fitted = [r["name"] for r in table if r["fitted"] == "True"]
    assert fitted and all(n.startswith(("damping", "friction")) for n in fitted)
    # One log: the check is in-sample, and says so.
    assert json.loads((out / "validation.json").read_text())["in_sample"]


def test_identify_refuses_a_missing_column_in_one_line(logs, tmp_path, capsys):
    argv = ["identify", str(logs[0]), "--columns", "time=time", "q=pos1,pos2,pos3,pos9"]
    assert run([*argv, "tau=tau2,tau3,tau4", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no column `pos9`" in err[0] and "swing0.csv" in err[0], err
    assert run(["identify", str(logs[0]), "--columns", "pos=1", "--out", str(tmp_path)]) == 2
    assert "KEY=COLS" in capsys.readouterr().err
