"""The examples are tests: each script in examples/ is imported by its file path, its
`main(coarse=True)` is run and its key numbers are asserted against golden values; the notebook
is executed with nbclient.

The golden numbers were recorded from one run of each example (printed by `main(coarse=True)`,
see the values below). They are asserted to a relative 1e-6, while any change of physics
(material, kinematics, mesh, loading, contact) moves them by much more. Newton stops at a
residual of 1e-6 of the increment's first and a correction of 1e-5 mm; where within that
tolerance it stops depends on the solver's path (the factorisation's rounding, GMRES's
tolerance), and the goldens below lie 1e-10–1.3e-6 from the values of a residual of 1e-11 (the
twist sweep's within 1e-9 of them, measured 2026-12-22). A change of the solver's path can move
them by that much, or more where it leaves Newton less converged within the same tolerance (the
peak, which lands farther, is compared with its tight value at PEAK_RTOL). A change of a golden
number is therefore a decision to record here, not noise. The coarse settings (half a turn,
heated to 60 °C in 20 °C steps) are a test of the code, not of the physics; the paper's
behaviour is asserted in test_coil.py.
"""

from __future__ import annotations

import importlib.util
import math
import re
from pathlib import Path

import pytest

import tcpa

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RTOL = 1e-6

# Golden numbers of the coarse examples (stroke in % contraction of the loaded length, at
# T_end = 60 °C; displacement in mm).
# (-2.9768659541654934 with Newton converged to a residual of 1e-8 of the increment's first and
# a correction of 1e-7 mm, the defaults until 2026-12-20; the present ones, 1e-6 and 1e-5 mm,
# end 4.6e-7 away in stroke, inside RTOL; -2.976865948795053 before that while every new
# tangent of this mesh was factorised)
COARSE_HOMOCHIRAL = -2.9768673357197746
COARSE_HETEROCHIRAL = -20.4742666018069
# the homochiral coil at 43 °C, reached in one 20 °C increment whose first tangent has negative
# eigenvalues: its first step is taken with shifted factors (solver.indefinite_shift). Where
# Newton stops at the default tolerances depends on the factorisation's rounding: 1.4661720858624
# with MKL's classic factorisation of its nested-dissection ordering, 3.9e-6 from the value
# below; 1.4661778350521 (two threads) and …524 (one) with the improved two-level one used since
# 2026-12-21, 2.6e-9 from it. So this one is compared with the value of a residual of 1e-11
# (1.46617783073 at one thread), at PEAK_RTOL.
COARSE_PEAK = 1.4661778311730418
PEAK_RTOL = 5e-6
COARSE_TWIST = {0.0: -13.006659927999184, 15.0: -8.440043756112638, 30.0: -3.31127516490129,
                42.0: 0.3466744958172793}
COARSE_MAX_DISPLACEMENT = 0.26578964564676855  # read_back's coil (the homochiral one) at 60 °C
# The paper's validation coil (the default config) at 122 °C.
DEFAULT_STROKE_122 = 13.17484106792303


