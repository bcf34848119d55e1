"""Start-up of the ``hexkit`` command: what ``--help``, ``--version`` and ``scenarios`` import, and
the version's single source. Behavioural checks in fresh interpreters, never timings."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest

import hexkit

HEAVY = ("pinocchio", "numba", "scipy", "matplotlib")
PACKAGE = Path(hexkit.__file__).parent

# Run a command in a fresh interpreter, then report its exit code, output and which heavy packages
# it loaded (sys.modules after the command, as the issue asks).
_PROBE = """
import contextlib, io, json, sys
from hexkit.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "out": out.getvalue(),
                  "heavy": [m for m in %r if m in sys.modules]}))
""" % (HEAVY,)


def _probe(*argv: str) -> dict:
    env_path = str(PACKAGE.parent)  # this checkout, not another install of hexkit
    p = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["scenarios"], ["simulate", "--help"],
                                  ["condition", "--help"], ["paper", "--help"]])
def test_light_commands_load_nothing_heavy(argv):
    """``hexkit --help``, ``--version``, ``scenarios`` and the subcommands' ``--help`` exit 0 and
    leave Pinocchio, numba, scipy and matplotlib out of sys.modules."""
    r = _probe(*argv)
    assert r["code"] == 0 and r["heavy"] == [], r


def test_scenarios_lists_names_and_descriptions_without_the_engine():
    """The light listing is the full one: every preset's name and description, one line each
    (the names come from hexkit.sim.scenarios.SCENARIOS loaded here, with the engine)."""
    from hexkit.sim.scenarios import SCENARIOS

    lines = _probe("scenarios")["out"].splitlines()
    assert len(lines) == len(SCENARIOS)
    for line, (name, s) in zip(lines, SCENARIOS.items()):
        assert line.split()[0] == name and line.endswith(s.description)


def test_version_is_the_installed_metadata():
    """``hexkit --version`` prints the version of hexkit/_version.py, and the installed
    distribution's metadata (built by setuptools from pyproject's dynamic version) agrees."""
    from hexkit._version import __version__

    assert _probe("--version")["out"].strip() == f"hexkit {__version__}"
    assert hexkit.__version__ == __version__
    try:
        assert version("hexkit") == __version__
    except PackageNotFoundError:
        pytest.skip("hexkit is not installed (running from a bare source tree)")


# Modules allowed to import the package root: none.
_ROOT_IMPORTS_LEFT: set[str] = set()


def _imports_package_root(path: Path) -> bool:
    """Whether ``path`` takes a name the root defines (``from . import __version__`` in hexkit/,
    ``from .. import load`` in a subpackage, ``from hexkit import load``); importing a submodule
    through the package (``from . import plots``) is not that."""
    depth = len(path.relative_to(PACKAGE).parts)  # hexkit/x.py: 1; hexkit/cli/x.py: 2
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and not node.module and (node.level == depth or node.level == 0):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "hexkit":
            names = [a.name for a in node.names]
        else:
            continue
        if any(not ((PACKAGE / f"{n}.py").is_file() or (PACKAGE / n).is_dir()) for n in names):
            return True
    return False


def test_no_module_imports_the_package_root():
    """No module of hexkit imports the package root (``from . import __version__``,
    ``from .. import load``): they import the defining module, so the layering has no cycle
    through hexkit/__init__.py. The few left are listed above for their owners."""
    found = {str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
             if p.name != "__init__.py" and _imports_package_root(p)}
    assert found <= _ROOT_IMPORTS_LEFT, sorted(found - _ROOT_IMPORTS_LEFT)
