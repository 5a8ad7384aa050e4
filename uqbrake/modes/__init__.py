"""Modes across realisations: MAC, the tracker that groups modes into families, and family labels
(dominant component, rotor nodal diameters and circles).

* :mod:`uqbrake.modes.mac`
* :mod:`uqbrake.modes.tracking`
* :mod:`uqbrake.modes.labels`
"""

__all__ = ["mac", "tracking", "labels"]
