"""Every file the package reads (plans, runs, configurations) fails on damage with one typed
``FileFormatError`` naming the file and the problem, and the CLI prints one line and exits 2;
result files are written atomically; readers load only the members they know."""

import json
import re
import time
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
    real = zipfile.ZipFile.open

    def spy(self, name, *args, **kwargs):
        read.append(getattr(name, "filename", name))
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "open", spy)
    run = Run.load(extra)
    assert "huge.npy" not in read and "q.npy" in read and run.q.shape[1] == 4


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


# ------------------------------------------------------------------ hostile and foreign files
def _npy(a) -> bytes:
    buf = io_bytes()
    np.lib.format.write_array(buf, np.asarray(a), allow_pickle=False)
    return buf.getvalue()


def io_bytes():
    import io as stdio

    return stdio.BytesIO()


def _rewrite(src, dst, header=None, members=None, raw_header=None):
    """A copy of the file ``src`` with its JSON header changed by ``header(info)`` (in place),
    or replaced by the bytes ``raw_header``, and members replaced or added (``members``: name
    → the member's raw bytes)."""
    members = dict(members or {})
    with zipfile.ZipFile(src) as z:
        for item in z.infolist():
            name = item.filename[:-4]
            if name == io.HEADER and (header is not None or raw_header is not None):
                if raw_header is None:
                    info = json.loads(bytes(np.load(z.open(item))).decode())
                    header(info)
                    raw_header = json.dumps(info).encode()
                members.setdefault(name, _npy(np.frombuffer(raw_header, dtype=np.uint8)))
            members.setdefault(name, z.read(item))
    with zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        for name, raw in members.items():
            z.writestr(f"{name}.npy", raw)
    return dst


def _set(path, value):
    """``header(info)`` setting the dotted ``path`` (list indices as numbers) to ``value``."""

    def edit(info):
        keys = path.split(".")
        d = info
        for k in keys[:-1]:
            d = d[int(k)] if isinstance(d, list) else d.setdefault(k, {})
        d[int(keys[-1]) if isinstance(d, list) else keys[-1]] = value

    return edit


_REPLAN = {
    "t_detect": 0.1,
    "t_trigger": 0.11,
    "t_start": 0.12,
    "reason": "rate_jump",
    "value": 1.0,
    "solve_time": 0.01,
    "success": False,
    "status": "x",
    "plan": None,
    "t_applied": None,
    "overrun": False,
    "check_time": 0.0,
}
_CONTACT = {
    "t": 0.1,
    "link": 1,
    "body": None,
    "obstacle": 0,
    "other_body": None,
    "impulse": [0.0, 0.1],
    "point": [0.5, 0.0],
    "normal": [0.0, 1.0],
    "gap": 0.0,
}


def _npy_header(descr: str, shape: tuple) -> bytes:
    """A version 1.0 ``.npy`` header alone (no data) claiming ``descr`` and ``shape``."""
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}".ljust(117)
    return b"\x93NUMPY\x01\x00v\x00" + text.encode() + b"\n"


_HUGE = _npy_header("<f8", (10**12, 4))

