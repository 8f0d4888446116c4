"""Contact verification, slow: Hertz line contact of two parallel fibers, and a heated
homochiral coil that closes up instead of passing through itself."""

import csv
import math

import h5py
import numpy as np
import pytest

from tcpa.config import config_from_dict
from tcpa.fem.model import build_contact, build_model
from tcpa.simulation import run
from tcpa.solve.stepping import run_steps
from tcpa.verification import coil_compression, hertz_parallel_fibers

pytestmark = pytest.mark.slow


def test_hertz_line_contact_of_two_parallel_fibers():
    # small loads (b / radius 0.02-0.05, p0 / E* 0.02-0.05: Hertz's half-space, small-strain regime)
    # on a section graded towards the contact line (elements 10x narrower there)
    rows = hertz_parallel_fibers(line_loads=(0.25, 0.5, 1.0), around=128, rings=16, grading=0.9)
    for r in rows:
        assert r.half_width == pytest.approx(r.half_width_hertz, rel=0.10), r
        assert r.peak_pressure == pytest.approx(r.peak_pressure_hertz, rel=0.10), r
    # the approach: its load-independent part depends on where the load enters (here a rigid hub),
    # its dependence on the load does not: Hertz gives d(δ/P)/d ln P = -1/(π E*) for two cylinders
    E_star = 1000.0 / (2.0 * (1.0 - 0.3**2))
    for a, b in zip(rows, rows[1:]):
        slope = (b.approach / b.line_load - a.approach / a.line_load) / math.log(b.line_load / a.line_load)
        assert slope == pytest.approx(-1.0 / (math.pi * E_star), rel=0.10), (a, b)


def test_coil_compressed_until_closed_stops_at_its_solid_length():
    # the parametric coil with p = 1.3 mm (2.25 turns, gap 0.3 mm per turn) pushed together at 23 °C
    forces = [0.1, 0.2, 0.3, 0.4, 0.6, 1.0, 2.0, 3.0]
    rows = coil_compression(forces, pitch=1.3, turns=2.25)
    d, N = 1.0, 2.25
    L = np.array([r.length for r in rows])
    # open: no contact force, a spring's linear rate
    open_rows = [r for r in rows if r.contact_force == 0.0]
    assert len(open_rows) >= 3
    rate_open = (open_rows[0].length - open_rows[-1].length) / (open_rows[-1].force - open_rows[0].force)
    # closed: the length stops at N d (within 2 % of d at 2 and 3 N) and the curve is far stiffer
    for r in rows[-2:]:
        assert r.contact_force > 0.0
        assert abs(r.length - N * d) < 0.02 * d, r
    rate_closed = (rows[-2].length - rows[-1].length) / (rows[-1].force - rows[-2].force)
    assert rate_closed < rate_open / 20.0, (rate_open, rate_closed)
    assert min(r.min_gap for r in rows) > -0.01 * d
    assert np.all(np.diff(L) < 0.0)


CLOSING = {"geometry": {"coil_diameter": 3.36, "pitch": 1.3, "turns": 2.25},
           "twist": {"surface_angle": 42.0}, "material": {"thermal_strain": "secant"},
           "mesh": {"per_turn": 8},
           "loading": {"load": 0.0, "T_end": 140.0, "temperature_step": 5.0, "load_increments": 1,
                       "end": "guided"}}


