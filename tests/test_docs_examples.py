"""The Python examples of the documentation's pages run as written (so they cannot rot).

Each ``.. code-block:: python`` of ``docs/*.rst`` and ``docs/guide/*.rst`` runs in a fresh copy
of one namespace that holds what the guide's prose assumes: ``robot`` (the paper's), ``q0``,
``plan`` (the tracking swing), ``run`` (its MPC run) and ``q`` (the run's joint trajectory).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import brachiation as br

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = sorted([*DOCS.glob("*.rst"), *(DOCS / "guide").glob("*.rst")])
BLOCK = re.compile(r"\.\. code-block:: python\n\n((?:   .*\n|\n)+)")
BLOCKS = [
    (page, i, "\n".join(line[3:] for line in m.group(1).splitlines()))
    for page in PAGES
    for i, m in enumerate(BLOCK.finditer(page.read_text("utf-8")))
]


@pytest.fixture(scope="module")
def namespace() -> dict:
    robot = br.Robot.paper()
    q0 = np.array([-2.35, 0.0, -1.55, 0.0])
    plan = br.plan(robot, q0, target=(0.8, 0.0))
    run = br.track(robot, plan, controller=br.MPC(robot))
    return {"np": np, "br": br, "robot": robot, "q0": q0, "plan": plan, "run": run, "q": run.q}


def test_the_pages_have_examples():
    assert len(BLOCKS) >= 10
    assert {p.name for p, _, _ in BLOCKS} >= {"getting_started.rst", "external.rst"}


@pytest.mark.parametrize(
    ("page", "i", "code"), BLOCKS, ids=[f"{p.relative_to(DOCS)}:{i}" for p, i, _ in BLOCKS]
)
def test_docs_example_runs(page, i, code, namespace, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples may write files
    exec(compile(code, f"{page.name} block {i}", "exec"), dict(namespace))
