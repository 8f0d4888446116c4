"""Self-contact of the fiber surface: penalty, Gauss point to surface, frictionless or with
regularised Coulomb friction (docs/model.md, "Contact between turns").

Every outer face of the mesh (the end caps excepted) is both slave and master (two-pass). At each
slave point the closest point on every candidate master face is found by Newton's method and the
signed gap taken along the master's outward normal; points with a gap below the smoothing width
carry a penalty pressure, whose force and (closed-form) tangent go to the two faces' nodes.

    surface      ContactSurface, outer_surface: the faces, their slave points, exclusion data
    search       candidate (slave point, master face) pairs: k-d tree of face centres, kept
                 between evaluations as a Verlet list (CandidateList)
    projection   closest point and gap (numba)
    law          the smoothed penalty law, the quadrilateral faces' blending weights (numba)
    pairing      which candidates carry a point: blended quad faces, nearest tri6 face
    _kernels     the pairs' forces and tangents (numba, private)
    penalty      Contact (the public interface), ContactResult and Anchors (friction history)

The face shape functions are the elements': tcpa.fem.elements.face_shape.
"""

from ..elements import QUAD8, QUAD9, TRI6
from ..elements import face_shape as _shape
from .law import blend_weight, blend_weights, penalty_law
from .pairing import BLEND
from .penalty import Anchors, Contact, ContactResult
from .projection import INSIDE_TOL, project_candidates
from .surface import ContactSurface, outer_surface

__all__ = ["Anchors", "ContactSurface", "Contact", "ContactResult", "outer_surface"]
