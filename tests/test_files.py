"""Every file the package reads (plans, runs, configurations) fails on damage with one typed
``FileFormatError`` naming the file and the problem, and the CLI prints one line and exits 2;
result files are written atomically; readers load only the members they know."""

import zipfile

import numpy as np
import pytest

import brachiation as br
from brachiation import cli, config, io
from brachiation.closedloop import Run

Q0 = [-2.35, 0.0, -1.55, 0.0]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    robot = br.Robot.paper()
    plan = br.plan(robot, Q0, [0.8, 0.0])
    run = br.track(robot, plan, duration=0.05)
    cfg = d / "good.toml"
    cfg.write_text('[scenario]\nmargin = 0.05\nmethod = "paper"\n\n[mpc]\nhorizon = 20\n')
    return {
        "plan": (plan.save(d / "plan.npz"), br.Plan.load, br.PlanFileError),
        "run": (run.save(d / "run.npz"), Run.load, br.RunFileError),
        "config": (cfg, config.load, br.ConfigError),
    }


def _damaged(raw: bytes, kind: str, is_zip: bool) -> bytes:
    if kind == "truncated":
        return raw[: len(raw) // 2]
    if kind == "empty":
        return b""
    if kind == "foreign":
        return b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4
    # bit-flipped: in the first compressed member of an archive (its CRC catches it), in the
    # middle of a text file (an invalid UTF-8 byte)
    i = len(raw) // 3 if is_zip else raw.index(b"margin")
    return raw[:i] + bytes([raw[i] ^ (0x40 if is_zip else 0xC0)]) + raw[i + 1 :]


PROBLEM = {
    "truncated": r"not a readable \.npz file|malformed config",
    "empty": "empty",
    "foreign": r"not a readable \.npz file|not a UTF-8 text file",
    "bit-flipped": r"not a readable \.npz file|not a UTF-8 text file|malformed config",
}


@pytest.mark.parametrize("what", ["plan", "run", "config"])
@pytest.mark.parametrize("kind", ["truncated", "bit-flipped", "foreign", "empty"])
def test_damaged_file_is_one_typed_error_naming_it(tmp_path, files, what, kind):
    good, loader, error = files[what]
    bad = tmp_path / f"{kind}{good.suffix}"
    bad.write_bytes(_damaged(good.read_bytes(), kind, what != "config"))
    with pytest.raises(error, match=PROBLEM[kind]) as e:
        loader(bad)
    assert isinstance(e.value, br.FileFormatError) and isinstance(e.value, ValueError)
    assert e.value.path == str(bad) and str(e.value).startswith(f"{bad}: ")


@pytest.mark.parametrize("kind", ["truncated", "bit-flipped", "foreign", "empty"])
@pytest.mark.parametrize("what", ["plan", "run", "config"])
def test_cli_reports_a_damaged_file_in_one_line(tmp_path, files, capsys, what, kind):
    good, _, _ = files[what]
    bad = tmp_path / f"{kind}{good.suffix}"
    bad.write_bytes(_damaged(good.read_bytes(), kind, what != "config"))
    argv = {
        "plan": ["track", "--plan", str(bad), "--out", str(tmp_path / "o")],
        "run": ["animate", str(bad), "--out", str(tmp_path / "a.gif")],
        "config": ["plan", "--config", str(bad), "--out", str(tmp_path / "o")],
    }[what]
    assert cli.run(argv) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"brachiation: error: {bad}: ")


def test_player_reports_a_damaged_run_like_animate(tmp_path, files, capsys):
    good, _, _ = files["run"]
    bad = tmp_path / "cut.npz"
    bad.write_bytes(good.read_bytes()[:100])
    assert cli.run(["player", str(bad), "--out", str(tmp_path / "p.html")]) == 2
    assert capsys.readouterr().err.startswith(f"brachiation: error: {bad}: not a readable")


def test_a_run_with_time_reversed_is_refused(tmp_path, files):
    run = Run.load(files["run"][0])
    run.t = run.t[::-1].copy()
    path = run.save(tmp_path / "reversed.npz")
    with pytest.raises(br.RunFileError, match="`t` must be finite and strictly increasing"):
        Run.load(path)


def test_readers_load_only_known_members(tmp_path, files, monkeypatch):
    good = files["run"][0]
    extra = tmp_path / "extra.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(extra, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item.filename))
        with dst.open("huge.npy", "w") as f:
            np.lib.format.write_array(f, np.zeros(10))
    read = []
    real = np.lib.npyio.NpzFile.__getitem__

    def spy(self, key):
        read.append(key)
        return real(self, key)

    monkeypatch.setattr(np.lib.npyio.NpzFile, "__getitem__", spy)
    run = Run.load(extra)
    assert "huge" not in read and "q" in read and run.q.shape[1] == 4


def test_an_interrupted_write_keeps_the_previous_file(tmp_path, files, monkeypatch):
    path = tmp_path / "run.npz"
    run = Run.load(files["run"][0])
    run.save(path)
    before = path.read_bytes()

    def cut(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", cut)
    with pytest.raises(OSError, match="No space left"):
        run.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary left behind


def test_atomic_write_text_replaces_in_one_step(tmp_path):
    path = tmp_path / "a" / "metrics.json"
    io.write_text(path, "{}\n")
    io.write_text(path, '{"x": 1}\n')
    assert path.read_text() == '{"x": 1}\n'
    assert sorted(p.name for p in path.parent.iterdir()) == ["metrics.json"]
