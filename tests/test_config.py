import tomllib

import pytest

from tcpa.config import ConfigError, Config, config_from_dict, default_config, default_toml, load_config, to_dict, to_toml


def test_default_toml_round_trips_to_the_default_config():
    text = default_toml()
    assert "# mm, mean coil diameter" in text
    cfg = config_from_dict(tomllib.loads(text))
    assert cfg == default_config()


def test_required_key_names_each_appear_once():
    text = default_toml()
    for key in ["coil_diameter", "fiber_diameter", "pitch", "turns", "handedness", "surface_angle",
                "chirality", "partitions", "sampling", "preset", "thermal_strain", "load", "T0",
                "T_end", "end"]:
        assert sum(1 for line in text.splitlines() if line.split("=")[0].strip() == key) == 1, key
    assert "[core]\nradius = " in text


def test_resolved_toml_reloads(tmp_path):
    from tcpa.config import resolve

    cfg = resolve(Config())
    p = tmp_path / "c.toml"
    p.write_text(to_toml(cfg, comments=False))
    assert load_config(p) == cfg


@pytest.mark.parametrize("doc,key,fragment", [
    ({"geometry": {"pitch": -1.0}}, "geometry.pitch", "must be > 0"),
    ({"geometry": {"pich": 2.0}}, "geometry.pich", "unknown key"),
    ({"twist": {"surface_angle": 90.0}}, "twist.surface_angle", "< 90"),
    ({"twist": {"partitions": 0}}, "twist.partitions", "integer from 1"),
    ({"twist": {"chirality": "left"}}, "twist.chirality", "one of"),
    ({"geometry": {"fiber_diameter": 5.0}}, "geometry.fiber_diameter", "self-intersects"),
    ({"geometry": {"pitch": 0.9}}, "geometry.pitch", "overlap"),
    ({"core": {"radius": 0.5}}, "core.radius", "< fiber radius"),
    ({"loading": {"temperature_step": 0.0}}, "loading.temperature_step", "> 0"),
    ({"material": {"nu12": 0.49, "nu23": 0.95}}, "material", "positive-definite"),
    ({"mesh": {"around": 10}}, "mesh.around", "multiple of 4"),
    ({"solver": {"line_search": "yes"}}, "solver.line_search", "true or false"),
    ({"material": {"alpha11": [1, 2]}}, "material.alpha11", "3 finite numbers"),
    ({"bogus": {}}, "bogus", "unknown section"),
])
def test_bad_input_names_the_key(doc, key, fragment):
    with pytest.raises(ConfigError) as e:
        config_from_dict(doc)
    assert e.value.key == key
    assert fragment in str(e.value)
    assert str(e.value).startswith(key)


def test_malformed_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[geometry\npitch = 2")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)


def test_chirality_sign():
    c = config_from_dict({"geometry": {"handedness": "left"}, "twist": {"chirality": "heterochiral"}})
    assert c.geometry.sign == -1 and c.fiber_twist_sign == 1
    assert default_config().fiber_twist_sign == 1


from hypothesis import given, settings, strategies as st

from tcpa.config import SECTIONS
from dataclasses import fields as _fields

_KEYS = {name: [f.name for f in _fields(cls)] + ["bogus"] for name, cls in SECTIONS.items()}
_values = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                    st.lists(st.floats(-1, 1), max_size=4), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@st.composite
def _documents(draw):
    doc = {}
    for name in draw(st.lists(st.sampled_from(list(_KEYS) + ["nosuch"]), max_size=4, unique=True)):
        keys = _KEYS.get(name, ["x"])
        table = {}
        for key in draw(st.lists(st.sampled_from(keys), max_size=4, unique=True)):
            v = draw(_values)
            if v is not None:
                table[key] = v
        doc[name] = table
    return doc


@settings(max_examples=300, deadline=None)
@given(_documents())
def test_loader_never_raises_anything_but_config_error(doc):
    try:
        config_from_dict(doc)
    except ConfigError as exc:
        assert str(exc).split(" = ")[0] == exc.key
