"""One text per docstring of the compiled core: the Rust doc comments.

PyO3 turns the `///` comments of ``rust/python/*.rs`` into the runtime ``__doc__``; the stub
``_core.pyi`` carries copies written by ``.ci/sync_stub_docs.py``. These tests check that every
public member has a runtime docstring, that each stub docstring is its runtime text, and that
the script rewrites only docstrings.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import brachiation._core as core

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / ".ci" / "sync_stub_docs.py"


def _load_script():
    spec = importlib.util.spec_from_file_location("sync_stub_docs", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


sync = _load_script()

#: A docstring that is only a call signature, e.g. ``mass_matrix($self, q)`` or
#: ``Robot(lengths, masses, ...)``.
_SIGNATURE = re.compile(r"[\w.]+\(.*\)(\s*->.*)?")


def public_members() -> list[tuple[str, object]]:
    """Every public class and function of ``_core`` and every public attribute a class defines
    (methods, properties, static and class methods). Module constants are floats: their
    ``__doc__`` is ``float``'s, so the stub alone documents them."""
    out: list[tuple[str, object]] = []
    for name in sorted(dir(core)):
        if name.startswith("_"):
            continue
        obj = getattr(core, name)
        if inspect.isclass(obj):
            out.append((name, obj))
            for attr in sorted(vars(obj)):
                if not attr.startswith("_"):
                    out.append((f"{name}.{attr}", getattr(obj, attr)))
        elif callable(obj):
            out.append((name, obj))
    return out


def lacking_doc(doc: str | None) -> str | None:
    """Why ``doc`` is not a docstring, or None if it is one."""
    if doc is None or not doc.strip():
        return "no __doc__"
    text = inspect.cleandoc(doc)
    if "\n--\n" in f"\n{text}\n":
        return "an unstripped text signature"
    if _SIGNATURE.fullmatch(text.splitlines()[0]) and len(text.splitlines()) == 1:
        return "only a signature line"
    return None


def test_the_enumeration_sees_every_kind_of_member():
    names = dict(public_members())
    # a class, a method, a static method, a property, a function, and an exception
    for name in [
        "Robot",
        "Robot.mass_matrix",
        "Robot.paper",
        "Robot.damping",
        "simulate",
        "ShapeError",
        "ContactModel.step",
    ]:
        assert name in names, name
    assert len(names) > 150


def test_the_signature_check_can_fail():
    assert lacking_doc(None) == "no __doc__"
    assert lacking_doc("mass_matrix($self, q)") == "only a signature line"
    assert lacking_doc("Robot(lengths, masses)\n--\n\n") == "an unstripped text signature"
    assert lacking_doc("Mass matrix M(q), (n, n), kg·m².") is None


def test_every_public_member_has_a_runtime_docstring():
    missing = [
        f"{name}: {why}"
        for name, obj in public_members()
        if (why := lacking_doc(getattr(obj, "__doc__", None))) is not None
    ]
    assert not missing, (
        f"{len(missing)} public members of brachiation._core have no runtime docstring (add a "
        "`///` doc comment in rust/python/, then run `python .ci/sync_stub_docs.py`):\n"
        + "\n".join(missing)
    )


def test_the_stub_docstrings_are_the_runtime_ones():
    drifted = sync.check()
    assert not drifted, (
        f"{len(drifted)} docstrings of _core.pyi are not the runtime ones (run "
        "`python .ci/sync_stub_docs.py`):\n" + "\n".join(drifted)
    )


def _without_docstrings(tree: ast.Module) -> str:
    """The stub's tree with every docstring (and `__new__`'s `...` body) dropped."""
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if not isinstance(body, list):
            continue
        kept = [
            s
            for s in body
            if not (
                isinstance(s, ast.Expr)
                and isinstance(s.value, ast.Constant)
                and (isinstance(s.value.value, str) or s.value.value is Ellipsis)
            )
        ]
        node.body = kept  # type: ignore[attr-defined]
    return ast.dump(tree)


