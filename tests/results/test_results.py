"""The results layer: the curve's derived columns, curve.csv's format, the checkpoint keyed by
name (and the positional layout of earlier versions), and Result save / load."""

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import tcpa
from tcpa.config import load_config
from tcpa.results import Checkpoint, ResumeError, curve_frame, read_curve, write_curve
from tcpa.simulation import config_hash, run
from tcpa.config import resolve
from tests.support import TIGHT_NEWTON_KEYS

LEGACY = Path(__file__).parent.parent / "data" / "legacy_result"


def _records():
    return [dict(step=1, temperature=23.0, load=0.05, length=10.5, rotation_deg=0.0, newton_iterations=3, force=0.05),
            dict(step=1, temperature=23.0, load=0.1, length=11.0, rotation_deg=-0.0, newton_iterations=2, force=0.1),
            dict(step=2, temperature=30.0, load=0.1, length=9.9, rotation_deg=1.25, newton_iterations=4, force=0.1)]


def test_curve_strains_and_stroke_follow_their_definitions():
    df = curve_frame(_records(), (), L0=10.0, L_loaded=11.0, area=0.5)
    assert list(df["strain_initial"]) == pytest.approx([0.05, 0.1, -0.01])
    assert list(df["stress"]) == pytest.approx([0.1, 0.2, 0.2])
    assert list(df["strain_loaded"]) == pytest.approx([-0.5 / 11, 0.0, -1.1 / 11])
    assert list(df["stroke_percent"]) == pytest.approx([50 / 11, 0.0, 10.0])
    assert df["step"].dtype == np.int64 and df["newton_iterations"].dtype == np.int64
    before = curve_frame(_records()[:1], (), L0=10.0, L_loaded=None)
    assert math.isnan(before["stroke_percent"].iloc[0]) and math.isnan(before["strain_loaded"].iloc[0])


def test_curve_csv_writes_integers_ten_digits_and_blanks(tmp_path):
    recs = [{**r, "contact_force": 0.0, "contact_points": 2.0, "min_gap": math.nan} for r in _records()]
    df = curve_frame(recs, ("contact_force", "contact_points", "min_gap"), L0=10.0, L_loaded=None)
    write_curve(tmp_path / "c.csv", df)
    lines = (tmp_path / "c.csv").read_text().splitlines()
    assert lines[0] == ("step,temperature,load,length,strain_loaded,strain_initial,stroke_percent,"
                        "rotation_deg,newton_iterations,force,stress,contact_force,contact_points,min_gap")
    assert lines[1] == "1,23,0.05,10.5,,0.05,,0,3,0.05,0.05,0,2,"
    assert lines[3].split(",")[5] == "-0.01"  # 10 significant digits, not the float's repr
    back = read_curve(tmp_path / "c.csv")
    assert list(back.columns) == list(df.columns)
    assert back["min_gap"].isna().all() and back["length"].tolist() == [10.5, 11.0, 9.9]


def test_a_legacy_folder_loads_and_its_positional_checkpoint_resumes(tmp_path):
    res = tcpa.load(LEGACY)
    assert res.completed and len(res.curve) == res.summary["increments"] == 4
    assert res.final("stroke_percent") == pytest.approx(1.466178131)
    assert res.state is not None and res.state.u.shape == (len(res.model.mesh.nodes), 3)
    # the checkpoint of an earlier version (one positional array of rows) resumes: the finished
    # run continues with nothing to do and rewrites the same curve. Its key is that of the
    # config as the earlier version wrote it; the config has gained keys since, so the key is
    # set to today's for the same case (what a checkpoint of that layout would hold now).
    out = tmp_path / "again"
    shutil.copytree(LEGACY, out)
    cfg = load_config(LEGACY / "case.toml")
    key = config_hash(resolve(cfg))
    with np.load(out / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files}
    assert "rows" in arrays and "curve.step" not in arrays  # the positional layout
    arrays["key"] = np.array(key)
    np.savez(out / "checkpoint.npz", **arrays)
    ck = Checkpoint.load(out / "checkpoint.npz", key)
    assert ck.start == (2, 43.0) and len(ck.records) == 4 and ck.L_loaded == pytest.approx(2.407763563)
    res = run(cfg, out, progress=False, resume=True)
    legacy = read_curve(LEGACY / "curve.csv")
    write_curve(tmp_path / "common.csv", res.curve[list(legacy.columns)])
    assert (tmp_path / "common.csv").read_text() == (LEGACY / "curve.csv").read_text()
    assert res.curve["force"].tolist() == res.curve["load"].tolist()  # isotonic: the weight


def test_a_checkpoint_of_another_config_is_refused(tmp_path):
    shutil.copy(LEGACY / "checkpoint.npz", tmp_path / "checkpoint.npz")
    other = load_config(LEGACY / "case.toml")  # the config has gained keys since it was written
    with pytest.raises(ResumeError, match="another configuration"):
        Checkpoint.load(tmp_path / "checkpoint.npz", config_hash(resolve(other)))


