"""Pictures (tcpa.render): the coil side by side, the a1 streaks' hand, the cross-section, and
their places in `tcpa run`, `tcpa view` and the study report. A coarse half turn keeps it quick."""

import math

import numpy as np
import pytest

import tcpa
from tcpa import render
from tcpa.cli import main
from tcpa.fem.assembly import State
from tcpa.studies import load_study
from tcpa.studies.report import write_outputs

COARSE = {"geometry.turns": 0.5, "mesh.per_turn": 8, "loading.T_end": 63.0,
          "loading.temperature_step": 20.0, "loading.load_increments": 1}
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def results():
    """The coarse coil, homochiral and heterochiral (right-handed coil), in memory."""
    base = tcpa.Config.default().replace(**COARSE)
    return {ch: tcpa.simulate(base.replace(**{"twist.chirality": ch}))
            for ch in ("homochiral", "heterochiral")}


def _coil_pixels(image):
    """Pixels that are not the white background."""
    return (image < 250).any(axis=2)


def _coloured(image):
    """Pixels far from grey (the heated coil's u_z colours; the undeformed coil is grey)."""
    rgb = image.astype(int)
    return (rgb.max(axis=2) - rgb.min(axis=2)) > 60


def test_coil_picture_shows_the_grey_undeformed_left_and_the_coloured_heated_right(results, tmp_path):
    res = results["homochiral"]
    image = res.render(tmp_path / "coil.png")
    assert image.shape == (800, 1600, 3) and image.dtype == np.uint8
    assert (tmp_path / "coil.png").read_bytes()[:8] == PNG
    assert 0.03 < _coil_pixels(image).mean() < 0.80
    body = slice(100, 700)  # below the title, above nothing but the length bar
    left, right = image[body, :800], image[body, 800:1350]  # right: short of the scalar bar
    assert _coloured(left).mean() < 0.002  # grey, black streaks, black text
    assert _coloured(right).mean() > 0.02  # the heated coil in the u_z colours
    # the heated coil is the displaced one: drawn with no displacement its outline differs
    still = tcpa.Result(res.curve, res.summary, res.config, res.model, State(np.zeros_like(res.state.u)))
    unmoved = render.render_coil(still)[body, 800:1350]
    assert _coloured(unmoved).mean() < 0.002
    assert np.logical_xor(_coil_pixels(right), _coil_pixels(unmoved)).mean() > 0.01


def test_the_window_sets_the_picture_size(results):
    assert render.render_coil(results["homochiral"], window=(640, 360)).shape == (360, 640, 3)


def test_the_increment_nearest_at_is_drawn(results):
    """At T0 (the load step) the heated coil has barely moved; at T_end it has."""
    res = results["homochiral"]
    early, late = render.render_coil(res, at=20.0), render.render_coil(res, at=63.0)
    assert not np.array_equal(early[:, 800:], late[:, 800:])
    assert _coloured(early[100:700, 800:1350]).sum() < _coloured(late[100:700, 800:1350]).sum()


def test_streaks_lie_on_the_surface_along_a1_at_the_outer_annulus_twist(results):
    res = results["homochiral"]
    model, cfg = res.model, res.config
    st = render.surface_streaks(model)
    r_f = cfg.geometry.fiber_radius
    q = model.centerline.closest_param(st.centres, np.full(len(st.centres), 0.5 * model.centerline.param_end))
    rho = np.linalg.norm(st.centres - model.centerline.point(q), axis=1)
    assert rho == pytest.approx(1.03 * r_f, rel=1e-3)  # on the surface, lifted 3 % off it
    n = cfg.twist.partitions  # 'mean' sampling: α at the outer annulus' mid-radius
    alpha = math.degrees(math.atan((n - 0.5) / n * math.tan(math.radians(cfg.twist.surface_angle))))
    assert st.angle == pytest.approx(alpha, abs=1.5)  # a1 is averaged over each element
    assert len(st.centres) == cfg.mesh.around * model.mesh.layers  # one per outer face
    assert (st.half_length > 0).all() and np.isfinite(st.segments()).all()


