"""Active constraints: what the runtime needs of one (:class:`Constraint`) and the generalized
cylinder derived from a KMP (paper §IV-A).

numpy, scipy, trimesh and numba only (docs/design.md §2.2): nothing here imports the simulator
or the viewer.
"""

from sct_sim.constraints.cylinder import GeneralizedCylinder
from sct_sim.constraints.ellipse import closest_on_ellipse, closest_on_ellipses
from sct_sim.constraints.frames import polyline_tangents, rotation_minimizing_frames
from sct_sim.constraints.protocol import Constraint

__all__ = [
    "Constraint",
    "GeneralizedCylinder",
    "closest_on_ellipse",
    "closest_on_ellipses",
    "polyline_tangents",
    "rotation_minimizing_frames",
]
