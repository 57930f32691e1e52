"""The package's shape: every module imports, no import cycle between its modules (a small AST
walk over python/brachiation, function-level imports included), no module named like a public
function, no Python file over 500 lines without a comment at its top saying why, no
function-local import without a ``# local:`` comment saying why (an optional or heavy
dependency, or a cycle)."""

import ast
import importlib
from pathlib import Path

import pytest

import brachiation as br

ROOT = Path(br.__file__).parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict) -> set[str]:
    """Package modules ``name`` imports anywhere in its file (``brachiation._core`` excluded:
    it is the compiled extension, which imports nothing back)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            for a in node.names:
                sub = f"{base}.{a.name}"
                if sub != "brachiation._core":
                    found.add(sub if sub in modules else base)
    return {m for m in found if m in modules and m != name}


def test_every_module_imports():
    for name in _modules():
        if name.endswith("__main__"):  # runs the CLI when imported
            continue
        assert importlib.import_module(name).__name__ == name


def test_no_import_cycle():
    modules = _modules()
    graph = {m: _imports(m, p, modules) for m, p in modules.items()}
    assert graph["brachiation.player"] >= {"brachiation.runs"}  # the walk sees edges
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for d in sorted(graph[m]):
            assert state.get(d) != 1, "import cycle: " + " → ".join([*stack, m, d])
            if d not in state:
                visit(d, [*stack, m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


# The README's Layout, bottom-up: a module imports only from its own layer or those before it.
LAYERS = [
    ["errors", "validate", "catching", "chain", "schema"],
    ["io", "symbolic", "sensing"],
    ["planning"],
    ["control", "replan", "runs", "closedloop", "logs", "identification"],
    ["traversal", "export", "config"],
    ["plots", "player", "animate", "flags"],
    ["experiments", "cli", "__main__"],
]


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return len(LAYERS)  # the package itself: the public face, on top of everything
    return next(i for i, names in enumerate(LAYERS) if parts[1] in names)


def test_layers_import_only_downward():
    modules = _modules()
    for m, path in modules.items():
        for d in _imports(m, path, modules):
            assert _layer(d) <= _layer(m), f"{m} (layer {_layer(m)}) imports {d} ({_layer(d)})"


def test_no_module_is_named_like_a_public_function():
    names = {m.rpartition(".")[2] for m in _modules()}
    functions = {k for k in br.__all__ if callable(getattr(br, k)) and k[0].islower()}
    assert not names & functions, names & functions
    assert isinstance(importlib.import_module("brachiation").simulate, type(len))  # Rust


def test_files_stay_short_or_say_why():
    for name, path in _modules().items():
        lines = path.read_text().splitlines()
        if len(lines) > 500:
            head = "\n".join(lines[:15]).lower()
            assert "500 lines" in head, f"{name} has {len(lines)} lines and no reason at its top"


def test_the_paths_from_before_the_closedloop_split_still_import():
    from brachiation import closedloop, replan, runs

    assert br.Run is runs.Run is closedloop.Run and br.Push is closedloop.Push
    assert br.track is closedloop.track and br.Replanner is replan.Replanner
    assert closedloop.MISS_TOLERANCE == runs.MISS_TOLERANCE and closedloop.FORMAT == runs.FORMAT


LOCAL_IMPORTS_PENDING: set[str] = set()
"""Modules whose function-local imports are not yet hoisted or explained: their case is a
strict xfail, so fixing one fails until it is taken off this list (none left)."""


def _unexplained_local_imports(path: Path) -> list[str]:
    """Imports inside function bodies with no ``# local:`` comment on their line or the line
    above (consecutive imports share the comment of the first)."""
    lines = path.read_text().splitlines()
    found = []
    for fn in ast.walk(ast.parse("\n".join(lines))):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        imports = [n for n in ast.walk(fn) if isinstance(n, ast.Import | ast.ImportFrom)]
        ends = {n.end_lineno: n.lineno for n in imports}
        for node in imports:
            first = node.lineno
            while first - 1 in ends:  # the start of a block of consecutive imports
                first = ends[first - 1]
            said = [lines[node.lineno - 1], *lines[max(first - 2, 0) : first]]
            if not any("# local:" in text for text in said):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            m,
            marks=pytest.mark.xfail(strict=True, reason="cli.py is hoisted in another change"),
        )
        if m in LOCAL_IMPORTS_PENDING
        else m
        for m in _modules()
    ],
)
def test_function_local_imports_say_why(name):
    assert _unexplained_local_imports(_modules()[name]) == []


def test_the_local_import_check_sees_a_bare_one_and_its_excuse(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import os\n\n\ndef f():\n    import json\n    from a import b\n\n\n"
        "def g():\n    # local: cycle with m2\n    import json\n    from a import b\n"
        "    import c  # local: optional\n"
    )
    assert _unexplained_local_imports(src) == ["m.py:5: import json", "m.py:6: from a import b"]
