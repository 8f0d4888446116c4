"""The Config API: validation on construction, dotted-key replace, TOML round trips, resolve."""

import ast
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from tcpa.config import (SECTIONS, Config, ConfigError, Geometry, Material, Mesh, Twist, config_from_dict,
                         resolve, to_dict)
from tcpa.materials import EPOXY, NYLON66


def _toml_error(doc: dict) -> ConfigError:
    with pytest.raises(ConfigError) as e:
        config_from_dict(doc)
    return e.value


def test_section_constructor_refuses_with_the_toml_message():
    with pytest.raises(ConfigError) as e:
        Geometry(pitch=-1.0)
    assert str(e.value) == "geometry.pitch = -1.0: must be > 0"
    assert str(e.value) == str(_toml_error({"geometry": {"pitch": -1.0}}))


def test_replace_refuses_with_the_toml_message():
    with pytest.raises(ConfigError) as e:
        Config.default().replace(**{"geometry.pitch": -1.0})
    assert (e.value.key, e.value.value, e.value.allowed) == ("geometry.pitch", -1.0, "must be > 0")


@pytest.mark.parametrize("key,value", [
    ("twist.partitions", 0), ("twist.partitions", 2.5), ("material.alpha11", [1, 2]),
    ("solver.line_search", "yes"), ("mesh.element", "hex8"), ("loading.T0", -300),
    ("geometry.fiber_diameter", 5.0),  # a cross-section rule: the tube self-intersects
    ("material.nu23", 0.99),  # the stiffness is not positive definite
])
def test_replace_and_toml_give_the_same_error(key, value):
    section, name = key.split(".")
    with pytest.raises(ConfigError) as e:
        Config.default().replace(**{key: value})
    assert str(e.value) == str(_toml_error({section: {name: value}}))


def test_cross_section_rule_through_replace():
    with pytest.raises(ConfigError) as e:
        Config.default().replace(**{"geometry.fiber_diameter": 5.0})
    assert e.value.key == "geometry.fiber_diameter"
    assert "self-intersects" in str(e.value)


def test_replace_with_an_unknown_key_names_it():
    with pytest.raises(ConfigError) as e:
        Config.default().replace(**{"geometry.pich": 2.0})
    assert e.value.key == "geometry.pich" and "unknown key" in str(e.value)
    with pytest.raises(ConfigError) as e:
        Config.default().replace(**{"geometri.pitch": 2.0})
    assert e.value.key == "geometri.pitch" and "unknown section" in str(e.value)


def test_replace_changes_only_the_given_values():
    base = Config.default()
    cfg = base.replace(**{"geometry.pitch": 2.0, "twist.chirality": "heterochiral", "mesh.per_turn": 16})
    assert (cfg.geometry.pitch, cfg.twist.chirality, cfg.mesh.per_turn) == (2.0, "heterochiral", 16)
    assert cfg.geometry.coil_diameter == base.geometry.coil_diameter and cfg.loading == base.loading
    assert base.geometry.pitch == 4.57  # the original is untouched


def test_replace_takes_whole_sections_and_dotted_keys_on_top():
    cfg = Config.default().replace(geometry=Geometry(turns=3.0), **{"geometry.pitch": 5.0})
    assert (cfg.geometry.turns, cfg.geometry.pitch) == (3.0, 5.0)
    with pytest.raises(ConfigError, match="must be a Geometry"):
        Config.default().replace(geometry=Mesh())


def test_construction_normalises_numbers():
    g = Geometry(pitch=5)
    assert type(g.pitch) is float and g == Geometry(pitch=5.0)
    m = Material(alpha11=[0, 1, 2])
    assert m.alpha11 == [0.0, 1.0, 2.0] and all(type(c) is float for c in m.alpha11)
    assert Config(material=m).to_toml() == Config(material=Material(alpha11=[0.0, 1.0, 2.0])).to_toml()