def test_heated_homochiral_coil_closes_instead_of_interpenetrating(tmp_path):
    # p = 1.3 mm leaves 0.3 mm between turns; with secant CTE the coil closes near 50 °C and is
    # heated on, closed, to 140 °C. The bottom end is guided (only its z translation free): with
    # the paper's end a coil this short also tilts sideways once closed (docs/verification.md).
    cfg = config_from_dict(CLOSING)
    assert run(cfg, tmp_path, progress=False).completed
    with open(tmp_path / "curve.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["step"] == "2"]
    d = cfg.geometry.fiber_diameter
    assert float(rows[-1]["temperature"]) == pytest.approx(140.0)
    # in contact at the end; nowhere, at no increment, deeper than 1 % of d
    assert float(rows[-1]["contact_force"]) > 0 and float(rows[-1]["contact_points"]) > 0
    assert min(float(r["min_gap"]) for r in rows) > -0.01 * d
    # the length stops at the closed length: from first contact to 140 °C it changes by less than
    # 5 % (the fiber's own thermal strains), where before contact it fell by 0.3 mm of gap per turn
    closed = next(i for i, r in enumerate(rows) if float(r["contact_force"]) > 0)
    L = np.array([float(r["length"]) for r in rows])
    assert 40.0 < float(rows[closed]["temperature"]) < 70.0
    assert abs(L[-1] - L[closed]) < 0.05 * L[closed]
    assert cfg.geometry.pitch * cfg.geometry.turns - L[closed] > 0.8 * 0.3 * cfg.geometry.turns
    with h5py.File(tmp_path / "fields.h5") as h5:
        k = max(int(n[5:]) for n in h5 if n.startswith("step_"))
        assert np.nanmin(h5[f"step_{k}/contact_gap"][:]) < 0.0
        assert np.nanmax(h5[f"step_{k}/contact_pressure"][:]) > 0.0
    # without contact the same coil passes through itself
    off = config_from_dict({**CLOSING, "contact": {"enabled": False},
                            "loading": {**CLOSING["loading"], "T_end": 80.0}})
    model = build_model(off)
    probe = build_contact(off, model.mesh, model.centerline)
    end = run_steps(model)
    gap = probe.evaluate(model.structure.nodes + end.u, False).gap
    assert gap[np.isfinite(gap)].min() < -0.05 * d


def test_a_run_resumed_while_its_turns_touch_repeats_the_uninterrupted_numbers(tmp_path):
    # The checkpoint keeps what the sparse pattern has grown by for contact: the resumed run then
    # factorises the same matrices (the same ordering, so the same factors to the last bit) as
    # the uninterrupted one, whose pattern holds every pair met so far. Single-precision factors
    # make a difference visible: with a pattern rebuilt from the resumed state alone the lengths
    # differed by 2e-11 mm (in double, by less than the 1e-12 asked)
    import copy
    import shutil

    import tcpa
    from tcpa.config import resolve
    from tcpa.results.observers import Checkpoint, Checkpointer
    from tcpa.simulation import config_hash

    doc = copy.deepcopy(CLOSING)
    doc["loading"]["T_end"] = 80.0
    doc["solver"] = {"factor_precision": "auto"}  # double until the turns touch, single after
    cfg = config_from_dict(doc)
    ck, mid = tmp_path / "checkpoint.npz", tmp_path / "mid.npz"

    class KeepAt:
        def on_increment(self, inc):
            if inc.step == 2 and abs(inc.temperature - 63.0) < 1e-9:
                shutil.copy(ck, mid)

    run = tcpa.simulate(cfg, observers=[Checkpointer(ck), KeepAt()])
    full = run.curve
    assert 0 < run.summary["timings_s"]["single_factorizations"] < run.summary["timings_s"]["factorizations"]
    with np.load(mid) as z:
        assert len(z["pattern_keys"]) > 0  # the turns had touched by then
    resumed = tcpa.simulate(cfg, resume=Checkpoint.load(mid, config_hash(resolve(cfg)))).curve
    assert (full.contact_force > 0).sum() >= 3  # closed before and after the checkpoint
    assert np.array_equal(resumed.temperature.to_numpy(), full.temperature.to_numpy())
    assert resumed.length.to_numpy() == pytest.approx(full.length.to_numpy(), rel=1e-12, abs=1e-12)
    assert resumed.contact_force.to_numpy() == pytest.approx(full.contact_force.to_numpy(), rel=1e-12,
                                                               abs=1e-12)
