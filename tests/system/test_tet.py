"""The paper's mesh kind (10-node tetrahedra from gmsh) against the swept mesh."""

import numpy as np
import pytest

from tcpa.config import config_from_dict
from tcpa.geometry import Helix
from tcpa.mesh import tet_mesh
from tcpa.simulation import run


def test_tet_mesh_conforms_to_annuli_and_ends():
    h = Helix(1.68, 2.0, 1, 0.5)
    m = tet_mesh(h, 0.5, 5, 0.0, 8, 1, 8)
    (b,) = m.blocks
    assert b.kind == "tetra10" and set(np.unique(b.annulus)) == {1, 2, 3, 4, 5}
    # every element lies within its annulus: the distance of its nodes from the centerline
    X = m.nodes[b.connectivity]
    th = h.closest_param(X.reshape(-1, 3), m.node_param[b.connectivity].ravel())
    rho = np.linalg.norm(X.reshape(-1, 3) - h.point(th), axis=1).reshape(X.shape[:2])
    lo, hi = (b.annulus - 1) * 0.1, b.annulus * 0.1
    assert (rho >= lo[:, None] - 1e-9).all() and (rho <= hi[:, None] + 1e-9).all()
    # the end faces are the normal sections at θ = 0 and θ = 2πN
    assert np.allclose(m.node_param[m.node_groups["bottom"]], 0.0, atol=1e-9)
    assert np.allclose(m.node_param[m.node_groups["top"]], h.param_end, atol=1e-9)


@pytest.mark.slow
def test_tet_and_swept_meshes_give_the_same_stroke(tmp_path):
    base = {"geometry": {"turns": 1.0}, "loading": {"T_end": 103.0, "temperature_step": 20.0,
                                                    "load_increments": 2},
            "output": {"xdmf": False, "plot": False}}
    strokes = {}
    for kind, mesh in (("swept", {"around": 8, "per_turn": 16}),
                       ("tet", {"kind": "tet", "around": 12, "per_turn": 24, "per_annulus": 1})):
        doc = dict(base, mesh=mesh)
        res = run(config_from_dict(doc), tmp_path / kind, progress=False)
        strokes[kind] = res.curve["stroke_percent"].iloc[-1]
    assert abs(strokes["tet"] - strokes["swept"]) < 0.01 * abs(strokes["swept"]), strokes