RUN_CASES = {
    "deep-json": (dict(raw_header=b"[" * 100_000 + b"]" * 100_000), "nested too deep|format"),
    "deep-json-object": (
        dict(raw_header=b'{"format": "brachiation.run/3", "meta": ' + b"[" * 100_000),
        "nested too deep|corrupt header",
    ),
    "claims-1e12-rows": (
        dict(members={"q": _HUGE}),
        r"array `q` claims shape \(1000000000000, 4\)",
    ),
    "complex-q": (dict(members={"q": _npy(np.zeros((3, 4), complex))}), "`q` has dtype complex128"),
    "object-q": (dict(members={"q": _npy_header("|O", (3,))}), "`q` has dtype object"),
    "energy-abc": (dict(header=_set("energy", "abc")), "`energy` must be a number, got str 'abc'"),
    "status-5": (dict(header=_set("status", 5)), "`status` must be a string, got int 5"),
    "dt-0": (dict(header=_set("dt", 0)), "`dt` must be > 0.0, got 0.0"),
    "T-negative": (dict(header=_set("T", -1)), "`T` must be > 0.0, got -1.0"),
    "grasp-string": (dict(header=_set("grasp", "yes")), "`grasp` must be an object, got str"),
    "grasp-caught-string": (
        dict(header=_set("grasp", {"caught": "no"})),
        "`grasp.caught` must be true or false",
    ),
    "meta-list": (dict(header=_set("meta", [1, 2])), "`meta` must be an object, got list"),
    "meta-grips-string": (dict(header=_set("meta.grips", "abc")), "`meta.grips` must be a list"),
    "meta-grips-bad-origin": (
        dict(header=_set("meta.grips", [{"t0": 0, "t1": 1, "origin": [0, "x"], "reversed": 0}])),
        r"`meta.grips\[0\].origin\[1\]` must be a number",
    ),
    "meta-deep": (
        dict(header=_set("meta.note", json.loads("[" * 500 + "]" * 500))),
        "`meta.note` is nested more than 32 levels deep",
    ),
    "replan-t-applied": (
        dict(header=_set("replans", [{**_REPLAN, "t_applied": "late"}])),
        r"`replans\[0\].t_applied` must be a number, got str 'late'",
    ),
    "replan-missing-plan-arrays": (
        dict(header=_set("replans", [{**_REPLAN, "plan": {}}])),
        r"`replans\[0\].plan.robot` is missing",
    ),
    "contact-link-negative": (
        dict(header=_set("contacts", [{**_CONTACT, "link": -3}])),
        r"`contacts\[0\].link` must be an integer in \[0, 1000000\], got -3",
    ),
    "contact-link-too-large": (
        dict(header=_set("contacts", [{**_CONTACT, "link": 7}])),
        r"`contacts\[0\].link` is 7: the robot has 4 links",
    ),
    "obstacle-radius-zero": (
        dict(header=_set("obstacles", [[0.5, 0.0, 0.0]])),
        r"`obstacles\[0\]\[2\]` must be > 0.0",
    ),
    "fallbacks-huge": (dict(header=_set("fallbacks", 10**30)), "`fallbacks` must be an integer in"),
    "energy-overflow": (dict(header=_set("energy", 10**400)), "`energy` is too large for a float"),
    "target-1e300": (dict(header=_set("target", [1e300, 0])), r"`target\[0\]` must be ≤ 1000000"),
    "obstacle-radius-1e300": (
        dict(header=_set("obstacles", [[0.0, 0.0, 1e300]])),
        r"`obstacles\[0\]\[2\]` must be ≤ 1000000",
    ),
    "grips-beyond-the-run": (
        dict(header=_set("meta.grips", [{"t0": 100, "t1": 101, "origin": [0, 0], "reversed": 0}])),
        r"`meta.grips\[0\].reversed` must be true or false",
    ),
    "grips-after-the-end": (
        dict(
            header=_set("meta.grips", [{"t0": 0, "t1": 100, "origin": [0, 0], "reversed": False}])
        ),
        r"`meta.grips\[0\]` must run on from t = 0 s to a later time within the run",
    ),
    "grips-with-a-gap": (
        dict(
            header=_set(
                "meta.grips",
                [
                    {"t0": 0, "t1": 0.01, "origin": [0, 0], "reversed": False},
                    {"t0": 0.02, "t1": 0.03, "origin": [0.8, 0], "reversed": True},
                ],
            )
        ),
        r"`meta.grips\[1\]` must run on from t = 0.01 s",
    ),
    "grip-between-samples": (
        dict(
            header=_set(
                "meta.grips", [{"t0": 0, "t1": 0.0001, "origin": [0, 0], "reversed": False}]
            )
        ),
        r"`meta.grips\[0\]` holds no sample of the run",
    ),
    "robot-list": (dict(header=_set("robot", [1])), "`robot` must be an object"),
    "robot-bad-lengths": (dict(header=_set("robot.lengths", "abc")), "malformed header"),
    "unknown-key": (dict(header=_set("colour", "red")), "`colour` is an unknown key"),
    "solve-times-nan": (
        dict(members={"solve_times": "NAN"}),
        "`solve_times` contains NaN or inf",
    ),
    "solve-times-2d": (
        dict(members={"solve_times": "2D"}),
        r"`solve_times` has shape \(\d+, 1\), expected \(\d+,\)",
    ),
}


