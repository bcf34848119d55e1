"""The arm catalogue and conditioning: moved to :mod:`hexkit.arms` (:mod:`hexkit.arms.robots`,
:mod:`hexkit.arms.conditioning`); these names are re-exported for ``hexkit condition --robot``
and older imports."""

from .arms import ROBOTS, SerialMap, load_robot, random_configurations, robots_dir, serial_conditioning

__all__ = ["ROBOTS", "SerialMap", "load_robot", "random_configurations", "robots_dir", "serial_conditioning"]