def load_example(name: str):
    """Import examples/<name>.py by its path (examples/ is not a package, nor on sys.path)."""
    spec = importlib.util.spec_from_file_location(f"tcpa_example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def expected_increments(cfg: tcpa.Config) -> int:
    """Curve rows: one per load increment, then one per temperature increment up to T_end."""
    lo = cfg.loading
    return lo.load_increments + math.ceil((lo.T_end - lo.T0) / lo.temperature_step - 1e-9)


def test_validation_curve_coarse(tmp_path):
    ex = load_example("validation_curve")
    out = ex.main(coarse=True, out_dir=tmp_path)
    assert out["T_end"] == 60.0
    assert out["stroke_at_T_end"] == pytest.approx(COARSE_HOMOCHIRAL, rel=RTOL)
    assert out["peak_stroke"] == pytest.approx(COARSE_PEAK, rel=PEAK_RTOL)
    # one row per increment: 1 load increment, then 43 °C and 60 °C
    cfg = tcpa.Config.default().replace(**ex.COARSE)
    assert out["increments"] == len(out["curve"]) == expected_increments(cfg) == 3
    assert list(out["curve"]["temperature"]) == [23.0, 43.0, 60.0]
    assert (tmp_path / "validation_curve.png").stat().st_size > 0


@pytest.mark.slow
def test_validation_curve_full_pins_default_stroke():
    """The default coil's stroke at 122 °C is pinned, so that a change of physics is always a
    visible decision (docs/verification.md reports it against the paper)."""
    out = load_example("validation_curve").main(coarse=False)
    assert out["T_end"] == 122.0
    assert out["stroke_at_T_end"] == pytest.approx(DEFAULT_STROKE_122, rel=RTOL)
    assert out["increments"] == expected_increments(tcpa.Config.default()) == 24


def test_chirality_coarse(tmp_path):
    out = load_example("chirality").main(coarse=True, out_dir=tmp_path)
    assert out["homochiral"] == pytest.approx(COARSE_HOMOCHIRAL, rel=RTOL)
    assert out["heterochiral"] == pytest.approx(COARSE_HETEROCHIRAL, rel=RTOL)
    for curve in out["curves"].values():
        assert len(curve) == 3
    assert (tmp_path / "chirality.png").stat().st_size > 0


def test_twist_sweep_coarse(tmp_path):
    ex = load_example("twist_sweep")
    table = ex.main(coarse=True, out_dir=tmp_path)["table"]
    assert list(table["surface_angle"]) == list(ex.SURFACE_ANGLES) == list(COARSE_TWIST)
    for angle, stroke in zip(table["surface_angle"], table["stroke_percent"]):
        assert stroke == pytest.approx(COARSE_TWIST[angle], rel=RTOL), angle
    assert (table["increments"] == 3).all()
    assert (tmp_path / "twist_sweep.png").stat().st_size > 0


@pytest.mark.slow
def test_read_back_coarse(tmp_path):
    out = load_example("read_back").main(coarse=True, out_dir=tmp_path)
    assert out["curves_equal"]
    assert out["increments"] == out["field_increments"] == 3
    # read back from curve.csv: the homochiral coil's stroke to its 10 digits
    assert out["stroke_at_T_end"] == pytest.approx(COARSE_HOMOCHIRAL, rel=1e-9)
    assert out["max_displacement"] == pytest.approx(COARSE_MAX_DISPLACEMENT, rel=RTOL)
    # fields.h5 holds the displacement in full precision
    assert out["max_displacement"] == out["max_displacement_in_memory"]
    for name in ("curve.csv", "summary.json", "config.resolved.toml", "fields.xdmf", "fields.h5",
                 "stroke.png", "checkpoint.npz"):
        assert name in out["files"]
        assert (tmp_path / "read_back_result" / name).exists()


def test_notebook_is_stored_without_outputs():
    import nbformat

    nb = nbformat.read(EXAMPLES / "notebook.ipynb", as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert 0 < len(code) <= 10
    assert all(c.outputs == [] and c.execution_count is None for c in code)


@pytest.mark.slow
def test_notebook_runs(tmp_path):
    """Needs nbclient, nbformat and ipykernel (the `test` extra; ipykernel's wheel registers the
    'python3' kernel)."""
    import nbclient
    import nbformat

    nb = nbformat.read(EXAMPLES / "notebook.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs if o.output_type == "stream")
    m = re.search(r"stroke at 60 °C: homochiral (\S+) %, heterochiral (\S+) %", text)
    assert m, text
    assert float(m[1]) == pytest.approx(COARSE_HOMOCHIRAL, rel=RTOL)
    assert float(m[2]) == pytest.approx(COARSE_HETEROCHIRAL, rel=RTOL)
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) == 2  # the curve and the chirality comparison


# design_and_drive's coarse map (α_f 40° and 60°, spring index 4, 0.1 N, to 80 °C in 20 °C steps)
# and the drive of its best design (0.12 A square wave at 0.01 Hz through 10 Ω, still air).
# The stroke amplitude is a difference of two strokes and carries the Newton tolerance's error at
# 1e-6: with the quadratic predictor in the heating and cooling (2026-12-21) it is
# 3.923516948375611, 1.3e-6 below the 3.9235221699 of a residual of 1e-11; it was
# 3.923522148917323 before.
COARSE_DESIGN = {"best_angle": 60.0, "best_index": 4.0, "specific_work": 3.6082316721761867,
                 "time_constant": 102.00365216388967, "T_max": 77.83873255522629,
                 "stroke_amplitude": 3.923516948375611}


def test_design_and_drive_coarse(tmp_path):
    out = load_example("design_and_drive").main(coarse=True, out_dir=tmp_path)
    for key, value in COARSE_DESIGN.items():
        assert out[key] == pytest.approx(value, rel=RTOL), key
    assert (tmp_path / "design" / "map.csv").exists() and (tmp_path / "drive.csv").exists()
