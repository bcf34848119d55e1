"""The compiled core (numba): the plant's tree map, the reduced-coordinate dynamics of a 6-UPS
hexapod, the packed model interface, and the closed loop that runs many control samples per call.

Functions of flat arrays only, with no Python objects in the hot path. Layer 1, the bottom of the library: it may
import :mod:`hexkit.errors` and nothing else of hexkit. The model layer (:mod:`hexkit.model`)
evaluates the plant through it, the engine (:mod:`hexkit.sim.engine`) packs components into it.
It sits below :mod:`hexkit.model` rather than inside :mod:`hexkit.sim` because the model's own
forward kinematics and :class:`~hexkit.model.dynamics.ReducedDynamics` call its plant kernels;
inside ``sim`` those would be upward imports.

The interface of the compiled loop is declared in :mod:`hexkit._kernel.layout` (numba-free, so the
components import it cheaply): the named layouts of its flat arrays, the kinds of controller,
actuator and filter it runs, its :class:`~hexkit._kernel.layout.Status` codes and the named
arrays each component contributes. A component plugs in by declaring its ``kernel_*`` methods
(listed there); :mod:`hexkit.sim.engine` reads nothing else of it.
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "JOINT_CODES": "reduced",
    "JointTable": "packed",
    "Layout": "layout",
    "PackedModel": "packed",
    "Status": "layout",
    "cholesky": "tree",
    "closure_gap": "reduced",
    "effectiveness_of": "packed",
    "joint_forces": "tree",
    "pack": "packed",
    "packed_eval": "packed",
    "platform_rates": "tree",
    "pose_defect": "tree",
    "reduced_derivative": "reduced",
    "reduced_rk4": "reduced",
    "run_loop": "loop",
    "same_geometry": "packed",
    "spd_solve": "tree",
    "tree_map": "tree",
    "tree_state": "tree",
})
