"""The documents name what exists: the module list of docs/architecture.md is the one the modules'
docstrings give, and every ``hexkit/...`` path (and ``tests/``, ``examples/``, ... path) and
``hexkit.x.y`` name in README.md and docs/*.md is in the repository. Checked by parsing the sources (ast), nothing of hexkit imported."""

from __future__ import annotations

import ast
import difflib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hexkit"
DOCS = [ROOT / "README.md", ROOT / "urdf" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
REGENERATE = "regenerate it with `python docs/gen_architecture.py` (from the repository root)"


def _generator():
    spec = importlib.util.spec_from_file_location("gen_architecture", ROOT / "docs" / "gen_architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _doc_id(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_architecture_module_list_is_current():
    """docs/architecture.md's module list is exactly what docs/gen_architecture.py generates from
    the modules' docstrings today (one line per module of hexkit/, each with a docstring)."""
    gen = _generator()
    page = gen.PAGE.read_text()
    assert gen.BEGIN in page and gen.END in page, f"the module-list markers are missing; {REGENERATE}"
    expected = gen.render(page)
    diff = "\n".join(difflib.unified_diff(page.splitlines(), expected.splitlines(), "docs/architecture.md",
                                          "generated", lineterm="", n=0))
    assert page == expected, f"the module list of docs/architecture.md is stale; {REGENERATE}:\n{diff}"
    listed = re.findall(r"^\s*- `(hexkit/[\w/]+\.py)`", page, flags=re.M)
    on_disk = sorted(f.relative_to(ROOT).as_posix() for f in PACKAGE.rglob("*.py") if "__pycache__" not in f.parts)
    assert sorted(listed) == on_disk
    assert "(no module docstring)" not in page, "a module has no docstring"


def test_summary_is_the_first_sentence_in_markdown():
    """The generator's summary: the first sentence of the first paragraph on one line, not cut at
    "Eq. (10)", with Sphinx roles (short form with ~) and double backticks as code spans."""
    summary = _generator()._summary
    doc = ("Inverse of Eq. (10) with :class:`~hexkit.model.loader.HexapodModel` and\n"
           ":mod:`hexkit.sim`, ``x``. Second sentence.\n\nSecond paragraph.")
    assert summary(doc) == "Inverse of Eq. (10) with `HexapodModel` and `hexkit.sim`, `x`."
    assert summary("When does it stop? A model of it.") == "When does it stop?"


def _paths(text: str) -> set[str]:
    """Repository paths (``hexkit/``, ``tests/``, ``benchmarks/``, ``examples/``, ``apps/``, ``urdf/``)
    named in ``text``, cache directories and glob patterns cut back to the directory that holds them."""
    out = set()
    for m in re.finditer(r"(?<![\w/.-])(?:hexkit|tests|benchmarks|examples|apps|urdf)/[\w./*-]*", text):
        path = m.group(0).rstrip(".")
        path = re.split(r"/(?:__pycache__|[^/]*\*)", path)[0]
        out.add(path)
    return out


@pytest.mark.parametrize("doc", DOCS, ids=_doc_id)
def test_paths_named_in_the_docs_exist(doc):
    """Every ``hexkit/x/y.py`` file and ``hexkit/x/`` directory (and every ``tests/...``,
    ``examples/...`` path) a document names exists."""
    missing = sorted(p for p in _paths(doc.read_text())
                     if not ((ROOT / p).is_dir() if p.endswith("/") else (ROOT / p).exists()))
    assert missing == [], f"{_doc_id(doc)} names paths that do not exist: {missing}"


def test_path_finder():
    """The path finder: files, directories, cache globs and sentence ends; a path inside another
    (``apps/hexkit/x.py``) is one path, and ``model/urdf.py`` is not a repository path."""
    text = ("see `hexkit/model/loader.py`. and hexkit/arms/, delete `hexkit/_kernel/__pycache__/*.nbi`, "
            "or hexkit/io.py. not apps/hexkit/x.py nor model/urdf.py; tests/sim/test_engine.py")
    assert _paths(text) == {"hexkit/model/loader.py", "hexkit/arms/", "hexkit/_kernel", "hexkit/io.py",
                            "apps/hexkit/x.py", "tests/sim/test_engine.py"}


def _module_file(module: str) -> Path | None:
    base = ROOT.joinpath(*module.split("."))
    for f in (base / "__init__.py", base.with_suffix(".py")):
        if f.is_file():
            return f
    return None


def _definitions(tree: ast.AST) -> dict[str, ast.AST]:
    """Names bound at the top level of a module or class body; a name imported from elsewhere
    counts only where the module's ``__all__`` lists it (an import is not a place to take it from)."""
    out, imported = {}, {}
    for n in tree.body:
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out[n.name] = n
        elif isinstance(n, (ast.Assign, ast.AnnAssign)):
            for t in n.targets if isinstance(n, ast.Assign) else [n.target]:
                for name in ast.walk(t):
                    if isinstance(name, ast.Name):
                        out[name.id] = n
        elif isinstance(n, ast.ImportFrom):
            imported.update({a.asname or a.name: n for a in n.names})
    try:
        listed = set(ast.literal_eval(out["__all__"].value))
    except (KeyError, ValueError):  # no __all__, or a package's lazy one (see _lazy_names)
        listed = set()
    out.update({name: n for name, n in imported.items() if name in listed})
    return out


def _lazy_names(tree: ast.AST) -> dict[str, str]:
    for n in ast.walk(tree):
        if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "attach":
            return ast.literal_eval(n.args[1])
    return {}


def _resolves(dotted: str) -> bool:
    """Whether ``hexkit.a.b.c`` names a module, a package's lazy name, or a top-level definition
    of a module (and, one level down, a class's attribute)."""
    parts = dotted.split(".")
    module, rest = parts[0], parts[1:]
    while True:
        f = _module_file(module)
        if f is None:
            return False
        if not rest:
            return True
        if _module_file(f"{module}.{rest[0]}"):
            module, rest = f"{module}.{rest[0]}", rest[1:]
            continue
        tree = ast.parse(f.read_text())
        lazy = _lazy_names(tree)
        if rest[0] in lazy:
            module = f"{module}.{lazy[rest[0]]}"
            continue
        node = _definitions(tree).get(rest[0])
        if node is None:
            return False
        if len(rest) == 1 or not isinstance(node, ast.ClassDef):
            return True  # an attribute of a function's result or of an imported name is not checked
        return rest[1] in _definitions(node)


@pytest.mark.parametrize("doc", DOCS, ids=_doc_id)
def test_dotted_names_in_the_docs_resolve(doc):
    """Every ``hexkit.x.y`` module or name a document gives is defined where it says (a moved
    module or a removed re-export shows up here)."""
    names = set(re.findall(r"(?<![\w/.-])hexkit(?:\.\w+)+", doc.read_text()))
    assert sorted(n for n in names if not _resolves(n)) == [], _doc_id(doc)


def test_name_resolver():
    """The resolver follows modules, lazy names and class attributes, and refuses old paths."""
    assert _resolves("hexkit.SimResult.load")
    assert _resolves("hexkit.model.ConstrainedDynamics")
    assert _resolves("hexkit.sim.loops")
    assert not _resolves("hexkit.commands.paper")
    assert not _resolves("hexkit.sim.simulation.SimResult")
    assert not _resolves("hexkit.SimResult.no_such_method")
