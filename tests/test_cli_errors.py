"""Exit statuses of the command line by the kind of error: a user's bad input (a
``BrachiationError``) is one line and exit 2; a bug (any other exception, even a
``ValueError``) is its traceback, an ``internal error`` line and exit 1."""

import pytest

from brachiation import cli
from brachiation.errors import ConfigError, ParameterError


def _raise(exc):
    def command(*_args, **_kwargs):
        raise exc

    return command


@pytest.mark.parametrize("bug", [ValueError("a bug's value error"), KeyError("k"), TypeError("t")])
def test_a_bug_is_a_traceback_and_exit_1(monkeypatch, tmp_path, capsys, bug):
    monkeypatch.setattr(cli, "_cmd_export", _raise(bug))
    code = cli.run(["export", "--format", "urdf", "--out", str(tmp_path / "r.urdf")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_INTERNAL == 1
    assert "Traceback (most recent call last)" in err and type(bug).__name__ in err
    assert err.strip().splitlines()[-1].startswith("brachiation: internal error")


@pytest.mark.parametrize("bad", [ParameterError("`x` must be positive"), ConfigError("bad key")])
def test_bad_input_is_one_line_and_exit_2(monkeypatch, tmp_path, capsys, bad):
    monkeypatch.setattr(cli, "_cmd_export", _raise(bad))
    code = cli.run(["export", "--format", "urdf", "--out", str(tmp_path / "r.urdf")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_BAD_INPUT == 2
    assert err == f"brachiation: error: {bad}\n"
