"""Shared fixtures: small meshes."""

from __future__ import annotations

import pytest

from tcpa.geometry import Helix, Straight
from tcpa.mesh import swept_mesh


@pytest.fixture(scope="session")
def helix_mesh():
    """A quarter turn of the parametric coil, coarse: curved, distorted hex20 and wedge15."""
    h = Helix(1.68, 2.0, 1, 0.25)
    return h, swept_mesh(h, 0.5, 2, 0.0, 8, 1, 3)


@pytest.fixture(scope="session")
def straight_mesh():
    s = Straight(2.0)
    return s, swept_mesh(s, 0.5, 2, 0.0, 8, 1, 3)
