"""Controllers behind one small protocol (:class:`Controller`): INDI, NDI, PID."""

from .base import Controller, LoopGains, ReferenceSample
from .indi import IndiController
from .ndi import NdiController
from .pid import PidController, PidGains

__all__ = ["Controller", "IndiController", "LoopGains", "NdiController", "PidController", "PidGains", "ReferenceSample"]