def test_heterochiral_and_homochiral_streaks_slant_opposite_ways(results):
    """The twist's hand: a1's angle to the fiber tangent about the outward normal is positive for
    the homochiral (right-handed fiber twist in a right-handed coil) coil and negative for the
    heterochiral one, undeformed and heated."""
    for ch, sign in (("homochiral", 1), ("heterochiral", -1)):
        res = results[ch]
        u = res.state.u
        for st in (render.surface_streaks(res.model), render.surface_streaks(res.model, u)):
            assert (sign * st.angle > 20.0).all() and (sign * st.angle < 35.0).all(), ch


def test_section_picture_shows_every_annulus(results, tmp_path):
    res = results["homochiral"]
    image = render.render_section(res, tmp_path / "section.png")
    assert image.shape == (800, 1200, 3)
    assert (tmp_path / "section.png").read_bytes()[:8] == PNG
    import matplotlib

    n = res.config.twist.partitions
    cmap = matplotlib.colormaps["tab10"].resampled(n)
    disk = image[150:750, 50:750].reshape(-1, 3).astype(int)
    for k in range(n):
        rgb = np.array(cmap(k)[:3]) * 255
        assert (np.abs(disk - rgb).max(axis=1) < 6).mean() > 0.005, f"annulus {k + 1}"


def test_bad_colour_and_missing_contact_field_are_refused(results):
    res = results["homochiral"]
    with pytest.raises(ValueError, match="color = 'stress'"):
        render.render_coil(res, color="stress")
    final_only = tcpa.Result(res.curve, res.summary, res.config, res.model, res.state)
    with pytest.raises(ValueError, match="no contact pressure"):
        render.render_coil(final_only, color="contact_pressure")


def test_view_renders_a_saved_folder_and_refuses_a_missing_one(results, tmp_path, capsys):
    out = results["homochiral"].save(tmp_path / "run")
    assert (out / "coil.png").read_bytes()[:8] == PNG  # Result.save writes it as tcpa run does
    (out / "coil.png").unlink()
    assert main(["view", str(out)]) == 0
    assert (out / "coil.png").read_bytes()[:8] == PNG
    assert main(["view", str(out), "--at", "43", "--color", "contact_pressure", "-o",
                 str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:8] == PNG
    capsys.readouterr()
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tcpa: error:") and err.count("\n") == 1


def test_render_false_writes_no_picture(results, tmp_path):
    res = results["homochiral"]
    quiet = tcpa.Result(res.curve, res.summary, res.config.replace(**{"output.render": False}),
                        res.model, res.state)
    quiet.save(tmp_path / "off")
    assert (tmp_path / "off" / "summary.json").exists() and not (tmp_path / "off" / "coil.png").exists()


def test_a_failed_render_only_warns(results, tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise render.RenderUnavailable("no OpenGL here\nsecond line")

    monkeypatch.setattr(render, "render_coil", broken)
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "coil.png").write_bytes(b"an earlier run's")
    results["homochiral"].save(tmp_path / "f")
    err = capsys.readouterr().err
    assert "tcpa: warning: coil.png not written: RenderUnavailable: no OpenGL here\n" in err
    assert "second line" not in err
    assert (tmp_path / "f" / "summary.json").exists() and not (tmp_path / "f" / "coil.png").exists()


def test_report_shows_each_variants_picture_where_it_exists(tmp_path):
    study = load_study("chirality")
    for name, pic in (("homochiral", True), ("heterochiral", False)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "curve.csv").write_text(
            "step,temperature,load,length,strain_loaded,strain_initial,stroke_percent\n"
            "1,23,0,10,0,0,\n2,60,0,9.9,-0.01,-0.01,\n")
        if pic:
            (tmp_path / name / "coil.png").write_bytes(PNG)
    write_outputs(study, tmp_path, {n: {"status": "done", "wall_s": 1.0}
                                    for n in ("homochiral", "heterochiral")}, 1.0)
    report = (tmp_path / "report.md").read_text()
    assert "![homochiral](homochiral/coil.png)" in report
    assert "heterochiral/coil.png" not in report
    assert report.index("| heterochiral | done") < report.index("![homochiral]")
