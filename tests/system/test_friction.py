"""Friction between closed turns, slow: a coil heated closed and cooled again with μ = 0.3 shows
a hysteresis loop that the frictionless coil does not, and a run resumed from a checkpoint taken
while its turns grip each other gives the uninterrupted run's numbers."""

import copy
import shutil

import numpy as np
import pytest

import tcpa
from tcpa.config import config_from_dict
from tcpa.config import resolve
from tcpa.results.observers import Checkpoint, Checkpointer
from tcpa.simulation import config_hash

from tests.system.test_contact import CLOSING

pytestmark = pytest.mark.slow


class _KeepAt:
    """Copies the checkpoint after the cooling increment at temperature T."""

    def __init__(self, src, dst, T):
        self.src, self.dst, self.T = src, dst, T

    def on_increment(self, inc):
        if inc.step == 3 and abs(inc.temperature - self.T) < 1e-9:
            shutil.copy(self.src, self.dst)


def _cycle(mu):
    doc = copy.deepcopy(CLOSING)
    doc["contact"] = {"friction": mu}
    doc["loading"].update(cycle=True, T_end=98.0)  # 15 steps of 5 °C: cooling meets the same T
    return config_from_dict(doc)


def _branches(curve):
    heat = curve[curve.step == 2].set_index("temperature")["length"]
    cool = curve[curve.step == 3].set_index("temperature")["length"]
    heat.index, cool.index = heat.index.round(6), cool.index.round(6)
    both = sorted(set(heat.index) & set(cool.index))
    return heat[both].to_numpy(), cool[both].to_numpy()


def test_a_closed_coil_with_friction_cycles_with_a_loop_and_resumes_exactly(tmp_path):
    cfg = _cycle(0.3)
    ck, mid = tmp_path / "checkpoint.npz", tmp_path / "mid.npz"
    res = tcpa.simulate(cfg, observers=[Checkpointer(ck), _KeepAt(ck, mid, 73.0)])
    c = res.curve
    assert res.completed
    cooling = c[c.step == 3]
    assert cooling.contact_force.iloc[0] > 0  # closed at the top of the cycle
    # the turns grip: friction up to μ times the contact force, never more
    assert c.friction_force.max() > 0.1 * 0.3 * c.contact_force.max()
    assert (c.friction_force <= 0.3 * c.contact_force * (1 + 1e-9)).all()
    heat, cool = _branches(c)
    width = np.abs(cool - heat).max()
    # frictionless, the same coil comes back along its heating branch
    heat0, cool0 = _branches(tcpa.simulate(_cycle(0.0)).curve)
    assert np.abs(cool0 - heat0).max() < 1e-5
    assert width > 20 * np.abs(cool0 - heat0).max() and width > 1e-4  # mm
    # resumed from the checkpoint at 73 °C on the way down (anchors held in it): the same numbers
    with np.load(mid) as z:
        assert len(z["anchor_keys"]) > 0
    resumed = tcpa.simulate(cfg, resume=Checkpoint.load(mid, config_hash(resolve(cfg)))).curve
    assert len(resumed) == len(c)
    assert np.array_equal(resumed.temperature.to_numpy(), c.temperature.to_numpy())
    assert resumed.length.to_numpy() == pytest.approx(c.length.to_numpy(), rel=1e-12, abs=1e-12)