def test_the_script_rewrites_only_docstrings(tmp_path):
    """Spoil three docstrings of a copy of the stub (a wrong text, a missing one, one on
    `__new__`): `--check` names exactly those, and a rewrite restores them (with every other
    drifted one), leaves everything else of the file as it was, and writes it as `ruff format`
    does."""
    stub = tmp_path / "_core.pyi"
    original = sync.STUB.read_text("utf-8")
    before = set(sync.check(sync.STUB))
    text = original.replace(
        '"""Mass matrix M(q), (n, n), kg·m², symmetric positive definite. ``q``: (n,) rad."""',
        '"""A wrong text."""',
    )
    text = text.replace(
        "    def tip(self, q: ArrayLike) -> _F:\n"
        '        """Tip (swinging gripper) position (x, y), (2,), m. ``q``: (n,) rad."""\n',
        "    def tip(self, q: ArrayLike) -> _F: ...\n",
    )
    text = text.replace(
        "    def __new__(cls, center: ArrayLike, radius: float) -> Obstacle: ...\n",
        "    def __new__(cls, center: ArrayLike, radius: float) -> Obstacle:\n"
        '        """Another text."""\n',
    )
    assert text.count("A wrong text") == 1 and "Another text" in text
    stub.write_text(text, "utf-8")

    spoiled = set(sync.check(stub)) - before
    assert {line.split(":")[0] for line in spoiled} == {
        "Robot.mass_matrix",
        "Robot.tip",
        "Obstacle.__new__",
    }
    check = subprocess.run(
        [sys.executable, str(SCRIPT), "--check", "--stub", str(stub)],
        capture_output=True,
        text=True,
    )
    assert check.returncode == 1 and "Robot.mass_matrix" in check.stdout

    subprocess.run(
        [sys.executable, str(SCRIPT), "--stub", str(stub)], capture_output=True, check=False
    )
    rewritten = stub.read_text("utf-8")
    # what is left is what only Rust can fix: members without a runtime docstring
    assert set(sync.check(stub)) == {line for line in before if "no runtime docstring" in line}
    assert "A wrong text" not in rewritten and "Another text" not in rewritten
    assert _without_docstrings(ast.parse(rewritten)) == _without_docstrings(ast.parse(original))
    fmt = subprocess.run(
        [
            sys.executable,
            "-m",
            "ruff",
            "format",
            "--check",
            "--config",
            "pyproject.toml",
            str(stub),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr
    if not before:
        assert rewritten == original


@pytest.mark.parametrize(
    ("text", "indent"),
    [
        ("One line.", "    "),
        ('Ends in a quote: ``"ok"``', "        "),
        ("Two paragraphs.\n\nArgs:\n    x: a \\ backslash.", "    "),
    ],
)
def test_a_written_docstring_reads_back_as_its_text(text, indent):
    src = f"def f():\n{indent}{sync.literal(text, indent)}\n"
    if indent != "    ":
        src = f"class C:\n    def f(self):\n{indent}{sync.literal(text, indent)}\n"
    tree = ast.parse(src)
    fn = tree.body[0] if indent == "    " else tree.body[0].body[0]  # type: ignore[attr-defined]
    assert ast.get_docstring(fn) == text


def test_a_class_constant_keeps_the_stub_text():
    """``MPCSettings.FIELDS`` is a tuple, whose ``__doc__`` is ``tuple``'s: the stub's text is
    its only one, kept as it is (not replaced by ``tuple``'s, not listed as drift)."""
    found = {e.qualname: e for e in sync.entries(ast.parse(sync.STUB.read_text("utf-8")), core)}
    for name in ["MPCSettings.FIELDS", "TVLQRSettings.FIELDS", "MonitorSettings.FIELDS"]:
        e = found[name]
        assert e.stub is not None and "(name, kind)" in e.stub, name
        assert e.runtime == e.stub, name
    assert found["MPCSettings.horizon"].runtime == inspect.cleandoc(
        core.MPCSettings.horizon.__doc__
    )
