"""Controllers behind one small protocol (:class:`Controller`): INDI, NDI, PID.

The names load on first access (PEP 562): the gains and the protocol (:mod:`.base`) import
light, the controllers load Pinocchio and numba.
"""

import importlib as _importlib

_LAZY = {"Controller": "base", "IndiController": "indi", "LoopGains": "base", "NdiController": "ndi",
         "PidController": "pid", "PidGains": "base", "ReferenceSample": "base"}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