def _members_of(good, spec):
    """Fills in the solve_times cases from the good run's own array."""
    members = dict(spec.get("members") or {})
    if members.get("solve_times") in ("NAN", "2D"):
        st = Run.load(good).solve_times.copy()
        if members["solve_times"] == "NAN":
            st[1] = np.nan
        else:
            st = st[:, None]
        members["solve_times"] = _npy(st)
    return {**spec, "members": members}


@pytest.mark.parametrize("case", list(RUN_CASES))
def test_a_hostile_run_file_is_one_run_file_error_naming_the_field(tmp_path, files, case):
    good = files["run"][0]
    spec, named = RUN_CASES[case]
    bad = _rewrite(good, tmp_path / f"{case}.npz", **_members_of(good, spec))
    t0 = time.perf_counter()
    with pytest.raises(br.RunFileError, match=named) as e:
        Run.load(bad)
    assert time.perf_counter() - t0 < 2.0
    assert str(e.value).startswith(f"{bad}: ") and len(str(e.value)) < 400


def test_a_lone_npy_renamed_npz_is_named(tmp_path):
    bad = tmp_path / "lone.npz"
    np.save(bad.with_suffix(".npy"), np.zeros(3))
    bad.with_suffix(".npy").rename(bad)
    for load, error in ((Run.load, br.RunFileError), (br.Plan.load, br.PlanFileError)):
        with pytest.raises(error, match=r"not an \.npz archive \(a lone \.npy array\)"):
            load(bad)


def test_a_member_the_header_does_not_list_is_never_opened(tmp_path, files, monkeypatch):
    """A body9 array in a run without bodies (the header lists none) is not decompressed."""
    good = files["run"][0]
    bad = _rewrite(good, tmp_path / "body9.npz", members={"body9_position": _npy(np.zeros(9))})
    opened = []
    real = zipfile.ZipFile.open

    def spy(self, name, *args, **kwargs):
        opened.append(getattr(name, "filename", name))
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "open", spy)
    assert Run.load(bad).bodies == []
    assert "body9_position.npy" not in opened and "t.npy" in opened


PLAN_CASES = {
    "margin-negative": (_set("margin", -5), "`margin` must be ≥ 0.0, got -5.0"),
    "cost-abc": (_set("cost", "abc"), "`cost` must be a number, got str 'abc'"),
    "method-unknown": (_set("method", "euler"), "`method` must be one of"),
    "iterations-float": (_set("iterations", 1.5), "`iterations` must be an integer"),
    "failures-nested": (_set("failures", [["x"]]), r"`failures\[0\]` must be a string"),
    "success-string": (_set("success", "true"), "`success` must be true or false"),
    "obstacles-string": (_set("obstacles", "disc"), "`obstacles` must be a list"),
}


@pytest.mark.parametrize("case", list(PLAN_CASES))
def test_a_hostile_plan_header_is_one_plan_file_error_naming_the_field(tmp_path, files, case):
    edit, named = PLAN_CASES[case]
    bad = _rewrite(files["plan"][0], tmp_path / f"{case}.npz", header=edit)
    with pytest.raises(br.PlanFileError, match=named):
        br.Plan.load(bad)


