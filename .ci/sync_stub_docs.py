"""Rewrite the docstrings of ``python/brachiation/_core.pyi`` from the compiled module.

The Rust doc comments of the binding (``rust/python/*.rs``: ``#[pyclass]``, ``#[pymethods]``
methods and getters, ``#[pyfunction]``) are the one source of every docstring of
``brachiation._core``: PyO3 makes them the runtime ``__doc__``, and this script copies each one
into the stub, where type checkers, editors and the API pages (``docs/_ext``) read it. The
stub's signatures, types and comments are hand-written and left as they are; only docstrings
are replaced, inserted or (for ``__new__``, whose doc comment PyO3 drops: the constructor is
documented in the class's docstring) removed.

    python .ci/sync_stub_docs.py          # rewrite the stub, then `ruff format` it
    python .ci/sync_stub_docs.py --check  # exit 1 listing the members whose texts differ
    python .ci/sync_stub_docs.py --check --diff  # ... and how (stub → runtime)

A member that has no runtime docstring keeps its stub text and is listed (in both modes): its
doc comment is missing in Rust. Module-level constants (``DEFAULT_MARGIN``) cannot carry a
runtime docstring and keep the stub's, as do class constants (``MPCSettings.FIELDS``, a
tuple: its ``__doc__`` is ``tuple``'s); so does the stub's module docstring. A stub-only class
(``_ControllerCore``) takes its members' texts from the first runtime class deriving from it.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import importlib
import inspect
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUB = ROOT / "python" / "brachiation" / "_core.pyi"
MODULE = "brachiation._core"


@dataclass
class Entry:
    """One documentable stub node and the runtime text it must carry."""

    qualname: str
    #: the class or function node, or the ``AnnAssign`` of an attribute
    node: ast.AST
    #: the docstring's ``Expr`` node in the stub, if it has one
    doc_node: ast.Expr | None
    #: the cleaned runtime text: ``None`` when the runtime object has none, ``""`` when the
    #: stub must carry none (``__new__``)
    runtime: str | None
    #: the statements of the body the docstring belongs to (for insertion)
    body: list[ast.stmt] | None

    @property
    def stub(self) -> str | None:
        if self.doc_node is None:
            return None
        return inspect.cleandoc(self.doc_node.value.value)  # type: ignore[attr-defined]


def runtime_doc(obj: object) -> str | None:
    """The cleaned ``__doc__`` of ``obj``, ``None`` if it has none (or an empty one)."""
    if obj is None:
        return None
    doc = getattr(obj, "__doc__", None)
    if not isinstance(doc, str) or not doc.strip():
        return None
    return inspect.cleandoc(doc)


def _is_constant(obj: object) -> bool:
    """Whether ``obj`` is a plain value (a class constant), which carries no docstring of its
    own: not a class, not callable, not a descriptor (a property, a method)."""
    return (
        obj is not None
        and not inspect.isclass(obj)
        and not callable(obj)
        and not hasattr(type(obj), "__get__")
    )


def _docstring_expr(body: list[ast.stmt]) -> ast.Expr | None:
    if body and isinstance(body[0], ast.Expr):
        v = body[0].value
        if isinstance(v, ast.Constant) and isinstance(v.value, str):
            return body[0]
    return None


def _attr_doc(body: list[ast.stmt], i: int) -> ast.Expr | None:
    """The string literal right after the attribute annotation ``body[i]``, if any."""
    if i + 1 < len(body):
        return _docstring_expr(body[i + 1 : i + 2])
    return None


def _member(cls: type, name: str) -> object | None:
    """``cls.name`` as defined by the class (a descriptor for properties), or ``None``."""
    for klass in cls.__mro__:
        if name in vars(klass):
            return getattr(cls, name)
    return None


def entries(tree: ast.Module, core: object) -> list[Entry]:
    """Every class, function, method, property and annotated attribute of the stub."""
    out: list[Entry] = []
    classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            obj = getattr(core, node.name, None)
            out.append(
                Entry(node.name, node, _docstring_expr(node.body), runtime_doc(obj), node.body)
            )
        elif isinstance(node, ast.ClassDef):
            runtime_cls = getattr(core, node.name, None)
            if runtime_cls is None and node.name.startswith("_"):
                # a stub-only base (its own docstring is the stub's): its members as the first
                # runtime class deriving from it has them
                derived = [
                    getattr(core, c.name, None)
                    for c in classes
                    if any(isinstance(b, ast.Name) and b.id == node.name for b in c.bases)
                ]
                runtime_cls = next((c for c in derived if c is not None), None)
            else:
                doc = _docstring_expr(node.body)
                out.append(Entry(node.name, node, doc, runtime_doc(runtime_cls), node.body))
            for i, m in enumerate(node.body):
                if isinstance(m, ast.FunctionDef):
                    name = m.name
                    if name == "__new__":
                        # PyO3 drops the doc comment of `#[new]`: the class docstring is the
                        # constructor's, and `__new__` carries none.
                        out.append(
                            Entry(f"{node.name}.{name}", m, _docstring_expr(m.body), "", m.body)
                        )
                        continue
                    if name.startswith("__") and name.endswith("__"):
                        continue
                    obj = _member(runtime_cls, name) if runtime_cls is not None else None
                    out.append(
                        Entry(
                            f"{node.name}.{name}",
                            m,
                            _docstring_expr(m.body),
                            runtime_doc(obj),
                            m.body,
                        )
                    )
                elif isinstance(m, ast.AnnAssign) and isinstance(m.target, ast.Name):
                    name = m.target.id
                    obj = _member(runtime_cls, name) if runtime_cls is not None else None
                    doc = _attr_doc(node.body, i)
                    if _is_constant(obj):
                        # its `__doc__` is its type's: the stub's text is the only one
                        text = None if doc is None else inspect.cleandoc(doc.value.value)  # type: ignore[attr-defined]
                    else:
                        text = runtime_doc(obj)
                    out.append(Entry(f"{node.name}.{name}", m, doc, text, None))
    return out


def drift(entries_: list[Entry], diff: bool = False) -> list[str]:
    """One line per member whose stub docstring is not its runtime one (with ``diff``, each
    text difference follows its line, stub first)."""
    lines = []
    for e in entries_:
        if diff and e.stub is not None and e.runtime and e.stub != e.runtime:
            lines.append(f"{e.qualname}: the stub's docstring differs from the runtime one")
            lines.extend(
                "    " + ln
                for ln in difflib.unified_diff(
                    e.stub.splitlines(), e.runtime.splitlines(), "stub", "runtime", lineterm=""
                )
            )
            continue
        if e.runtime is None:
            lines.append(f"{e.qualname}: no runtime docstring (add a `///` doc comment in Rust)")
        elif e.runtime == "":
            if e.doc_node is not None:
                lines.append(
                    f"{e.qualname}: the stub documents `__new__`; the constructor's text belongs "
                    "in the class's Rust doc comment (PyO3 drops the doc of `#[new]`)"
                )
        elif e.stub is None:
            lines.append(f"{e.qualname}: the stub has no docstring")
        elif e.stub != e.runtime:
            lines.append(f"{e.qualname}: the stub's docstring differs from the runtime one")
    return lines


def check(stub: Path = STUB) -> list[str]:
    """The drifted members of ``stub`` against the importable compiled module."""
    core = importlib.import_module(MODULE)
    return drift(entries(ast.parse(stub.read_text("utf-8")), core))


def literal(text: str, indent: str) -> str:
    """``text`` as a triple-quoted docstring at ``indent``, as ``ruff format`` writes it."""
    body = text.replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    if body.endswith('"'):
        body = body[:-1] + '\\"'
    lines = body.split("\n")
    if len(lines) == 1:
        return f'"""{body}"""'
    rest = [f"{indent}{ln}" if ln else "" for ln in lines[1:]]
    return '"""' + lines[0] + "\n" + "\n".join(rest) + f'\n{indent}"""'


def _offset(line_starts: list[int], lineno: int, col: int, lines: list[bytes]) -> int:
    """Character offset of the AST position (1-based line, UTF-8 byte column)."""
    return line_starts[lineno - 1] + len(lines[lineno - 1][:col].decode("utf-8"))


def rewrite(source: str, entries_: list[Entry]) -> str:
    """``source`` with every docstring of ``entries_`` set to its runtime text."""
    src_lines = source.splitlines(keepends=True)
    byte_lines = [ln.encode("utf-8") for ln in src_lines]
    starts = [0]
    for ln in src_lines:
        starts.append(starts[-1] + len(ln))

    def pos(lineno: int, col: int) -> int:
        return _offset(starts, lineno, col, byte_lines)

    edits: list[tuple[int, int, str]] = []  # (start, end, replacement)
    for e in entries_:
        if e.runtime is None or e.stub == e.runtime or (e.runtime == "" and e.doc_node is None):
            continue
        node = e.node
        if isinstance(node, ast.AnnAssign):
            indent = " " * node.col_offset
        else:
            indent = " " * (node.col_offset + 4)  # type: ignore[attr-defined]
        if e.doc_node is not None:
            d = e.doc_node
            start, end = pos(d.lineno, d.col_offset), pos(d.end_lineno, d.end_col_offset)  # type: ignore[arg-type]
            if e.runtime == "":
                # the docstring goes; an otherwise empty body becomes `...`
                assert e.body is not None
                if len(e.body) == 1:
                    edits.append((start, end, "..."))
                else:
                    line_start = starts[d.lineno - 1]
                    line_end = starts[d.end_lineno]  # type: ignore[index]
                    edits.append((line_start, line_end, ""))
                continue
            edits.append((start, end, literal(e.runtime, indent)))
            continue
        # insert a docstring
        text = literal(e.runtime, indent)
        if isinstance(node, ast.AnnAssign):
            at = pos(node.end_lineno, node.end_col_offset)  # type: ignore[arg-type]
            edits.append((at, at, f"\n{indent}{text}"))
            continue
        assert e.body is not None
        first = e.body[0]
        is_ellipsis = (
            len(e.body) == 1
            and isinstance(first, ast.Expr)
            and isinstance(first.value, ast.Constant)
            and first.value.value is Ellipsis
        )
        if is_ellipsis:
            start = pos(first.lineno, first.col_offset)
            end = pos(first.end_lineno, first.end_col_offset)  # type: ignore[arg-type]
            if source[starts[first.lineno - 1] : start].strip():
                # `def f(self) -> int: ...` → the docstring on its own line
                while start > 0 and source[start - 1] == " ":
                    start -= 1
                edits.append((start, end, f"\n{indent}{text}"))
            else:
                edits.append((start, end, text))
        else:
            at = starts[first.lineno - 1]
            edits.append((at, at, f"{indent}{text}\n"))
    out = source
    for start, end, new in sorted(edits, reverse=True):
        out = out[:start] + new + out[end:]
    return out


def ruff_format(path: Path) -> None:
    """``ruff format`` the stub, with the project's settings (pyproject.toml)."""
    config = ROOT / "pyproject.toml"  # also for a copy of the stub outside the repository
    subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--quiet", "--config", str(config), str(path)],
        check=True,
        cwd=ROOT,
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only list the drifted members")
    p.add_argument("--diff", action="store_true", help="with --check: show each difference")
    p.add_argument("--stub", type=Path, default=STUB, help="the stub file (default: %(default)s)")
    args = p.parse_args(argv)
    core = importlib.import_module(MODULE)
    source = args.stub.read_text("utf-8")
    found = entries(ast.parse(source), core)
    drifted = drift(found, diff=args.diff)
    if args.check:
        for line in drifted:
            print(line)
        count = sum(not line.startswith(" ") for line in drifted)
        if drifted:
            print(
                f"{count} docstrings of {args.stub.name} differ from {MODULE}'s: "
                "run `python .ci/sync_stub_docs.py`",
                file=sys.stderr,
            )
        return 1 if drifted else 0
    new = rewrite(source, found)
    if new != source:
        args.stub.write_text(new, "utf-8")
        ruff_format(args.stub)
    left = drift(entries(ast.parse(args.stub.read_text("utf-8")), core))
    for line in left:
        print(line)
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
