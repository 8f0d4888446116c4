"""tcpa against CalculiX on the identical exported mesh and increments (issue 3): the reference
point's displacement and rotation at the end of each step agree within 1 %."""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from tcpa.config import config_from_dict
from tcpa.export import write_inp
from tcpa.fem.model import build_model
from tcpa.solve.stepping import run_steps

CCX = shutil.which("ccx")
pytestmark = [pytest.mark.slow]
if CCX is None:
    # CI installs calculix-ccx (.ci/run): there a missing ccx is a failure, not a skip
    pytestmark.append(pytest.mark.skipif(not os.environ.get("CI"), reason="CalculiX (ccx) not installed"))


def read_dat(path, ref, rot):
    """{time: (u_ref, rotation)} from CalculiX's .dat node prints."""
    out: dict[float, dict[int, np.ndarray]] = {}
    text = path.read_text()
    for m in re.finditer(r"displacements \(vx,vy,vz\) for set \w+ and time\s+(\S+)\s+(\d+)\s+(\S+)\s+(\S+)\s+(\S+)", text):
        t, node = float(m.group(1)), int(m.group(2))
        out.setdefault(t, {})[node] = np.array([float(m.group(k)) for k in (3, 4, 5)])
    return {t: (v[ref], v[rot]) for t, v in out.items()}


def _compare(doc, tmp_path):
    cfg = config_from_dict(doc)
    model = build_model(cfg)
    deck = write_inp(model, tmp_path / "model.inp")
    r = subprocess.run([CCX or "ccx", "-i", "model"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0 and "Job finished" in r.stdout, r.stdout[-2000:]
    nn = len(model.mesh.nodes)
    ccx = read_dat(tmp_path / "model.dat", nn + 1, nn + 2)
    ends = {}

    def on_increment(inc, state, previous):
        ends[inc.step] = (state.u_ref.copy(), state.psi.copy())

    run_steps(model, on_increment)
    for step, t in ((1, 1.0), (2, 2.0)):
        u_c, rot_c = ccx[t]
        u_t, rot_t = ends[step]
        assert np.linalg.norm(u_t - u_c) < 0.01 * np.linalg.norm(u_c), (step, u_t, u_c)
        if np.linalg.norm(rot_c) > 1e-8:
            assert np.linalg.norm(rot_t - rot_c) < 0.01 * np.linalg.norm(rot_c), (step, rot_t, rot_c)
    assert deck.exists()
    return ends, ccx


def test_coil_agrees_with_calculix(tmp_path):
    doc = {"geometry": {"turns": 0.5},
           "mesh": {"around": 8, "per_turn": 8, "orientation": "element", "integration": "full"},
           "material": {"thermal_strain": "secant", "thermal_measure": "linear"},
           "loading": {"T_end": 43.0, "temperature_step": 10.0, "load_increments": 2}}
    _compare(doc, tmp_path)


def test_straight_fiber_agrees_with_calculix(tmp_path):
    # rotation held: with the rotation free CalculiX 2.20 does not converge (rigid body with a free
    # rotation, a known pitfall), cutting the increment below any minimum; the free untwist is
    # verified against the exact solution instead (test_verification.py)
    doc = {"model": {"kind": "fiber"}, "fiber": {"layers": 10, "end_rotation": "fixed"},
           "twist": {"surface_angle": 42.0},
           "mesh": {"around": 8, "orientation": "element", "integration": "full"},
           "material": {"thermal_strain": "secant", "thermal_measure": "linear"},
           "loading": {"load": 0.1, "T_end": 43.0, "temperature_step": 10.0, "load_increments": 1}}
    _compare(doc, tmp_path)


@pytest.mark.xfail(strict=True, reason="open: at 23 → 122 °C a twisted fiber differs from CalculiX "
                   "by 1.8 % (coil: 4 %), growing with twist and temperature; unexplained (issue 3)")
def test_twisted_fiber_agrees_with_calculix_at_122C(tmp_path):
    doc = {"model": {"kind": "fiber"}, "fiber": {"layers": 10, "end_rotation": "fixed"},
           "twist": {"surface_angle": 42.0},
           "mesh": {"around": 8, "orientation": "element", "integration": "full"},
           "material": {"thermal_strain": "secant", "thermal_measure": "linear"},
           "loading": {"load": 0.1, "T_end": 122.0, "temperature_step": 10.0, "load_increments": 1}}
    _compare(doc, tmp_path)