def test_a_plan_with_complex_or_huge_arrays_is_refused_before_reading(tmp_path, files):
    good = files["plan"][0]
    for name, raw, named in (
        ("q", _npy(np.zeros((3, 4), complex)), "`q` has dtype complex128"),
        ("tau", _HUGE, r"`tau` claims shape \(1000000000000, 4\)"),
        ("t", _npy(np.zeros(3))[:-8], r"`t` claims shape \(3,\) \(24 bytes\) but the member"),
    ):
        bad = _rewrite(good, tmp_path / f"{name}.npz", members={name: raw})
        with pytest.raises(br.PlanFileError, match=named):
            br.Plan.load(bad)


@pytest.mark.parametrize(
    "case",
    [
        "deep-json",
        "claims-1e12-rows",
        "complex-q",
        "meta-grips-bad-origin",
        "dt-0",
        "obstacle-radius-1e300",  # animate drew the disc for minutes
        "grip-between-samples",  # the player indexed an empty slice
    ],
)
@pytest.mark.parametrize("command", ["player", "animate"])
def test_the_cli_reports_a_hostile_run_in_one_line(tmp_path, files, capsys, case, command):
    good = files["run"][0]
    spec, _ = RUN_CASES[case]
    bad = _rewrite(good, tmp_path / f"{case}.npz", **_members_of(good, spec))
    out = tmp_path / ("p.html" if command == "player" else "a.gif")
    assert cli.run([command, str(bad), "--out", str(out)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"brachiation: error: {bad}: ")
    assert not out.exists()


@pytest.mark.parametrize("case", ["margin-negative", "cost-abc", "lone-npy", "huge-tau"])
def test_track_reports_a_hostile_plan_in_one_line(tmp_path, files, capsys, case):
    bad = tmp_path / f"{case}.npz"
    if case == "lone-npy":
        bad.write_bytes(_npy(np.zeros(3)))
    elif case == "huge-tau":
        _rewrite(files["plan"][0], bad, members={"tau": _HUGE})
    else:
        _rewrite(files["plan"][0], bad, header=PLAN_CASES[case][0])
    argv = ["track", "--plan", str(bad), "--out", str(tmp_path / "o")]
    assert cli.run(argv) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"brachiation: error: {bad}: ")


def test_a_full_disk_names_the_file_being_written(tmp_path, files, monkeypatch, capsys):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full)
    path = tmp_path / "run.npz"
    with pytest.raises(OSError, match="No space left on device") as e:
        Run.load(files["run"][0]).save(path)
    assert e.value.errno == 28 and e.value.filename == str(path) and str(path) in str(e.value)
    argv = ["track", "--plan", str(files["plan"][0]), "--out", str(tmp_path / "o")]
    assert cli.run(argv) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "run.npz" in err


# ------------------------------------------------------------------------- the CLI's one line
def test_casadi_warnings_do_not_come_before_the_one_line_error(tmp_path, capsys):
    """T = 0.01 s: one knot, an overconstrained NLP, a CasADi WARNING per guess."""
    assert cli.run(["plan", "--T", "0.01", "--out", str(tmp_path)]) == cli.EXIT_SOLVER
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("brachiation: error: no verified plan")


