"""Modes across realisations: MAC, the tracker that groups modes into families, and family labels
(dominant component, rotor nodal diameters and circles).

* :mod:`uqbrake.modes.mac` — modal assurance criterion, subspace MAC;
* :mod:`uqbrake.modes.tracking_result` — tracker settings, tracked families and their files;
* :mod:`uqbrake.modes.tracking` — the tracker (:func:`~uqbrake.modes.tracking.track_modes`);
* :mod:`uqbrake.modes.labels` — dominant component and rotor (m, n) of a family.
"""

__all__ = ["mac", "tracking_result", "tracking", "labels"]
