"""Sphinx glue for the brachiation site: API pages from the public names, stubs, result tables.

- ``.. brachiation-api::`` writes one autodoc entry for every name in ``brachiation.__all__``,
  grouped as ``API_GROUPS`` says (a public name missing from the groups is a build error), so the
  reference cannot fall behind the package and survives modules being moved: every page and every
  cross-reference uses the public ``brachiation.NAME``.
- Objects of the compiled core (``brachiation._core``) carry no annotations; their signatures
  come from the hand-written stubs ``_core.pyi`` (what type checkers read), parsed with
  :mod:`ast`, and so do their docstrings, which are copies of the runtime ones (the Rust doc
  comments, copied by ``.ci/sync_stub_docs.py``).
- A reference written against a module path (``brachiation.plan.Plan``) resolves to the public
  name when there is one.
- ``.. results-table:: NAME`` renders a table from ``benchmarks/results/*.json`` at build time
  (see ``results_tables.py``), so no number on the results page is typed by hand.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from importlib import resources
from typing import ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.addnodes import pending_xref
from sphinx.ext.napoleon import Config as NapoleonConfig
from sphinx.ext.napoleon.docstring import GoogleDocstring
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

logger = logging.getLogger(__name__)

#: Sections of the API page and the public names each one lists, in order.
API_GROUPS: dict[str, list[str]] = {
    "Model and simulation": [
        "Robot",
        "simulate",
        "Obstacle",
        "FreeBody",
        "ContactModel",
        "ContactEvent",
        "BodyTrajectory",
    ],
    "Planning": ["plan", "Planner", "Plan", "freefall_time"],
    "Tracking": [
        "track",
        "Run",
        "Push",
        "Pulse",
        "MPC",
        "NMPC",
        "TVLQR",
        "PDFeedforward",
        "OpenLoop",
    ],
    "Real sensors and motors": ["Sensors", "Actuators"],
    "Re-planning": ["Replanner", "Replan", "MonitorSettings"],
    "Logs and identification": ["Log", "identify", "Identification"],
    "Catching the bar and ladders": ["Bar", "Catch", "traverse", "ladder", "Traversal"],
    "Replay pages and other simulators": ["write_html", "replay_in_mujoco"],
    "Errors": [
        "BrachiationError",
        "ShapeError",
        "NonFiniteError",
        "ParameterError",
        "UnreachableTargetError",
        "ModelFileError",
        "FileFormatError",
        "PlanFileError",
        "RunFileError",
        "LogError",
        "ConfigError",
        "MissingDependencyError",
        "StateError",
        "NotResetError",
        "SolverError",
        "PlanningError",
        "TraversalError",
        "IdentificationError",
    ],
}

# Stub annotations as the page shows them (``_F`` is the stubs' alias of a float64 array).
_STUB_NAMES = {
    "_F": "numpy.ndarray",
    "ArrayLike": "numpy.typing.ArrayLike",
    "NDArray": "numpy.typing.NDArray",
    "Sequence": "collections.abc.Sequence",
    "Any": "typing.Any",
    "np": "numpy",
}


class _Rename(ast.NodeTransformer):
    def visit_Name(self, node: ast.Name) -> ast.AST:
        new = _STUB_NAMES.get(node.id)
        return ast.parse(new, mode="eval").body if new else node


def _annotation(node: ast.expr | None) -> str | None:
    return None if node is None else ast.unparse(_Rename().visit(node))


def _signature(fn: ast.FunctionDef, drop_first: bool) -> tuple[str, str | None]:
    """``(args)`` and the return annotation of a stub function, annotations renamed."""
    args = fn.args
    for a in [*args.posonlyargs, *args.args, *args.kwonlyargs]:
        a.annotation = _Rename().visit(a.annotation) if a.annotation else None
    if drop_first:
        first = (args.posonlyargs or args.args)[0]
        if first in args.posonlyargs:
            args.posonlyargs = args.posonlyargs[1:]
        else:
            args.args = args.args[1:]
    return f"({ast.unparse(args)})", _annotation(fn.returns)


def parse_stubs() -> dict[str, dict]:
    """Every class, function, method and property of ``_core.pyi`` by qualified name:
    ``{"doc": str | None, "args": str | None, "returns": str | None, "kind": str}``."""
    text = resources.files("brachiation").joinpath("_core.pyi").read_text("utf-8")
    out: dict[str, dict] = {}
    for node in ast.parse(text).body:
        if isinstance(node, ast.FunctionDef):
            args, ret = _signature(node, drop_first=False)
            out[node.name] = {"doc": ast.get_docstring(node), "args": args, "returns": ret}
            out[node.name]["kind"] = "function"
        elif isinstance(node, ast.ClassDef):
            entry = {"doc": ast.get_docstring(node), "args": None, "returns": None}
            entry["kind"] = "class"
            out[node.name] = entry
            for m in node.body:
                if not isinstance(m, ast.FunctionDef):
                    continue
                decorators = {ast.unparse(d) for d in m.decorator_list}
                static = "staticmethod" in decorators
                args, ret = _signature(m, drop_first=not static)
                kind = "property" if "property" in decorators else "method"
                doc = ast.get_docstring(m)
                if m.name == "__new__":
                    entry["args"], entry["new_doc"] = args, doc
                    continue
                out[f"{node.name}.{m.name}"] = {
                    "doc": doc,
                    "args": None if kind == "property" else args,
                    "returns": ret,
                    "kind": kind,
                }
    return out


def _stub_key(name: str) -> str | None:
    """``brachiation.Robot.tip`` → ``Robot.tip`` when ``Robot`` comes from the compiled core."""
    parts = name.split(".")
    if parts[0] != "brachiation" or len(parts) < 2:
        return None
    top = getattr(importlib.import_module("brachiation"), parts[1], None)
    if getattr(top, "__module__", None) != "brachiation._core":
        return None
    return ".".join(parts[1:])


def process_signature(app, what, name, obj, options, signature, return_annotation):
    key = _stub_key(name)
    entry = app.env.brachiation_stubs.get(key) if key else None
    if entry is None or entry["args"] is None:
        if signature and "<factory>" in signature:
            # a dataclass field with default_factory: show it as "..." (valid Python, so the
            # signature parses and its annotations link)
            return (signature.replace("<factory>", "..."), return_annotation)
        return None
    return (entry["args"], entry["returns"])


#: Google-style sections (``Args:``, ``Returns:``, ``Raises:``) as the stubs and docstrings
#: write them; ``Parameters (SI units):`` is the planner's name for ``Args:``.
NAPOLEON = NapoleonConfig(
    napoleon_google_docstring=True,
    napoleon_numpy_docstring=False,
    napoleon_use_rtype=False,
    napoleon_custom_sections=[("Parameters (SI units)", "params_style")],
)


def process_docstring(app, what, name, obj, options, lines):
    """Core objects get the stubs' docstring; every docstring then goes through napoleon's
    Google-style parser, as a function's even for properties (napoleon would read a property's
    "Wall times (s) of the last step: …" as a type followed by a description)."""
    key = _stub_key(name)
    entry = app.env.brachiation_stubs.get(key) if key else None
    if entry is not None:
        text = "\n\n".join(d for d in (entry["doc"], entry.get("new_doc")) if d)
        if text:
            lines[:] = [*inspect.cleandoc(text).splitlines(), ""]
    # "Parameters (SI units):" is the house name of a Google "Args:" section (napoleon's section
    # headers are words only).
    for i, line in enumerate(lines):
        if line.strip() == "Parameters (SI units):":
            lines[i] = line.replace("Parameters (SI units):", "Args:")
            lines[i:i] = ["Arguments are in SI units.", ""]
            break
    kind = "function" if what in ("property", "attribute") else what
    parsed = GoogleDocstring(lines, NAPOLEON, app, kind, name, obj, options).lines()
    lines[:] = parsed


def skip_member(app, what, name, obj, skip, options):
    """Members of core classes: exactly those the stubs declare; never dunders."""
    qual = getattr(obj, "__qualname__", None)
    owner = getattr(obj, "__objclass__", None)
    if owner is not None and getattr(owner, "__module__", None) == "brachiation._core":
        qual = f"{owner.__name__}.{name}"
    elif not (isinstance(qual, str) and qual.endswith(f".{name}")):
        return None
    cls = qual.split(".")[0]
    core_cls = getattr(importlib.import_module("brachiation._core"), cls, None)
    if core_cls is None or not inspect.isclass(core_cls):
        return None
    if name.startswith("_"):
        return True
    return qual not in app.env.brachiation_stubs


def resolve_public(app, env, node: pending_xref, contnode):
    """``brachiation.<module>.<Name>`` (or a bare ``Name``) → the public ``brachiation.Name``."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    import brachiation

    parts = target.split(".")
    for i in range(len(parts)):
        if parts[i] in brachiation.__all__ and (i == 0 or parts[0] == "brachiation"):
            public = ".".join(["brachiation", *parts[i:]])
            domain = env.get_domain("py")
            for role in ("obj", "class", "func", "meth", "attr", "exc"):
                ref = domain.resolve_xref(
                    env, node["refdoc"], app.builder, role, public, node, contnode
                )
                if ref is not None:
                    return ref
            return None
    return None


