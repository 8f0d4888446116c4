"""Measured fiber data: the Choy 1984 preset (its compliances exact at the table's temperatures,
monotone and positive definite between them, a warning outside), material tables from CSV (the
paper's sigmoid tabulated every 5 °C reproduces the paper-preset run), and bad tables refused
naming the file, row and column."""

import numpy as np
import pytest

import tcpa
from tcpa.config import ConfigError, config_warnings
from tcpa.materials import CHOY1984, NYLON66, Sigmoid, fiber_material


def test_choys_compliances_are_the_table_at_its_temperatures_and_monotone_between():
    f = fiber_material(tcpa.Config.default().replace(**{"material.preset": "choy1984"}))
    for i, T in enumerate(CHOY1984["T"]):
        S = f.compliance(T) * 1e3  # 1e-9 1/Pa
        for (a, b), key in (((0, 0), "S11"), ((0, 1), "S12"), ((1, 1), "S22"), ((1, 2), "S23"), ((5, 5), "S55")):
            assert S[a, b] == pytest.approx(CHOY1984[key][i], rel=1e-12), (T, key)
        assert S[3, 3] == pytest.approx(2 * (CHOY1984["S22"][i] - CHOY1984["S23"][i]), rel=1e-12)
    Ts = np.linspace(-40.0, 150.0, 381)
    S = np.array([f.compliance(T) for T in Ts])
    for a, b in ((0, 0), (1, 1), (5, 5)):
        assert (np.diff(S[:, a, b]) > 0).all()  # softer as it warms, between and at the points
    for a, b in ((0, 1), (1, 2)):
        assert (np.diff(S[:, a, b]) < 0).all()
    assert all(np.linalg.eigvalsh(s).min() > 0 for s in S)
    assert 500 < f.G12(120.0) < 700  # MPa: ten times the paper's rubbery 50
    cold = tcpa.Config.default().replace(**{"material.preset": "choy1984", "loading.T_end": 160.0})
    assert any("Choy's data [-40, 150]" in w for w in config_warnings(cold))
    assert not any("Choy" in w for w in config_warnings(tcpa.Config.default().replace(**{"material.preset": "choy1984"})))


def test_choy_refuses_the_sigmoid_constants():
    with pytest.raises(ConfigError, match="material.G12_rubbery"):
        tcpa.Config.default().replace(**{"material.preset": "choy1984", "material.G12_rubbery": 60.0})


def _sigmoid_csv(path, step=5.0):
    p = NYLON66
    sig = lambda g, r: Sigmoid(p[g], p[r], p["Tg"], p["sigmoid_rate"])  # noqa: E731
    E11, E22, G12 = sig("E11_glassy", "E11_rubbery"), sig("E22_glassy", "E22_rubbery"), sig("G12_glassy", "G12_rubbery")
    lines = ["T (°C),E11 (GPa),E22 (MPa),G12 (MPa),nu12,nu23"]
    for T in np.arange(0.0, 150.0 + step / 2, step):
        lines.append(f"{T:g},{E11(T) / 1e3:.12g},{E22(T):.12g},{G12(T):.12g},0.4,0.4")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_papers_sigmoid_tabulated_every_5_degrees_reproduces_the_paper_run(tmp_path):
    csv = _sigmoid_csv(tmp_path / "paper.csv")
    base = {"model.kind": "periodic", "output.xdmf": False}
    ref = tcpa.simulate(tcpa.Config.default().replace(**base), keep_fields=False)
    cfg = tcpa.Config.default().replace(**base, **{"material.table": str(csv)})
    assert cfg.material.table["E11"][0] == pytest.approx(NYLON66["E11_glassy"] - (NYLON66["E11_glassy"] - 250.0)
                                                         / (1 + np.exp(0.1 * 45)), rel=1e-9)  # GPa read as MPa
    tab = tcpa.simulate(cfg, keep_fields=False)
    assert abs(tab.final("stroke_percent") - ref.final("stroke_percent")) < 1e-3 * abs(ref.final("stroke_percent"))
    # the config carries the table (a run needs no file), and a config file finds it beside itself
    again = tcpa.Config.from_toml(cfg.to_toml())
    assert again.material.table == cfg.material.table
    (tmp_path / "c.toml").write_text('[material]\ntable = "paper.csv"\n')
    assert tcpa.Config.from_toml(tmp_path / "c.toml").material.table == cfg.material.table


@pytest.mark.parametrize("text, where", [
    ("E11 (MPa),E22 (MPa)\n1000,500\n900,400\n", "has no column T"),
    ("T (°C),E11 (MPa)\n20,1000\n20,900\n", "row 3: T = 20 must increase"),
    ("T (°C),E11 (MPa)\n20,1000\n40,abc\n", "row 3, column E11: 'abc' is not a number"),
    ("T (°C),E11 (MPa)\n20,1000\n40,-5\n", "row 3, column E11: -5 must be > 0"),
    ("T (°C),E11 (psi)\n20,1000\n40,900\n", "column E11: unit 'psi' unknown"),
    ("T (°C),E44 (MPa)\n20,1000\n40,900\n", "column 2 'E44 (MPa)': unknown"),
    ("T (°C),nu12,nu23\n20,0.49,0.4\n90,0.49,0.99\n", "row 3 (T = 90 °C)"),
], ids=["no T", "T not increasing", "not a number", "negative modulus", "unknown unit", "unknown column",
        "not positive definite"])
def test_bad_tables_are_refused_naming_file_row_and_column(tmp_path, text, where):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        tcpa.Config.default().replace(**{"material.table": str(p)})
    assert where in str(err.value), str(err.value)
    assert "material.table" in str(err.value) and str(err.value).count("\n") == 0


@pytest.mark.parametrize("name, content", [("nul", None), ("binary.csv", b"\xff\xfe\x00T (\xb0C)\n")],
                         ids=["NUL in the path", "not text"])
def test_an_unreadable_table_path_is_refused_naming_the_field(tmp_path, name, content):
    # a NUL in the path (the OS refuses it with ValueError) or a file that is not text
    # (UnicodeDecodeError): a one-line ConfigError like any unreadable file, nothing else
    path = "bad\x00.csv" if content is None else str(tmp_path / name)
    if content is not None:
        (tmp_path / name).write_bytes(content)
    with pytest.raises(ConfigError) as err:
        tcpa.Config.default().replace(**{"material.table": path})
    assert "material.table" in str(err.value) and "readable CSV file" in str(err.value)
    assert str(err.value).count("\n") == 0


def test_the_cte_scale_multiplies_both_expansivities():
    base = tcpa.Config.default()
    a = fiber_material(base).thermal_strains(100.0, 23.0, "integral", 23.0)
    b = fiber_material(base.replace(**{"material.cte_scale": 1.7})).thermal_strains(100.0, 23.0, "integral", 23.0)
    assert np.allclose(b, 1.7 * a, rtol=1e-12)