@pytest.mark.filterwarnings("default::RuntimeWarning")
@pytest.mark.parametrize("fails", [True, False])
def test_held_warnings_are_dropped_on_an_error_and_replayed_on_success(
    tmp_path, capsys, monkeypatch, fails
):
    import sys
    import warnings

    def command(a, sc):
        warnings.warn("overflow encountered in dot", RuntimeWarning, stacklevel=1)
        sys.stderr.write('CasADi - 2026-12-17 WARNING("NLP is overconstrained") [nlpsol.cpp]\n')
        sys.stderr.write("progress 50%\r")
        if fails:
            raise br.ParameterError("`q0` is bad")

    monkeypatch.setattr(cli, "_cmd_plan", command)
    code = cli.run(["plan", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    if fails:
        assert code == cli.EXIT_BAD_INPUT
        assert err == "progress 50%\rbrachiation: error: `q0` is bad\n"
    else:
        assert code == 0 and err.startswith("progress 50%\rCasADi - ")
        assert "RuntimeWarning: overflow encountered in dot" in err


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["sweep", "--r2", "0.5", "--dT", "0", "--out", "{out}"], "cells are kept in {out}/cells"),
        (["plan", "--out", "{out}"], "plan: the files already in {out} are complete"),
        (["animate", "x.npz"], r"\(no file was written\)"),
    ],
)
def test_the_interrupt_message_says_what_this_command_keeps(
    tmp_path, capsys, monkeypatch, argv, says
):
    def interrupted(a):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_dispatch", interrupted)
    out = str(tmp_path / "o")
    assert cli.run([x.replace("{out}", out) for x in argv]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(says.replace("{out}", re.escape(out)), err)
    assert argv[0] == "sweep" or "sweep" not in err


def test_an_array_of_the_wrong_shape_is_refused_before_it_is_decompressed(
    tmp_path, files, monkeypatch
):
    """A 24 MB tau (24 kB compressed) in a 50-step run: refused on its .npy header alone."""
    for good, load, error in (files["run"], files["plan"]):
        tau = _npy(np.zeros((1_000_000, 3)))
        bad = _rewrite(good, tmp_path / "bomb.npz", members={"tau": tau})
        decompressed = []
        real = io._member

        def spy(z, info, *args, real=real, decompressed=decompressed):
            decompressed.append(info.filename)
            return real(z, info, *args)

        monkeypatch.setattr(io, "_member", spy)
        t0 = time.perf_counter()
        named = r"array `tau` has shape \(1000000, 3\), expected \(\d+, 3\)"
        with pytest.raises(error, match=named):
            load(bad)
        assert time.perf_counter() - t0 < 0.5 and decompressed == [f"{io.HEADER}.npy"]
        monkeypatch.undo()


def test_arrays_claiming_more_than_the_read_limit_together_are_refused(files, monkeypatch):
    monkeypatch.setattr(io, "MAX_READ_BYTES", 4096)
    with pytest.raises(br.RunFileError, match=r"its arrays claim .* bytes, more than io.MAX_READ"):
        Run.load(files["run"][0])


def test_a_run_too_large_to_draw_is_a_typed_player_error(tmp_path, files):
    """A link radius of 1e308 m made the page's view infinite; the core now refuses it
    (``MAX_COORDINATE``), so the file is refused where it is read, naming the field."""
    bad = _rewrite(files["run"][0], tmp_path / "wide.npz", header=_set("robot.link_radius", 1e308))
    with pytest.raises(br.RunFileError, match="link_radius"):
        br.write_html(bad, tmp_path / "p.html")
    assert not (tmp_path / "p.html").exists()


_HOSTILE = [None, "x", -1, float("nan"), 1e308, [], {}, True, [[[1]]], 10**400]


def _header_of(path) -> dict:
    with zipfile.ZipFile(path) as z:
        return json.loads(bytes(np.load(z.open(f"{io.HEADER}.npy"))).decode())


def test_every_header_field_holding_any_hostile_value_is_refused_or_harmless(tmp_path, files):
    """Each top-level field of a run (with a re-plan and a catch) and of a plan header, and
    each field of the re-plan and the catch, set to each of ten hostile values: the load is a
    RunFileError/PlanFileError, or a run whose repr and player page work."""
    for kind, load, error in (files["run"], files["plan"]):
        base = _header_of(kind)
        paths = [(k,) for k in base if k != "format"]
        if load is Run.load:
            base |= {"replans": [dict(_REPLAN)], "grasp": {"caught": False, "reason": "x"}}
            paths += [("replans", 0, k) for k in _REPLAN] + [("grasp", "caught"), ("grasp", "t")]
        for path in paths:
            for value in _HOSTILE:
                info = json.loads(json.dumps(base))
                d = info
                for k in path[:-1]:
                    d = d[k]
                d[path[-1]] = value
                bad = _rewrite(kind, tmp_path / "h.npz", raw_header=json.dumps(info).encode())
                try:
                    obj = load(bad)
                except error:
                    continue
                repr(obj)
                if load is Run.load:
                    br.write_html(obj, tmp_path / "h.html")
