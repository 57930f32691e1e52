"""The track command end to end (the other experiments: test_cli_commands.py and
test_readme_numbers.py, which pin their numbers)."""

from brachiation import cli
from brachiation.closedloop import Run


def test_track_command_writes_run(tmp_path, capsys):
    assert cli.run(["track", "--controller", "tvlqr", "--out", str(tmp_path)]) == 0
    assert "final tip error" in capsys.readouterr().out
    assert Run.load(tmp_path / "run.npz").tau.shape[1] == 3
