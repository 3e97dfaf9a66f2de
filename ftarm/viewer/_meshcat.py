"""meshcat, imported once without its import-time deprecation warning.

Every module of the viewer that needs meshcat takes it from here. The maths modules
(:mod:`ftarm.viewer.joints`, :mod:`ftarm.viewer.failure`, :mod:`ftarm.viewer.motion`) do not.
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop; nothing to act on here.
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation


__all__ = ["Animation", "meshcat", "mg"]
