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


def _compare(doc, tmp_path, rtol=0.01):
    cfg = config_from_dict(doc)
    model = build_model(cfg)
    deck = write_inp(model, tmp_path / "model.inp")
    r = subprocess.run([CCX or "ccx", "-i", "model"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0 and "Job finished" in r.stdout, r.stdout[-2000:]
    nn = len(model.mesh.nodes)
    ccx = read_dat(tmp_path / "model.dat", nn + 1, nn + 2)
    ends = {}

    class EndPoint:
        def on_increment(self, inc):
            ends[inc.step] = (inc.state.u_ref.copy(), inc.state.psi.copy())

    run_steps(model, [EndPoint()])
    for step, t in ((1, 1.0), (2, 2.0)):
        u_c, rot_c = ccx[t]
        u_t, rot_t = ends[step]
        assert np.linalg.norm(u_t - u_c) < rtol * np.linalg.norm(u_c), (step, u_t, u_c)
        if np.linalg.norm(rot_c) > 1e-8:
            assert np.linalg.norm(rot_t - rot_c) < rtol * np.linalg.norm(rot_c), (step, rot_t, rot_c)
    assert deck.exists()
    return ends, ccx


def test_coil_agrees_with_calculix(tmp_path):
    doc = {"geometry": {"turns": 0.5},
           "mesh": {"around": 8, "per_turn": 8, "orientation": "element", "integration": "full"},
           "material": {"thermal_strain": "secant", "thermal_measure": "linear"},
           "loading": {"T_end": 43.0, "temperature_step": 10.0, "load_increments": 2}}
    _compare(doc, tmp_path)


def _fiber_doc(T_end, thermal_measure):
    """A coarse twisted straight fiber (α_f = 42°, rotation held, 0.1 N), heated to T_end."""
    return {"model": {"kind": "fiber"}, "fiber": {"layers": 10, "end_rotation": "fixed"},
            "twist": {"surface_angle": 42.0},
            "mesh": {"around": 8, "orientation": "element", "integration": "full"},
            "material": {"thermal_strain": "secant", "thermal_measure": thermal_measure},
            "loading": {"load": 0.1, "T_end": T_end, "temperature_step": 10.0, "load_increments": 1}}


def test_straight_fiber_agrees_with_calculix(tmp_path):
    # rotation held: with the rotation free CalculiX 2.20 does not converge (rigid body with a free
    # rotation, a known pitfall), cutting the increment below any minimum; the free untwist is
    # verified against the exact solution instead (test_verification.py)
    _compare(_fiber_doc(43.0, "linear"), tmp_path)


def test_twisted_fiber_agrees_with_calculix_at_122C(tmp_path):
    """Large thermal strain (23 → 122 °C), where the thermal kinematics matter."""
    doc = _fiber_doc(122.0, "gradient")
    # with CalculiX's own thermal kinematics emulated the two codes agree to ~5 ppm; with tcpa's
    # objective additive split ('linear') they part by 1.8 % at 122 °C (docs/verification.md)
    _compare(doc, tmp_path, rtol=1e-4)


CUBE = """*NODE, NSET=NALL
1,0,0,0
2,1,0,0
3,1,1,0
4,0,1,0
5,0,0,1
6,1,0,1
7,1,1,1
8,0,1,1
*ELEMENT, TYPE=C3D8, ELSET=EALL
1,1,2,3,4,5,6,7,8
*NSET, NSET=X0
1,4,5,8
*NSET, NSET=Y0
1,2,5,6
*NSET, NSET=Z0
1,2,3,4
*NSET, NSET=TOP
5,6,7,8
*NSET, NSET=N7
7
*MATERIAL, NAME=M
*ELASTIC
1000., 0.3
*EXPANSION, TYPE=ORTHO, ZERO=0.
0.1, 0.05, -0.02, 0.
0.1, 0.05, -0.02, 10.
*SOLID SECTION, ELSET=EALL, MATERIAL=M
*INITIAL CONDITIONS, TYPE=TEMPERATURE
NALL, 0.
*BOUNDARY
X0,1,1
Y0,2,2
Z0,3,3
*STEP, NLGEOM
*STATIC
0.1, 1.
*TEMPERATURE
NALL, 1.
*END STEP
*STEP, NLGEOM
*STATIC
0.1, 1.
*BOUNDARY
TOP,3,3,0.3
*NODE PRINT, NSET=N7
U
*NODE PRINT, NSET=TOP, TOTALS=ONLY
RF
*END STEP
"""


def _uniaxial(kind, lam_z=1.3, E=1000.0, nu=0.3, eps=(0.1, 0.05, -0.02)):
    """Homogeneous stretch (λx, λy, λz) of a heated cube with λz held and free sides: lateral
    displacements and the axial force on a unit face (N) under one thermal kinematics."""
    from scipy.optimize import fsolve

    la, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    eps = np.asarray(eps)

    def S(F):
        Fe = F - eps if kind == "gradient" else F
        Ee = 0.5 * (Fe**2 - 1) - (eps if kind == "linear" else 0.0)
        return la * Ee.sum() + 2 * mu * Ee  # 2nd Piola–Kirchhoff, conjugate to E(F) by fiat

    lx, ly = fsolve(lambda x: S(np.array([x[0], x[1], lam_z]))[:2], [1.1, 1.05], xtol=1e-13)
    return lx - 1, ly - 1, lam_z * S(np.array([lx, ly, lam_z]))[2]


def test_calculix_subtracts_thermal_strain_from_displacement_gradient(tmp_path):
    """Why tcpa's 'gradient' measure exists: one heated, stretched C3D8 cube (ε_th = 0.1, 0.05,
    -0.02; λz = 1.3) in CalculiX matches E_e = E(F - ε) with P = F S to 5 digits, and neither
    tcpa's objective additive split nor a multiplicative one."""
    (tmp_path / "cube.inp").write_text(CUBE)
    r = subprocess.run([CCX or "ccx", "-i", "cube"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout[-2000:]
    text = (tmp_path / "cube.dat").read_text()
    u = [float(v) for v in re.findall(r"time\s+0\.2000000E\+01\s+7\s+(\S+)\s+(\S+)\s+(\S+)", text)[0]]
    fz = float(re.findall(r"total force \(fx,fy,fz\) for set TOP and time\s+\S+\s+\S+\s+\S+\s+(\S+)",
                          text)[-1])
    ux, uy, f = _uniaxial("gradient")
    assert abs(u[0] - ux) < 2e-5 and abs(u[1] - uy) < 2e-5 and abs(fz / f - 1) < 1e-4, (u, fz)
    ux, uy, f = _uniaxial("linear")
    assert abs(u[0] - ux) > 5e-3 and abs(fz / f - 1) > 1e-2
