"""Tests of hexkit.io's one JSON writer and the provenance every JSON output carries."""

from __future__ import annotations

import json

import numpy as np

from hexkit import io as hio
from hexkit._version import __version__


def _strict(text: str):
    """json.loads that refuses NaN / Infinity (what a strict reader such as a browser does)."""
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_write_json_writes_strict_json_with_null_for_non_finite(tmp_path):
    """NaN and +-inf (Python or numpy) become null; numpy scalars and arrays become numbers and
    lists; tuples become lists; the file parses with a reader that refuses NaN."""
    obj = {"nan": float("nan"), "inf": np.float64(np.inf), "ninf": -np.inf, "i": np.int64(3), "b": np.bool_(True),
           "a": np.array([[1.0, np.nan], [2.5, 3.0]]), "t": (1, np.float32(0.5)), "nested": {"x": [np.nan, 1]}}
    data = _strict(hio.write_json(tmp_path / "a.json", obj).read_text())
    assert data == {"nan": None, "inf": None, "ninf": None, "i": 3, "b": True, "a": [[1.0, None], [2.5, 3.0]],
                    "t": [1, 0.5], "nested": {"x": [None, 1]}}


def test_provenance_names_the_version_and_parameters():
    """provenance() is the two keys every JSON output adds: the version of hexkit/_version.py
    and the parameters as given."""
    assert hio.provenance({"seed": 1}) == {"hexkit_version": __version__, "parameters": {"seed": 1}}