def test_a_resume_in_the_heating_keeps_the_quadratic_predictors_memory(tmp_path):
    # from the third heating increment on the first guess is the parabola through the last three
    # increments: the checkpoint keeps the one before the previous one, and the resumed run
    # continues with the same guesses (without it, its next guess would be linear and Newton
    # would stop elsewhere within its tolerance)
    from tcpa.config import config_from_dict
    from tcpa.results.observers import Checkpointer
    from tests.support import COARSE_COIL

    cfg = config_from_dict({**COARSE_COIL, "loading": {"load": 0.05, "T_end": 53.0, "load_increments": 1},
                            "output": {"xdmf": False, "plot": False}})
    ck, mid = tmp_path / "checkpoint.npz", tmp_path / "mid.npz"

    class KeepAt:
        def on_increment(self, inc):
            if inc.step == 2 and inc.temperature == 38.0:
                shutil.copy(ck, mid)

    full = tcpa.simulate(cfg, observers=[Checkpointer(ck), KeepAt()], keep_fields=False).curve
    resume = Checkpoint.load(mid, config_hash(resolve(cfg)))
    assert resume.start == (2, 38.0)
    assert resume.previous[0] == 33.0 and resume.earlier[0] == 28.0
    assert resume.earlier[1].u.shape == resume.state.u.shape
    resumed = tcpa.simulate(cfg, resume=resume, keep_fields=False).curve
    assert resumed.temperature.tolist() == full.temperature.tolist()
    assert resumed.length.to_numpy() == pytest.approx(full.length.to_numpy(), rel=1e-13, abs=1e-13)


@pytest.mark.slow
def test_result_in_memory_saves_the_folder_tcpa_run_writes_and_loads_back(tmp_path):
    # Newton converged as far as in the earlier version, whose defaults were these tolerances
    cfg = load_config(LEGACY / "case.toml").replace(**{"output.xdmf": True, **TIGHT_NEWTON_KEYS})
    res = tcpa.simulate(cfg)
    # the numbers of the file-writing run of an earlier version (same config but xdmf), in the
    # columns it wrote: the same rows and loads, the lengths within Newton's tolerance (GMRES on
    # the held factors has since changed the path: the lengths by 6e-9 mm at most, strains by
    # 3e-9, and the iteration counts)
    legacy = read_curve(LEGACY / "curve.csv")
    mem = res.curve[list(legacy.columns)]
    assert len(mem) == len(legacy)
    atol = {"length": 1e-7, "strain_loaded": 1e-7, "strain_initial": 1e-7, "stroke_percent": 1e-5}
    for col in legacy.columns:
        if col == "newton_iterations":
            assert (mem[col] > 0).all()
        else:
            assert np.allclose(mem[col], legacy[col], rtol=1e-12, atol=atol.get(col, 1e-12),
                               equal_nan=True), col
    res.save(tmp_path / "saved")
    run(cfg, tmp_path / "ran", progress=False)
    for name in ("curve.csv", "config.resolved.toml"):
        assert (tmp_path / "saved" / name).read_text() == (tmp_path / "ran" / name).read_text(), name
    assert {p.name for p in (tmp_path / "saved").iterdir()} == {p.name for p in (tmp_path / "ran").iterdir()}
    back = tcpa.load(tmp_path / "saved")
    assert back.curve.equals(read_curve(tmp_path / "ran" / "curve.csv"))
    assert back.config == res.config
    mem, disk = res.fields(), back.fields()
    assert len(mem) == len(disk) == len(res.curve)
    assert np.array_equal(mem[-1].point_data["displacement"], disk[-1].point_data["displacement"])
    assert np.array_equal(disk[-1].point_data["displacement"], res.state.u)
    assert [c.type for c in mem[0].cells] == [c.type for c in disk[0].cells]
    assert np.array_equal(back.state.u, res.state.u)


@pytest.mark.parametrize("n", [4, 49])
def test_the_loaded_length_is_found_whatever_the_load_increments(n):
    # schedule(0, 1, 1/49) ends a hair below 1: the end of the load step is found all the same
    from tcpa.solve.stepping import schedule

    assert abs(schedule(0.0, 1.0, 1.0 / n)[-1] - 1.0) < 1e-12
    cfg = load_config(LEGACY / "case.toml").replace(**{"loading.load_increments": n, "loading.T_end": 33.0})
    res = tcpa.simulate(cfg, keep_fields=False)
    assert res.summary["length_loaded_mm"] is not None
    assert res.curve["stroke_percent"].notna().all()
    assert res.curve[res.curve["step"] == 1]["stroke_percent"].iloc[-1] == 0.0


def test_a_resume_keeps_no_more_field_steps_than_the_file_holds(tmp_path):
    from tcpa.results import FieldWriter

    pts = np.zeros((10, 3))
    cells = [("tetra10", np.arange(10)[None, :])]
    w = FieldWriter(tmp_path / "f.xdmf", pts, cells, {})
    for k in range(2):
        w.add(float(k + 1), pts, 23.0)
    again = FieldWriter(tmp_path / "f.xdmf", pts, cells, {}, keep=5)  # a checkpoint that says 5
    assert again.times == [1.0, 2.0]
