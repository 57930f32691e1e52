"""The command line: one-line errors with non-zero exits, configs, help with units."""

import subprocess
import sys

import pytest

from brachiation import cli
from brachiation.config import ConfigError, Scenario, load


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "brachiation", *args], capture_output=True, text=True, timeout=300
    )


def test_unreachable_target_is_one_line_error(tmp_path):
    r = run_cli("plan", "--target", "9", "0", "--out", str(tmp_path))
    assert r.returncode == cli.EXIT_BAD_INPUT
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "reach" in lines[0]
    assert not (tmp_path / "plan.npz").exists()


def test_malformed_config(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nlengths = [1, 2")
    assert cli.run(["plan", "--config", str(bad), "--out", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "malformed config" in err[0]


def test_unknown_config_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario]\ntargte = [0.8, 0.0]\n")
    assert cli.run(["plan", "--config", str(bad)]) == cli.EXIT_BAD_INPUT
    assert "targte" in capsys.readouterr().err


def test_nonphysical_robot_flag(capsys):
    code = cli.run(["plan", "--masses", "0.35", "-0.56", "0.56", "0.35"])
    assert code == cli.EXIT_BAD_INPUT
    assert "masses" in capsys.readouterr().err


def test_wrong_q0_length(capsys):
    assert cli.run(["plan", "--q0", "0", "1"]) == cli.EXIT_BAD_INPUT
    assert "q0" in capsys.readouterr().err


def test_missing_config_file(capsys):
    assert cli.run(["plan", "--config", "/nonexistent.toml"]) == cli.EXIT_BAD_INPUT
    assert "not found" in capsys.readouterr().err


def test_config_round_trip(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        "[robot]\nr2 = 0.35\n[scenario]\ntarget = [0.7, 0.05]\nT = 1.2\n"
        "obstacles = [[0.55, -0.2, 0.1]]\n[mpc]\nhorizon = 10\n"
    )
    sc = load(f)
    assert sc.robot.lengths[0] == pytest.approx(0.35 * 0.71)
    assert sc.target == (0.7, 0.05) and sc.T == 1.2 and sc.mpc.horizon == 10
    assert sc.obstacles[0].radius == 0.1
    assert load(None) == Scenario()
    with pytest.raises(ConfigError, match="r2 cannot be combined"):
        f.write_text("[robot]\nr2 = 0.5\nmasses = [1, 1, 1, 1]\n")
        load(f)


def test_help_documents_units():
    r = run_cli("plan", "--help")
    assert r.returncode == 0
    for unit in ("[m]", "[kg]", "[s]", "[rad]", "[N·m]"):
        assert unit in r.stdout
    top = run_cli("--help")
    for cmd in ("demo", "plan", "track", "avoid", "robustness", "sweep", "animate", "export"):
        assert cmd in top.stdout


def test_readme_quotes_the_unreachable_target_error_exactly(tmp_path):
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    quote = readme.split("`brachiation plan --target 9 0` prints\n\n```text\n")[1].split("\n```")[0]
    r = run_cli("plan", "--target", "9", "0", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr == quote + "\n"
