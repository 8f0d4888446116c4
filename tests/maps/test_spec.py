"""Map files: axes from lists and ranges, design variables, impossible designs in their rows,
and bad files refused with one line naming the field before anything runs."""

import math

import pytest

from tcpa.cli import main
from tcpa.config import ConfigError
from tcpa.maps import MAPS, load_map, map_text
from tcpa.maps.spec import apply_values

GOOD = """
[map]
name = "m"
[base]
twist = { chirality = "homochiral" }
[axes]
"twist.surface_angle" = { start = 0.0, stop = 40.0, num = 3 }
spring_index = [3.0, 0.5]
pitch_angle = [20.0]
"""


def _write(tmp_path, text):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_axes_design_variables_and_impossible_designs(tmp_path):
    spec = load_map(str(_write(tmp_path, GOOD)))
    assert [a.values for a in spec.axes] == [(0.0, 20.0, 40.0), (3.0, 0.5), (20.0,)]
    designs = spec.designs()
    assert len(designs) == 6 and [d.index for d in designs] == list(range(6))
    d = designs[0]
    assert d.doc["model"]["kind"] == "periodic"  # the cell unless the base says otherwise
    assert d.doc["geometry"]["coil_diameter"] == 3.0  # spring index × d (d = 1 mm)
    assert d.doc["geometry"]["pitch"] == pytest.approx(math.pi * 3.0 * math.tan(math.radians(20.0)))
    impossible = [d for d in designs if d.doc is None]
    assert len(impossible) == 3 and all("coil_diameter" in d.error for d in impossible)
    assert spec.fixed == {"twist.surface_angle": 20.0, "spring_index": 0.5, "pitch_angle": 20.0}  # the middle
    assert spec.heatmaps == (("twist.surface_angle", "spring_index"),)


def test_pitch_angle_reads_the_coil_diameter_the_spring_index_set():
    doc = apply_values({"geometry": {"fiber_diameter": 0.5}}, {"pitch_angle": 45.0, "spring_index": 4.0})
    assert doc["geometry"]["coil_diameter"] == 2.0
    assert doc["geometry"]["pitch"] == pytest.approx(math.pi * 2.0)


def test_shipped_maps_load_and_show(capsys):
    for name in MAPS:
        spec = load_map(name)
        assert spec.name == name and len(spec.designs()) >= 50
    assert main(["map", "twist-index", "--show"]) == 0
    assert capsys.readouterr().out == map_text("twist-index")


@pytest.mark.parametrize("change, field", [
    ('[map]\nname = "m"\ncolour = 1\n[axes]\n"twist.surface_angle" = [0.0]\n', "map.colour"),
    ('[map]\nname = "m"\n[axes]\n"twist.surface_angle" = []\n', "axes.twist.surface_angle"),
    ('[map]\nname = "m"\n[axes]\n"twist.surface_angle" = { start = 0.0, stop = 1.0, num = 0 }\n',
     "axes.twist.surface_angle.num"),
    ('[map]\nname = "m"\n[axes]\n"twist.colour" = [1.0]\n', "axes.twist.colour"),
    ('[map]\nname = "m"\n[axes]\nindex = [1.0]\n', "axes.index"),
    ('[map]\nname = "m"\n[axes]\nspring_index = [0.5, 0.8]\n', "axes"),
    ('[map]\nname = "m"\nmeasures = ["speed"]\n[axes]\nspring_index = [3.0]\n', "map.measures"),
    ('[map]\nname = "m"\n[base]\nloading = { mode = "isometric", load = 0.0 }\n[axes]\nspring_index = [3.0]\n',
     "base: loading.mode"),
    ('[map]\nname = "m"\n[axes]\nspring_index = [3.0]\n[optimize]\nobjective = "work"\n'
     'variables = { spring_index = [3.0, 5.0] }\nconstraints = { stroke_percent = { min = 5.0, max = 1.0 } }\n',
     "optimize.constraints.stroke_percent"),
    ('[map]\nname = "m"\n[axes]\nspring_index = [3.0]\n[optimize]\nobjective = "work"\n'
     'variables = { spring_index = [5.0, 3.0] }\n', "optimize.variables.spring_index"),
], ids=["unknown key", "empty axis", "range num 0", "unknown config key", "unknown variable",
        "every design impossible", "unknown measure", "isometric base", "impossible constraint",
        "reversed bounds"])
def test_bad_map_files_are_refused_in_one_line_before_anything_runs(tmp_path, capsys, change, field):
    p = _write(tmp_path, change)
    command = "optimize" if "[optimize]" in change else "map"
    assert main([command, str(p), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"tcpa: error: {field}"), err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError):
        spec = load_map(str(p))
        if command == "optimize":
            from tcpa.maps.search import OptimizeSpec

            OptimizeSpec(spec)
