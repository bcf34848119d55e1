"""The hexkit version, the single source (``pyproject.toml`` reads it as ``dynamic`` version).

A module of its own, importing nothing, so that code inside the package can ask for the version
without importing the package root (``from ._version import __version__``), and ``hexkit
--version`` answers without :mod:`importlib.metadata`.
"""

__version__ = "0.1.0"
