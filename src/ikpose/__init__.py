"""ikpose: pose articulated characters from Acclaim ASF/AMC files with inverse kinematics.

The package root imports nothing heavy: the numpy core lives in ``ikpose.asf``,
``ikpose.amc``, ``ikpose.skeleton``, ``ikpose.fk``, ``ikpose.rotations`` and
``ikpose.solvers``; the GUI (``ikpose.app``) and renderer (``ikpose.render``) are
imported only when used.
"""

__version__ = "0.1.0"
