"""The helical-periodic cell against the full model: the middle turns of a 12-turn guided coil
(no contact, 0.1 N, 23 → 122 °C) have the cell's pitch at every increment, and the paper's
parametric homochiral coil, heated to 140 °C, closes at the cell's closed pitch."""

import numpy as np
import pytest

import tcpa
from tcpa.fem.model import build_model

pytestmark = pytest.mark.slow

TURNS = 12.0


class MiddlePitch:
    """Observer: the mean pitch (mm) of the fiber's centreline between material points one turn
    apart, from the start of turn `skip` + 1 to the end of turn N - `skip`."""

    def __init__(self, model, skip: int = 3):
        m = model.mesh
        axis = np.flatnonzero(np.linalg.norm(m.nodes - model.centerline.point(m.node_param), axis=1) < 1e-9)
        order = np.argsort(m.node_param[axis])
        self.nodes, self.axis, th = m.nodes, axis[order], m.node_param[axis][order]
        two = 2 * np.pi
        turns = model.config.geometry.turns
        self.a = np.flatnonzero((th >= skip * two - 1e-9) & (th + two <= (turns - skip) * two + 1e-9))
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


def test_a_heated_homochiral_coil_closes_at_the_cells_closed_pitch():
    # the paper's parametric coil (p = 2 mm, α_f 42°, homochiral, P = 0) to 140 °C, guided (its
    # rotation about the axis held, as the cell's)
    base = tcpa.Config.default().replace(**{
        "geometry.coil_diameter": 3.36, "geometry.pitch": 2.0, "twist.surface_angle": 42.0,
        "twist.partitions": 5, "twist.chirality": "homochiral", "loading.load": 0.0,
        "loading.T_end": 140.0, "loading.end": "guided", "output.xdmf": False})
    probe = MiddlePitch(build_model(base), skip=1)
    full = tcpa.simulate(base, observers=[probe], keep_fields=False)
    cell = tcpa.simulate(base.replace(**{"model.kind": "periodic", "loading.end": "paper"}),
                         keep_fields=False)
    f, c = full.curve, cell.curve
    pitch_full = {T: p for T, p, F in zip(f["temperature"], probe.pitch, f["contact_force"]) if F > 0}
    pitch_cell = {T: p for T, p, F in zip(c["temperature"], c["length"], c["contact_force"]) if F > 0}
    both = sorted(set(pitch_full) & set(pitch_cell))
    assert len(both) >= 3 and both[-1] == 140.0
    for T in both:
        assert abs(pitch_cell[T] - pitch_full[T]) < 0.02 * pitch_full[T], T
    d = base.geometry.fiber_diameter
    assert np.nanmin(c["min_gap"]) > -0.01 * d and np.nanmin(f["min_gap"]) > -0.01 * d
