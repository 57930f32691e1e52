"""TOML configurations: every value of a wrong type or range is refused naming its key."""

import pytest

import brachiation as br
from brachiation import config

CASES = [
    ("robot = 5", r"`robot` must be a table"),
    ('[mpc]\nhorizon = "abc"', r"\[mpc\]: `horizon` must be a non-negative integer, got 'abc'"),
    ("[mpc]\nhorizon = 2.7", r"\[mpc\]: `horizon` must be a non-negative integer, got 2\.7"),
    ("[mpc]\nhorizon = 0", r"\[mpc\]: invalid parameter `horizon`: must be at least 1 step"),
    ('[mpc]\nprediction = "quadratic"', r"\[mpc\]: invalid parameter `prediction`"),
    ("[tvlqr]\nterminal_scale = -1", r"\[tvlqr\]: invalid parameter `terminal_scale`"),
    ("[monitor]\nsettle = -1", r"\[monitor\]: invalid parameter `settle`"),
    ("[mpc]\nhorizn = 5", r"\[mpc\]: unknown key\(s\) \['horizn'\]; valid keys: horizon, dt,"),
    ("[monitor]\nbogus = 1", r"\[monitor\]: unknown key.*valid keys: rate_jump, tip_deviation"),
    ("[scenario]\nmargin = -5", r"scenario\.margin must be ≥ 0\.0, got -5"),
    ('[scenario]\nmargin = "wide"', r"scenario\.margin must be a finite number"),
    ("[scenario]\nmargin = nan", r"scenario\.margin must be a finite number"),
    ('[scenario]\nq0 = [-2.35, 0, "1+2j", 0]', r"scenario\.q0 must be a list of numbers"),
    ("[scenario]\nq0 = [-2.35, 0, [1, 2], 0]", r"scenario\.q0 must be a list of numbers"),
    ("[scenario]\nq0 = [-2.35, 0, true, 0]", r"scenario\.q0 must be a list of numbers"),
    ("[scenario]\nT = -1", r"scenario\.T must be ≥ 0\.0"),
    ("[scenario]\ndt = 0", r"scenario\.dt must be > 0"),
    ('[scenario]\nmethod = "euler"', r"scenario\.method must be one of"),
    ("[scenario]\nobstacles = [[0.5, -0.2, -0.1]]", r"scenario\.obstacles\[0\] radius must be"),
    ("[scenario]\nobstacles = 3", r"scenario\.obstacles must be a list"),
    ('[robot]\nr2 = "half"', r"robot\.r2 must be a finite number"),
    ("[robot]\nmasses = [1, 1, 1]", r"\[robot\]: .*mass"),
    ("scenario = [1]", r"`scenario` must be a table"),
]


@pytest.mark.parametrize(("text", "problem"), CASES)
def test_bad_value_names_the_key(tmp_path, text, problem):
    path = tmp_path / "c.toml"
    path.write_text(text + "\n")
    with pytest.raises(br.ConfigError, match=problem) as e:
        config.load(path)
    assert e.value.path == str(path)


def test_keys_absent_from_the_file_keep_the_base_scenario(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[scenario]\nmargin = 0.1\n")
    base = config.Scenario(target=(0.5, 0.0), margin=0.02)
    sc = config.load(path, base)
    assert sc.margin == 0.1 and sc.target == (0.5, 0.0)
    assert config.load(None, base) is base


def test_complex_arrays_are_refused_not_truncated():
    robot = br.Robot.paper()
    with pytest.raises(br.ShapeError, match="`q0` must be real"):
        br.plan(robot, [-2.35 + 1j, 0, -1.55, 0], [0.8, 0.0])


def test_the_robot_keys_of_a_rod_chain_round_trip(make_general):
    """``[robot]`` tables describe rods: the paper's robot in those keys is the paper's robot
    (COMs as distances along the links, one torque limit); a general chain is refused."""
    paper = br.Robot.paper()
    table = config.rod_table(paper)
    assert table["coms"] == [0.2059, 0.1832, 0.1718, 0.1491] and table["torque_limit"] == 5.0
    assert br.Robot.from_dict(table) == paper
    assert config.robot_from_table({"torque_limit": 3.0}).torque_limit.tolist() == [3.0] * 3
    with pytest.raises(br.ConfigError, match="general chain"):
        config.rod_table(make_general(3))


def test_a_model_file_or_a_general_chain_gets_the_library_default_transcription(tmp_path):
    from brachiation.planning import DEFAULT_METHOD

    robot = br.Robot.paper()
    (tmp_path / "r.urdf").write_text(robot.to_urdf())
    cases = {
        '[robot]\nfile = "r.urdf"\n': DEFAULT_METHOD,
        '[robot]\nfile = "r.urdf"\n[scenario]\nmethod = "paper"\n': "paper",
        "[robot]\nr2 = 0.3\n": "paper",  # the paper's family keeps the paper's method
        "[robot]\nplacements = [[0, 0, 0], [0.35, 0, 0], [0.36, 0, 0], [0.35, 0, 0]]\n"
        "tip_offset = [0.36, 0]\nmasses = [0.45, 0.46, 0.45, 0.46]\n"
        "coms = [0.175, 0.18, 0.175, 0.18]\ninertias = [0.0046, 0.005, 0.0046, 0.005]\n": (
            DEFAULT_METHOD
        ),
    }
    assert DEFAULT_METHOD == "trapezoidal" and config.Scenario().method == "paper"
    for text, method in cases.items():
        (tmp_path / "c.toml").write_text(text)
        assert config.load(tmp_path / "c.toml").method == method, text
