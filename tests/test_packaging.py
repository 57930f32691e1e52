"""Packaging: one version everywhere, and an sdist that holds what the build needs, nothing else.

The wheel itself is built from the sdist, audited and installed on a PATH without Rust by
``.ci/run`` (a build takes minutes; the suite runs against that installed wheel).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tarfile
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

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


@pytest.mark.skipif(shutil.which("maturin") is None, reason="needs maturin (pip install maturin)")
def test_sdist_holds_what_the_build_needs_and_nothing_else(tmp_path):
    subprocess.run(
        ["maturin", "sdist", "--out", str(tmp_path)],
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
