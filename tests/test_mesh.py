"""The swept mesh: node placement, the 27-node elements' node order, volume and stability."""

import math

import numpy as np
import pytest

from tcpa.fem.assembly import quadrature_block
from tcpa.fem.elements import element_type, reference_nodes
from tcpa.geometry import Straight
from tcpa.mesh import swept_mesh


@pytest.fixture(scope="module")
def helix27(helix_mesh):
    """conftest's helix_mesh in 27-node hexahedra and 18-node wedges."""
    h, _ = helix_mesh
    return swept_mesh(h, 0.5, 2, 0.0, 8, 1, 3, "hex27")


def test_hex27_mesh_has_the_hex20_mesh_nodes(helix_mesh, helix27):
    (_, m20), m27 = helix_mesh, helix27
    assert [b.kind for b in m27.blocks] == ["wedge18", "hexahedron27"]
    for b20, b27 in zip(m20.blocks, m27.blocks):
        n = b20.connectivity.shape[1]
        assert np.allclose(m27.nodes[b27.connectivity[:, :n]], m20.nodes[b20.connectivity], atol=1e-12)
    assert np.array_equal(np.unique(np.concatenate([b.connectivity.ravel() for b in m27.blocks])),
                          np.arange(len(m27.nodes)))  # every node belongs to an element


def test_face_and_body_centre_nodes_sit_where_their_element_puts_them(helix27):
    # A node order mixed up between faces would put a face-centre node a whole element size away
    # from the centre of the face it is listed for; the 20-node interpolation of the element's
    # other nodes finds that centre up to the curvature of the exact geometry.
    for b in helix27.blocks:
        n20 = {"hexahedron27": "hexahedron20", "wedge18": "wedge15"}[b.kind]
        ref = reference_nodes(b.kind)[element_type(n20).n_nodes:]
        N, _ = element_type(n20).shape(ref)
        X = helix27.nodes[b.connectivity]
        predicted = np.einsum("ca,eak->eck", N, X[:, :N.shape[1]])
        miss = np.linalg.norm(predicted - X[:, N.shape[1]:], axis=2).max()
        size = np.linalg.norm(X[:, 1] - X[:, 0], axis=1).min()
        assert miss < 0.02 * size, (b.kind, miss, size)
        assert quadrature_block(b.kind, b.connectivity, helix27.nodes, helix27.node_param,
                                "full").wdet.min() > 0


@pytest.mark.parametrize("element", ["hex20", "hex27"])
def test_swept_volume_of_a_straight_fiber(element):
    m = swept_mesh(Straight(2.0), 0.5, 2, 0.0, 16, 1, 2, element)
    vol = sum(quadrature_block(b.kind, b.connectivity, m.nodes, m.node_param, "full").wdet.sum()
              for b in m.blocks)
    assert vol == pytest.approx(math.pi * 0.25 * 2.0, rel=2e-4)


def test_hex27_mesh_under_full_integration_has_only_rigid_modes(helix27):
    from tests.fem.test_elements import _zero_modes

    assert _zero_modes(helix27, "full") == 6
