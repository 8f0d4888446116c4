"""Studies: shipped study files validate, bad ones fail with the field named, and the claim
checks and the report work on given curves (tests/system/test_studies.py runs studies)."""

import pytest

from tcpa.cli import main
from tcpa.config import ConfigError
from tcpa.studies import STUDIES, load_study
from tcpa.studies.report import check_claims, contraction_at, first_contact, write_outputs


@pytest.mark.parametrize("name", STUDIES)
def test_shipped_studies_validate(name):
    s = load_study(name)
    assert s.name == name and s.variants


def test_show_prints_the_study(capsys):
    assert main(["study", "twist", "--show"]) == 0
    assert "[[variant]]" in capsys.readouterr().out


@pytest.mark.parametrize("text, message", [
    ('[study]\nname = "x"\n', "a study needs at least one [[variant]]"),
    ('[study]\nname = "x"\n[[variant]]\nname = "a"\n[[variant]]\nname = "a"\n', "must be unique"),
    ('[study]\nname = "x"\n[[variant]]\nname = "a"\ntwist = { surface_angle = 120.0 }\n',
     "variant a: twist.surface_angle = 120.0"),
    ('[study]\nname = "x"\n[base]\nmesh = { kind = "hex" }\n[[variant]]\nname = "a"\n', "variant a: mesh.kind"),
])
def test_bad_study_files_name_the_field(tmp_path, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_study(str(p))


def test_unknown_study_exits_2(capsys):
    assert main(["study", "nonsense"]) == 2
    assert "unknown study" in capsys.readouterr().err


def test_claim_checks_can_fail():
    out = check_claims("chirality", {"homochiral": -1.0, "heterochiral": 2.0}, {}, "strain_initial")
    assert [ok for _, ok, _ in out] == [False, False]
    out = check_claims("cte", {"reference": 10.0, "a": -1.0, "b": 5.0, "c": 7.0, "f": 10.2}, {}, "stroke_percent")
    assert all(ok for _, ok, _ in out)


def _curve(path, rows):
    path.mkdir(parents=True)
    lines = ["step,temperature,load,length,strain_loaded,strain_initial,stroke_percent,contact_force"]
    lines += [f"{st},{T},0,{10 * (1 + e)},{e},{e},,{f}" for st, T, e, f in rows]
    (path / "curve.csv").write_text("\n".join(lines) + "\n")


def test_report_compares_again_before_the_coils_close(tmp_path):
    """Closed coils all stop near their solid length: the report adds the claims at the last
    temperature at which no variant touches, interpolated between increments."""
    study = load_study("twist")
    curves = {  # a42 contracts less than a20 at T max (both closed) but more before they touch
        "a20": [(1, 23, 0.0, 0), (2, 40, -0.10, 0), (2, 60, -0.20, 0), (2, 80, -0.45, 0.1)],
        "a42": [(1, 23, 0.0, 0), (2, 40, -0.20, 0), (2, 50, -0.30, 0), (2, 60, -0.40, 0.2),
                (2, 80, -0.44, 0.5)],
    }
    for name, rows in curves.items():
        _curve(tmp_path / name, rows)
    rows = [dict(zip(["step", "temperature", "strain_initial", "contact_force"], map(str, r)))
            for r in curves["a42"]]
    assert first_contact(rows) == (50.0, 60.0)
    assert contraction_at(rows, "strain_initial", 45.0) == pytest.approx(25.0)
    write_outputs(study, tmp_path, {n: {"status": "done", "wall_s": 1.0} for n in curves}, 1.0)
    report = (tmp_path / "report.md").read_text()
    head, before = report.split("### Before any coil closes (at 50 °C")
    assert "| a42 | done | 1.0 | 80.0 | +44.0000 | 60.0 |" in head
    assert "**NOT REPRODUCED** — stroke grows with α_f: a20 +45.000 %, a42 +44.000 %" in head
    # at 50 °C: a20 15 % (between 40 and 60 °C), a42 30 %
    assert "**REPRODUCED** — stroke grows with α_f: a20 +15.000 %, a42 +30.000 %" in before


def _perf_curve(folder, rows):
    folder.mkdir(parents=True)
    lines = ["step,temperature,load,length,strain_initial,stroke_percent,force"]
    lines += [",".join(map(str, r)) for r in rows]
    (folder / "curve.csv").write_text("\n".join(lines) + "\n")


def test_load_stroke_report_gives_work_against_load_and_its_peak(tmp_path):
    study = load_study("load_stroke")
    perf, results = {}, {}
    for name, P, L_hot in (("P000mN", 0.0, 9.0), ("P100mN", 0.1, 9.0), ("P200mN", 0.2, 9.5),
                           ("P300mN", 0.3, 10.5)):
        _perf_curve(tmp_path / name, [(1, 23, P, 11.0, 0.1, 0, P), (2, 122, P, L_hot, 0.0, 0, P)])
        work = P * (11.0 - L_hot)
        results[name] = {"status": "done", "wall_s": 1.0, "summary": {"performance": {
            "mode": "isotonic", "load_N": P, "length_loaded_mm": 11.0, "length_hot_mm": L_hot,
            "work_mJ": work, "specific_work_J_per_kg": work * 1e-3 / 1e-5}}}
    write_outputs(study, tmp_path, results, 1.0)
    report = (tmp_path / "report.md").read_text()
    assert "| P100mN | 0.1 | +18.1818 | 0.2 | 20 |" in report
    assert "Peak work 0.3 mJ (30 J/kg) at 0.2 N (P200mN; between the lightest and heaviest)." in report
    assert (tmp_path / "load_stroke.png").stat().st_size > 1000


def test_isometric_report_gives_passive_and_peak_force(tmp_path):
    study = load_study("isometric")
    results = {}
    for name, passive, peak in (("e00", 0.0, 0.2), ("e05", 0.5, 0.9)):
        _perf_curve(tmp_path / name, [(1, 23, 0, 11.0, 0.05, 0, passive), (2, 80, 0, 11.0, 0.05, 0, peak)])
        results[name] = {"status": "done", "wall_s": 1.0, "summary": {"performance": {
            "mode": "isometric", "passive_force_N": passive, "peak_force_N": peak,
            "peak_temperature_C": 80.0, "peak_blocked_force_N": peak - passive,
            "peak_stress_MPa": peak / 0.785, "force_at_T_end_N": peak}}}
    write_outputs(study, tmp_path, results, 1.0)
    report = (tmp_path / "report.md").read_text()
    assert "Metric: axial force on the held end (N)" in report
    assert "| e05 | 0.5 | 0.9 | 80 | +0.4 | 1.146 | 0.9 |" in report
    assert "| e05 | done | 1.0 | 80.0 | +0.9000 | – |" in report


def test_variants_are_labelled_in_the_papers_terms():
    from tcpa.studies.report import variant_label

    assert [variant_label(load_study("twist"), n) for n in ("a0", "a60")] == ["α_f = 0°", "α_f = 60°"]
    assert variant_label(load_study("anisotropy"), "mat1") == "Mat-1"
    assert variant_label(load_study("cte"), "a") == "CTE (a)"
    assert variant_label(load_study("isometric"), "e05") == "ε = 5 %"
    assert variant_label(load_study("twist"), "nonexistent") == "nonexistent"


def test_the_dearest_variants_are_sent_first():
    # the partition study's finest section is its dearest run (633 s against 90 s for the
    # coarsest in `tcpa study all`): sent first, it does not run alone at the end
    from tcpa.config import config_from_dict, resolve
    from tcpa.studies import estimated_cost

    study = load_study("partitions")
    cost = {v.name: estimated_cost(resolve(config_from_dict(study.config_doc(v)))) for v in study.variants}
    assert cost["n20"] > cost["n10"] > cost["n5"]
    assert cost["n20"] / cost["n5"] == pytest.approx(4**1.5)
    loads = load_study("load_stroke")
    costs = {estimated_cost(resolve(config_from_dict(loads.config_doc(v)))) for v in loads.variants}
    assert len(costs) == 1  # the same mesh and increments: their study order stands
