"""Packaging: one version everywhere, and an sdist that holds what the build needs, nothing else.

The wheel itself is built from the sdist, audited and installed on a PATH without Rust by
``.ci/run`` (a build takes minutes; the suite runs against that installed wheel).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tarfile
import tomllib
from importlib import metadata
from pathlib import Path

import brachiation as br

ROOT = Path(__file__).resolve().parents[1]
CARGO = tomllib.loads((ROOT / "Cargo.toml").read_text("utf-8"))
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))


def test_one_version():
    version = CARGO["package"]["version"]
    assert "version" not in PYPROJECT["project"]
    assert "version" in PYPROJECT["project"]["dynamic"]
    assert br.__version__ == metadata.version("brachiation") == version
    changelog = (ROOT / "CHANGELOG.md").read_text("utf-8")
    assert f"## [{version}]" in changelog


def expected_sdist() -> set[str]:
    """What the sdist must hold: manifests, lock file, README, every Rust source and proptest
    regression, and the Python package with its stubs, marker and player template."""
    files = {"Cargo.toml", "Cargo.lock", "README.md", "pyproject.toml", "PKG-INFO"}
    files |= {str(p.relative_to(ROOT)) for p in (ROOT / "rust").rglob("*.rs")}
    files |= {str(p.relative_to(ROOT)) for p in (ROOT / "proptest-regressions").rglob("*.txt")}
    package = ROOT / "python" / "brachiation"
    for p in package.rglob("*"):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".so", ".pyc"):
            files.add(str(p.relative_to(ROOT)))
    return files


def test_sdist_holds_what_the_build_needs_and_nothing_else(tmp_path):
    # maturin is a test extra: the interpreter under test has it, whatever else is on PATH.
    subprocess.run(
        [sys.executable, "-m", "maturin", "sdist", "--out", str(tmp_path)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=300,
    )
    (sdist,) = tmp_path.glob("brachiation-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {re.sub(r"^brachiation-[^/]+/", "", m.name) for m in tar.getmembers() if m.isfile()}
    expected = expected_sdist()
    assert {"Cargo.lock", "rust/lib.rs", "python/brachiation/player_template.html"} <= names
    assert "python/brachiation/_core.pyi" in names and "python/brachiation/py.typed" in names
    assert sorted(expected - names) == [], "missing from the sdist"
    assert sorted(names - expected) == [], "in the sdist but not needed by the build"


def ci_commands(env: bool = False) -> list[str]:
    """The commands of ``.ci/run``: comments and blank lines dropped, continuations joined, and
    the environment assignments that prefix a command (``VAR=value cmd``) taken off unless
    ``env``."""
    text = (ROOT / ".ci" / "run").read_text("utf-8").replace("\\\n", " ")
    lines = (line.split(" #", 1)[0].strip() for line in text.splitlines())
    prefix = re.compile(r'^(?:[A-Z_0-9]+=(?:"[^"]*"|(?:(?!\$\()\S)+)\s+)+')
    kept = [line for line in lines if line and not line.startswith("#")]
    return kept if env else [prefix.sub("", line) for line in kept]


def test_ci_runs_every_build_tool_from_the_venv_it_installs_it_into():
    """A fresh venv has pip only: a tool that .ci/run does not install itself must not be used,
    and none may be found on PATH (a global maturin once hid exactly that)."""
    commands = ci_commands()
    bare = re.compile(r"(^|[;&|(]\s*|\$\(\s*)(maturin|auditwheel|pip3?|ruff|sphinx-build|pytest)\b")
    assert [c for c in commands if bare.search(c)] == []
    build = [c for c in commands if c.startswith('"$BUILD_PY"')]
    installs = [c for c in build if " -m pip install " in c]
    assert len(installs) == 1
    install = installs[0]
    for tool in ("BACKEND", "ziglang", "auditwheel"):
        assert tool in install, f"{tool} is not installed into the build venv"
    used = {m for c in build for m in re.findall(r" -m (\w+)", c)}
    assert used == {"pip", "maturin", "auditwheel"}
    first_use = min(i for i, c in enumerate(commands) if '"$BUILD_PY" -m maturin' in c)
    assert commands.index(install) < first_use
    assert any(c == 'make_venv "$SCRATCH/build"' for c in commands[: commands.index(install)])
    # maturin's PEP 517 hook runs the `maturin` on PATH: the build venv's must come first.
    (wheel,) = [c for c in ci_commands(env=True) if '"$BUILD_PY" -m pip wheel' in c]
    assert wheel.startswith('PATH="$SCRATCH/build/bin:$PATH" ')
    # The backend is the one pyproject's build-system requires, read from there.
    assert "build-system" in next(c for c in commands if c.startswith("mapfile -t BACKEND"))
    assert any(r.startswith("maturin") for r in PYPROJECT["build-system"]["requires"])
    assert any(
        r.startswith("maturin") for r in PYPROJECT["project"]["optional-dependencies"]["test"]
    )


def test_ci_never_installs_into_a_system_interpreter():
    """pip runs only under the run's venv (active or .venv) or a scratch venv made in the run."""
    commands = ci_commands()
    pip = [c for c in commands if " -m pip " in c]
    assert pip
    run_env = commands.index('export PATH="$RUN_ENV/bin:$PATH" VIRTUAL_ENV=$RUN_ENV')
    for c in pip:
        assert c.startswith(('"$BUILD_PY"', '"$USER_ENV/venv/bin/python"')) or (
            c.startswith("python -m pip") and commands.index(c) > run_env
        ), c