def test_config_refuses_a_section_of_the_wrong_class():
    with pytest.raises(ConfigError) as e:
        Config(twist=Mesh())
    assert e.value.key == "twist"
    assert Config(twist=Twist(partitions=3)).twist.partitions == 3


_NON_DEFAULT = {"model.kind": "fiber", "fiber.length": 12.5, "geometry.handedness": "left",
                "twist.chirality": "heterochiral", "twist.surface_angle": 40, "material.variant": "cte_d",
                "material.nu12": 0.3, "material.alpha22": [1e-9, 2e-7, 1e-4], "core.radius": 0.2,
                "loading.T_end": 80.0, "mesh.per_turn": 12, "contact.penalty": 50.0,
                "solver.linear_solver": "superlu", "output.plot": False}


@pytest.mark.parametrize("cfg", [Config.default(), Config.default().replace(**_NON_DEFAULT)],
                         ids=["default", "non_default"])
@pytest.mark.parametrize("comments", [True, False])
def test_toml_round_trip(cfg, comments):
    assert Config.from_toml(cfg.to_toml(comments=comments)) == cfg


def test_non_default_config_differs_from_the_default():
    cfg = Config.default().replace(**_NON_DEFAULT)
    assert cfg != Config.default()
    assert cfg.to_dict()["twist"]["surface_angle"] == 40.0 and cfg.to_dict() == to_dict(cfg)
    assert "penalty" not in Config.default().to_dict()["contact"]


def test_from_toml_reads_a_path_or_text(tmp_path):
    text = "[geometry]\npitch = 5.0\n[mesh]\nper_turn = 16\n"
    p = tmp_path / "coil.toml"
    p.write_text(text)
    plain = tmp_path / "coil.cfg"  # an existing file without the .toml suffix
    plain.write_text(text)
    want = Config.default().replace(**{"geometry.pitch": 5.0, "mesh.per_turn": 16})
    for source in (text, p, str(p), str(plain)):
        assert Config.from_toml(source) == want, source
    with pytest.raises(ConfigError, match="cannot be read"):
        Config.from_toml(str(tmp_path / "missing.toml"))
    with pytest.raises(ConfigError, match="not valid TOML") as e:
        Config.from_toml("[geometry\npitch = 2")
    assert e.value.key == "<text>"


def test_resolve_fills_the_presets():
    cfg = Config.default().replace(**{"material.nu12": 0.3, "core.radius": 0.2})
    r = resolve(cfg)
    for key, value in NYLON66.items():
        assert getattr(r.material, key) == (0.3 if key == "nu12" else value), key
    assert (r.core.E, r.core.nu, r.core.alpha) == (EPOXY["E"], EPOXY["nu"], EPOXY["alpha"])
    assert r.material.T_ref == cfg.loading.T0
    assert r.fiber.length == 40.0 * cfg.geometry.fiber_radius
    assert r.geometry == cfg.geometry and resolve(r) == r
    assert cfg.material.E11_glassy is None  # the input is untouched


def test_materials_does_not_import_config():
    """The layering is config -> materials, one way (`import tcpa` itself loads both)."""
    import tcpa.materials

    tree = ast.parse(Path(tcpa.materials.__file__).read_text())
    imported = [node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    imported += [a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names]
    assert not [m for m in imported if m.split(".")[-1] == "config" or m.startswith("tcpa.config")]


_FIELDS = [f"{name}.{f}" for name, cls in SECTIONS.items() for f in cls.__dataclass_fields__] + ["geometry.x"]
_values = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(), st.text(max_size=8),
                    st.lists(st.floats(-1, 1), max_size=4))


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(st.sampled_from(_FIELDS), _values, max_size=3))
def test_replace_never_raises_anything_but_config_error(changes):
    try:
        cfg = Config.default().replace(**changes)
    except ConfigError as exc:
        assert str(exc).split(" = ")[0] == exc.key
    else:
        assert Config.from_toml(cfg.to_toml()) == cfg