class ApiDirective(SphinxDirective):
    """Autodoc entries for every public name, in ``API_GROUPS`` order."""

    has_content = False

    def run(self):
        import brachiation

        public = list(brachiation.__all__)
        grouped = [n for names in API_GROUPS.values() for n in names]
        stale = sorted(set(grouped) - set(public))
        missing = [n for n in public if n not in grouped]
        if stale or missing:
            raise self.error(
                f"API_GROUPS is out of date: not public {stale}, public but not grouped {missing} "
                "(docs/_ext/brachiation_docs.py)"
            )
        lines: list[str] = []
        for title, names in API_GROUPS.items():
            lines += [title, "-" * len(title), ""]
            for name in names:
                obj = getattr(brachiation, name)
                if inspect.isclass(obj) and issubclass(obj, BaseException):
                    lines += [f".. autoexception:: brachiation.{name}", "   :show-inheritance:"]
                elif inspect.isclass(obj):
                    lines += [f".. autoclass:: brachiation.{name}", "   :members:"]
                else:
                    lines += [f".. autofunction:: brachiation.{name}"]
                lines.append("")
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="brachiation-api"), node)
        return node.children


class ResultsTable(SphinxDirective):
    """``.. results-table:: NAME`` → a table built from ``benchmarks/results/*.json``."""

    required_arguments = 1
    option_spec: ClassVar[dict] = {"caption": directives.unchanged}

    def run(self):
        import results_tables

        name = self.arguments[0]
        make = results_tables.TABLES.get(name)
        if make is None:
            raise self.error(
                f"unknown results table {name!r}; known: {sorted(results_tables.TABLES)}"
            )
        rows, sources = make(results_tables.load)
        for src in sources:
            self.env.note_dependency(str(results_tables.RESULTS / src))
        caption = self.options.get("caption", "")
        lines = [f".. list-table:: {caption}", "   :header-rows: 1", ""]
        for row in rows:
            lines.append(f"   * - {row[0]}")
            lines += [f"     - {cell}" for cell in row[1:]]
        lines += ["", "*Read at build time from* " + ", ".join(f"``{s}``" for s in sources) + "."]
        node = nodes.container()
        self.state.nested_parse(StringList(lines, source=f"results-table {name}"), 0, node)
        return node.children


class GalleryOrder:
    """sphinx-gallery sort key: the paper's experiments in its order, then those beyond it."""

    ORDER = (
        "plot_tracking.py",
        "plot_avoidance.py",
        "plot_robustness.py",
        "plot_monte_carlo.py",
        "plot_sweep.py",
        "plot_ladder.py",
    )

    def __init__(self, src_dir: str):
        self.src_dir = src_dir

    def __call__(self, filename: str) -> tuple[int, str]:
        rank = self.ORDER.index(filename) if filename in self.ORDER else len(self.ORDER)
        return (rank, filename)

    def __repr__(self) -> str:  # sphinx-gallery caches the configuration by its repr
        return f"GalleryOrder({self.ORDER})"


def _init_stubs(app):
    app.env.brachiation_stubs = parse_stubs()


def setup(app):
    app.connect("builder-inited", _init_stubs)
    app.connect("autodoc-process-signature", process_signature)
    app.connect("autodoc-process-docstring", process_docstring)
    app.connect("autodoc-skip-member", skip_member)
    app.connect("missing-reference", resolve_public)
    app.add_directive("brachiation-api", ApiDirective)
    app.add_directive("results-table", ResultsTable)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
