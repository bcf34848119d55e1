"""Live browser viewer (viser) for hexkit: the hexapod drawn from its URDF visuals and posed by
the library's kinematics, a closed-loop simulation running in a background thread with GUI
controls, readouts and rolling plots, and a replay mode for saved results.

Modules: :mod:`.visuals` (URDF visuals -> meshes tied to Pinocchio frames, drawn joints),
:mod:`.scene` (:class:`HexapodScene`, ghosts), :mod:`.runner` (:class:`SimulationRunner`),
:mod:`.state` (its settings and the Scenario they stand for, snapshots, plot window),
:mod:`.recorder` (the live run kept for saving), :mod:`.presets` (the GUI choices and ranges),
:mod:`.inputs` (number widgets that show what runs), :mod:`.panels` (plots, readouts, tables),
:mod:`.display` (ghosts, colouring, cameras), :mod:`.shell` (what both viewers share: panels, the
display thread, errors, the readiness marker), :mod:`.live` (:class:`LiveViewer`), :mod:`.replay`
(:class:`ReplayViewer`), :mod:`.app` (options, :func:`serve`, :func:`main`), :mod:`.headless`
(driving a viewer from headless Chromium: tests, benchmarks).

Layer 10 (below :mod:`hexkit.cli`, layer 11): may import every library layer, never the CLI. Names are
imported lazily (:mod:`hexkit._lazy`) so that ``import hexkit.viewer`` (and ``hexkit --help``) does not
import viser.
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "HexapodScene": "scene",
    "LiveViewer": "live",
    "ReplayViewer": "replay",
    "RunnerSettings": "state",
    "SimulationRunner": "runner",
    "Snapshot": "state",
    "load_visuals": "visuals",
    "main": "app",
    "serve": "app",
})
