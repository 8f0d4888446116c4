"""Maps run: a map point is tcpa.simulate of its config to the last digit, a re-run is all
cached, the shipped twist-index map's twist row reproduces the paper's twist claim on the cell
and the chirality sign holds everywhere; the design search finds a synthetic optimum and, on a
small real map, ends at least as high as the map's best grid point."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

import tcpa
from tcpa.config import config_from_dict
from tcpa.maps import Axis, load_map, run_map
from tcpa.maps.search import maximise, run_optimize

pytestmark = pytest.mark.slow

SMALL = """
[map]
name = "small"
measures = ["stroke_percent", "touch_temperature", "work", "specific_work", "stiffness", "blocked_force"]
temperatures = [53.0]
[base]
twist = { chirality = "homochiral" }
loading = { load = 0.1, T_end = 83.0, temperature_step = 10.0 }
[axes]
"twist.surface_angle" = [20.0, 40.0]
spring_index = [4.0, 0.8]
[optimize]
objective = "specific_work"
variables = { "twist.surface_angle" = [20.0, 40.0], spring_index = [3.0, 5.0] }
turns = 2
maxiter = 1
popsize = 3
"""


def test_a_map_point_is_the_simulation_of_its_config_and_a_rerun_is_cached(tmp_path):
    (tmp_path / "small.toml").write_text(SMALL)
    spec = load_map(str(tmp_path / "small.toml"))
    res = run_map(spec, tmp_path / "out", workers=1, log=lambda m: None)
    t = pd.read_csv(tmp_path / "out" / "small" / "map.csv")
    assert list(t["status"]) == ["done", "impossible", "done", "impossible"]
    d = spec.designs()[2]
    run = tcpa.simulate(config_from_dict(d.doc), keep_fields=False)
    assert t.loc[2, "stroke_percent"] == run.final("stroke_percent")  # to the last digit
    heat = run.curve[run.curve["step"] == 2]
    assert t.loc[2, "stroke_percent_53C"] == float(heat.set_index("temperature").loc[53.0, "stroke_percent"])
    assert t.loc[2, "work"] == run.summary["performance"]["work_mJ"]
    assert t.loc[2, "stiffness"] > 0 and np.isfinite(t.loc[2, "blocked_force"])
    for name in ("map.toml", "designs.jsonl", "report.md", "pareto_stroke_percent__specific_work.csv",
                 "heatmap_stroke_percent__twist.surface_angle__spring_index.png"):
        assert (tmp_path / "out" / "small" / name).exists(), name
    again = run_map(spec, tmp_path / "out", workers=1, log=lambda m: None)
    assert list(again.table["status"]) == ["cached", "impossible", "cached", "impossible"]
    pd.testing.assert_frame_equal(again.table.drop(columns=["status", "wall_s"]),
                                  res.table.drop(columns=["status", "wall_s"]))


def test_the_shipped_maps_twist_rows_reproduce_the_twist_claim_and_the_chirality_sign(tmp_path):
    # the shipped twist-index map at three of its spring indices, both loads, both chiralities
    shipped = load_map("twist-index")
    axes = {a.name: a for a in shipped.axes}
    grid = (axes["twist.surface_angle"], Axis("spring_index", (2.0, 5.0, 8.0)), axes["loading.load"],
            Axis("twist.chirality", ("homochiral", "heterochiral")))
    assert set(grid[1].values) <= set(axes["spring_index"].values)
    spec = dataclasses.replace(shipped, name="twist-rows", axes=grid, heatmaps=(),
                               fixed={a.name: a.values[0] for a in grid},
                               measures=("stroke_percent",), temperatures=())
    t = run_map(spec, tmp_path, log=lambda m: None).table
    assert (t["status"] == "done").all()
    for (index, load), row in t.groupby(["spring_index", "loading.load"]):
        homo = row[row["twist.chirality"] == "homochiral"].set_index("twist.surface_angle")["stroke_percent"]
        hetero = row[row["twist.chirality"] == "heterochiral"].set_index("twist.surface_angle")["stroke_percent"]
        s0 = homo[0.0]
        assert s0 < 0 and hetero[0.0] == s0  # untwisted, the coil extends; chirality has no meaning
        assert (np.diff(homo[homo.index <= 40.0].to_numpy()) > 0).all(), (index, load)  # grows from 0°
        # the chirality sign: twist contracts the homochiral coil and extends the heterochiral one
        assert (homo[homo.index > 0] > s0).all() and (hetero[hetero.index > 0] < s0).all(), (index, load)


def test_the_search_finds_a_known_optimum():
    def f(X):
        return -((X[:, 0] - 0.3) ** 2 + 2.0 * (X[:, 1] + 0.6) ** 2)

    x, v, (X, V), _ = maximise(f, [(-1.0, 1.0), (-1.0, 1.0)], maxiter=60, popsize=8, seed=1)
    assert np.allclose(x, [0.3, -0.6], atol=2e-2) and v > -1e-3
    assert len(X) == len(V) == 16 * 61


def test_the_search_on_a_small_map_reaches_its_best_grid_point_and_checks_it_in_full(tmp_path):
    text = SMALL.replace('spring_index = [4.0, 0.8]', 'spring_index = [3.0, 4.0, 5.0]')
    (tmp_path / "s.toml").write_text(text)
    spec = load_map(str(tmp_path / "s.toml"))
    grid = run_map(spec, tmp_path / "out", workers=2, log=lambda m: None).table
    out = run_optimize(spec, tmp_path / "out", workers=2, log=lambda m: None)
    assert out["cell"]["specific_work"] >= grid["specific_work"].max()
    assert out["full_coil"]["status"] == "done" and out["full_coil"]["turns"] == 2.0
    assert np.isfinite(out["full_coil"]["specific_work"])
    assert (tmp_path / "out" / "small" / "optimize.md").exists()
    assert len(pd.read_csv(tmp_path / "out" / "small" / "optimize.csv")) == out["evaluations"]
