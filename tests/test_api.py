"""Tests of the public API surface: hexkit.__all__ and the core modules' __all__."""

from __future__ import annotations

import importlib

import pytest
from packaging.version import Version

import hexkit

CORE_MODULES = ["model.params", "model.urdf", "model.loader", "model.kinematics", "model.dynamics", "model.newton_euler",
                "model.effectiveness", "errors"]


@pytest.mark.parametrize("name", hexkit.__all__)
def test_public_name_imports(name):
    """Every name in hexkit.__all__ is importable from hexkit (``from hexkit import name``)."""
    ns: dict = {}
    exec(f"from hexkit import {name}", ns)
    assert ns[name] is getattr(hexkit, name)


def test_all_is_sorted_and_unique():
    """hexkit.__all__ is sorted (plain string order, as STYLE.md asks) and has no duplicates."""
    assert hexkit.__all__ == sorted(hexkit.__all__)
    assert len(set(hexkit.__all__)) == len(hexkit.__all__)


@pytest.mark.parametrize("module", CORE_MODULES)
def test_core_module_all_names_exist(module):
    """Each core module's __all__ is sorted and every listed name exists in the module."""
    mod = importlib.import_module(f"hexkit.{module}")
    assert mod.__all__ == sorted(mod.__all__)
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"hexkit.{module}.__all__ lists missing names {missing}"


def test_errors_derive_from_hexkit_error():
    """Every exception class in hexkit.errors derives from HexkitError."""
    from hexkit import errors

    for name in errors.__all__:
        assert issubclass(getattr(errors, name), errors.HexkitError), name


def test_version_is_pep440():
    """hexkit.__version__ parses as a PEP 440 version."""
    assert Version(hexkit.__version__) >= Version("0.0.0")


def test_importing_hexkit_loads_nothing_heavy():
    """`import hexkit` (what `hexkit --help` and `--version` need) loads neither Pinocchio nor
    numba nor scipy: the public names load lazily (checked in a fresh interpreter)."""
    import subprocess
    import sys

    code = ("import sys, hexkit; hexkit.__version__; "
            "print(','.join(m for m in ('pinocchio', 'numba', 'scipy', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", out
