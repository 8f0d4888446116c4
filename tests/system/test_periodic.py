"""The helical-periodic cell against the full model of a long coil: the middle turns of a
12-turn guided coil (no contact, 0.1 N, 23 → 122 °C) have the cell's pitch at every increment."""

import numpy as np
import pytest

import tcpa
from tcpa.fem.model import build_model

pytestmark = pytest.mark.slow

TURNS = 12.0


class MiddlePitch:
    """Observer: the mean pitch (mm) of the fiber's centreline between material points one turn
    apart, from the start of the 4th turn to the end of the (N-3)rd."""

    def __init__(self, model):
        m = model.mesh
        axis = np.flatnonzero(np.linalg.norm(m.nodes - model.centerline.point(m.node_param), axis=1) < 1e-9)
        order = np.argsort(m.node_param[axis])
        self.nodes, self.axis, th = m.nodes, axis[order], m.node_param[axis][order]
        two = 2 * np.pi
        self.a = np.flatnonzero((th >= 3 * two - 1e-9) & (th + two <= (TURNS - 3) * two + 1e-9))
        self.b = np.searchsorted(th, th[self.a] + two - 1e-9)
        assert np.allclose(th[self.b] - th[self.a], two)
        self.pitch = []

    def on_increment(self, inc):
        z = self.nodes[self.axis, 2] + inc.state.u[self.axis, 2]
        self.pitch.append(float((z[self.b] - z[self.a]).mean()))


def test_middle_turns_of_a_long_coil_have_the_cells_pitch():
    base = tcpa.Config.default().replace(**{"contact.enabled": False, "output.xdmf": False})
    full = base.replace(**{"geometry.turns": TURNS, "loading.end": "guided"})
    probe = MiddlePitch(build_model(full))  # the same mesh (and node numbers) simulate builds
    tcpa.simulate(full, observers=[probe], keep_fields=False)
    cell = tcpa.simulate(base.replace(**{"model.kind": "periodic"}), keep_fields=False)
    p0 = base.geometry.pitch
    p_cell = cell.curve["length"].to_numpy()
    p_full = np.array(probe.pitch)
    assert len(p_full) == len(p_cell) == 24
    strain = (p_cell - p0) / p0
    scale = np.abs(strain).max()
    # within 1 % of the largest strain everywhere, and of the local strain where it is not small
    assert np.abs(p_full - p_cell).max() / p0 < 0.01 * scale
    big = np.abs(strain) > 0.1 * scale
    assert (np.abs(p_full - p_cell)[big] / p0 < 0.01 * np.abs(strain[big])).all()
