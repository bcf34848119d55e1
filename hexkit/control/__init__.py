"""Controllers behind one small protocol (:class:`Controller`): INDI, NDI, PID, and the
specification of INDI's nominal effectiveness matrix G_n (:class:`NominalG`).

Layer 5: may import :mod:`hexkit.motion`, :mod:`hexkit.devices`, :mod:`hexkit.model` and below.
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "Controller": "protocol",
    "F0_TIMINGS": "indi",
    "FEEDFORWARDS": "protocol",
    "G_MODELS": "nominal",
    "G_SOURCES": "nominal",
    "GnEvaluator": "nominal",
    "IndiController": "indi",
    "LoopGains": "protocol",
    "NdiController": "ndi",
    "NominalG": "nominal",
    "PidController": "pid",
    "PidGains": "protocol",
    "ReferenceSample": "protocol",
    "STATIC_NOMINALS": "nominal",
    "resolve_f0": "indi",
})
