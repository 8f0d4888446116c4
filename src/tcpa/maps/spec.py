"""Map files: a base config, the axes of the design grid and the measures (docs/maps.md).

A map file is TOML:

    [map]       name, title, measures (default all), temperatures (extra strokes, °C),
                heatmap = {x, y} (default every pair of axes), fixed = {axis = value} (where the
                heat maps and trends cut the other axes; default each axis' middle value)
    [base]      overrides of tcpa's default config (model.kind = "periodic" unless set)
    [axes]      one entry per axis: a config key ("twist.surface_angle", "loading.load",
                "twist.chirality", ...) or a design variable (`spring_index`: D / d, sets
                geometry.coil_diameter; `pitch_angle`: degrees, sets geometry.pitch = π D tan θ),
                each a list of values or a {start, stop, num} range
    [optimize]  the design search (tcpa.maps.search)

Everything is checked where it is read, before anything runs; a design whose config is refused
(turns overlapping at rest, a core larger than the fiber) is not an error of the map: it is
reported as impossible in its row.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..config import ConfigError, config_from_dict
from ..config.tomlio import SECTIONS

__all__ = ["DERIVED", "MAPS", "MEASURES", "Axis", "Design", "MapSpec", "apply_values", "load_map",
           "map_text"]

MAPS = ["twist-index", "pitch"]
#: design variables that are not config keys, and what they set
DERIVED = {"spring_index": "geometry.coil_diameter = spring_index × geometry.fiber_diameter",
           "pitch_angle": "geometry.pitch = π D tan(pitch_angle), degrees"}
#: the measures a map can ask for (docs/maps.md, "Measures")
MEASURES = ("stroke_percent", "touch_temperature", "blocked_force", "blocked_stress", "work",
            "specific_work", "stiffness")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_TABLES = ("map", "base", "axes", "optimize")
_MAP_KEYS = ("name", "title", "measures", "temperatures", "heatmap", "fixed")


@dataclass(frozen=True)
class Axis:
    name: str  #: a config key 'section.key' or a DERIVED variable
    values: tuple  #: floats, or strings (a categorical axis such as the chirality)

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)


@dataclass(frozen=True)
class Design:
    index: int
    values: dict  #: axis name → value
    doc: dict | None  #: the design's config document (None: impossible)
    error: str = ""  #: why it is impossible


@dataclass(frozen=True)
class MapSpec:
    name: str
    title: str
    base: dict
    axes: tuple[Axis, ...]
    measures: tuple[str, ...]
    temperatures: tuple[float, ...]
    heatmaps: tuple[tuple[str, str], ...]  #: (x axis, y axis) pairs
    fixed: dict  #: axis → the value at which the heat maps and trends cut it
    optimize: dict  #: the [optimize] table, checked by tcpa.maps.search
    text: str

    def designs(self) -> list[Design]:
        """Every grid point, the last axis varying fastest."""
        out = []
        for i, combo in enumerate(itertools.product(*(a.values for a in self.axes))):
            values = dict(zip((a.name for a in self.axes), combo))
            doc = apply_values(self.base, values)
            try:
                config_from_dict(doc)
            except ConfigError as exc:
                out.append(Design(i, values, None, str(exc)))
                continue
            out.append(Design(i, values, doc))
        return out

    @property
    def columns(self) -> tuple[str, ...]:
        """map.csv's measure columns, in order."""
        cols = list(self.measures)
        for T in self.temperatures:
            cols.insert(cols.index("stroke_percent") + 1 if "stroke_percent" in cols else 0,
                        f"stroke_percent_{T:g}C")
        return tuple(cols)


def _set(doc: dict, key: str, value) -> None:
    section, name = key.split(".", 1)
    doc.setdefault(section, {})[name] = value


def _get(doc: dict, key: str):
    """A config key's value in doc, or the default config's."""
    section, name = key.split(".", 1)
    if name in doc.get(section, {}):
        return doc[section][name]
    return getattr(getattr(config_from_dict({}), section), name)


def apply_values(base: dict, values: dict) -> dict:
    """The config document of a design: base, then the config-key axes, then the design
    variables (spring_index before pitch_angle, which reads the coil diameter)."""
    doc = copy.deepcopy(base)
    for k, v in values.items():
        if k not in DERIVED:
            _set(doc, k, v)
    if "spring_index" in values:
        _set(doc, "geometry.coil_diameter", float(values["spring_index"]) * float(_get(doc, "geometry.fiber_diameter")))
    if "pitch_angle" in values:
        D = float(_get(doc, "geometry.coil_diameter"))
        _set(doc, "geometry.pitch", math.pi * D * math.tan(math.radians(float(values["pitch_angle"]))))
    return doc


def _axis(name: str, spec) -> Axis:
    field = f"axes.{name}"
    if name not in DERIVED:
        if "." not in name:
            raise ConfigError(field, spec, "unknown axis: a config key 'section.key' or one of "
                              + ", ".join(DERIVED))
        section, key = name.split(".", 1)
        if section not in SECTIONS:
            raise ConfigError(field, spec, f"unknown section '{section}'; allowed: " + ", ".join(SECTIONS))
        known = [f for f in SECTIONS[section].__dataclass_fields__ if not f.startswith("_")]
        if key not in known:
            raise ConfigError(field, spec, f"unknown key in [{section}]; allowed: " + ", ".join(known))
    if isinstance(spec, dict):
        extra = set(spec) - {"start", "stop", "num"}
        if extra or not {"start", "stop", "num"} <= set(spec):
            raise ConfigError(field, spec, "a range is {start, stop, num}")
        num = spec["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num <= 0:
            raise ConfigError(f"{field}.num", num, "must be an integer > 0")
        for k in ("start", "stop"):
            if not isinstance(spec[k], (int, float)) or isinstance(spec[k], bool):
                raise ConfigError(f"{field}.{k}", spec[k], "must be a number")
        values = tuple(float(v) for v in np.linspace(spec["start"], spec["stop"], num))
    elif isinstance(spec, list):
        if not spec:
            raise ConfigError(field, spec, "an axis needs at least one value")
        values = tuple(float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in spec)
    else:
        raise ConfigError(field, spec, "must be a list of values or a {start, stop, num} range")
    if len(set(values)) != len(values):
        raise ConfigError(field, spec, "its values must differ")
    return Axis(name, values)


def map_text(name_or_path: str) -> str:
    """The TOML text of a shipped map (by name) or of a file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ConfigError("map", name_or_path, "no such map file")
        return p.read_text()
    if name_or_path not in MAPS:
        raise ConfigError("map", name_or_path, "unknown map; allowed: " + ", ".join(MAPS) + ", or a .toml file")
    return resources.files(__package__).joinpath("data", f"{name_or_path}.toml").read_text()


def load_map(name_or_path: str) -> MapSpec:
    """Read and check a map (a shipped one by name, or a file): its tables and keys, its axes
    and measures, and that its base config and first design are valid configs."""
    text = map_text(name_or_path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("map", name_or_path, f"not valid TOML ({exc})") from None
    for key in doc:
        if key not in _TABLES:
            raise ConfigError(key, doc[key], "unknown table in a map; allowed: " + ", ".join(f"[{t}]" for t in _TABLES))
    head = doc.get("map", {})
    for key in head:
        if key not in _MAP_KEYS:
            raise ConfigError(f"map.{key}", head[key], "unknown key; allowed in [map]: " + ", ".join(_MAP_KEYS))
    name = head.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError("map.name", name, "must be a name of letters, digits, '_', '-' or '.'")
    base = copy.deepcopy(doc.get("base", {}))
    base.setdefault("model", {}).setdefault("kind", "periodic")
    try:
        cfg = config_from_dict(base)
    except ConfigError as exc:
        raise ConfigError(f"base: {exc.key}", exc.value, exc.allowed) from None
    if cfg.loading.mode != "isotonic":
        raise ConfigError("base: loading.mode", cfg.loading.mode, "must be 'isotonic': a map runs each "
                          "design at its load and holds it at its loaded length itself for the blocked force")
    if cfg.model.kind == "fiber":
        raise ConfigError("base: model.kind", "fiber", "a map's designs are coils: 'periodic' or 'coil'")
    raw_axes = doc.get("axes", {})
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise ConfigError("axes", raw_axes, "a map needs at least one axis")
    axes = tuple(_axis(k, v) for k, v in raw_axes.items())
    if "pitch_angle" in raw_axes and any(a.name == "geometry.pitch" for a in axes):
        raise ConfigError("axes.pitch_angle", raw_axes["pitch_angle"], "sets geometry.pitch: not both")
    if "spring_index" in raw_axes and any(a.name == "geometry.coil_diameter" for a in axes):
        raise ConfigError("axes.spring_index", raw_axes["spring_index"], "sets geometry.coil_diameter: not both")
    measures = head.get("measures", list(MEASURES))
    if not isinstance(measures, list) or not measures or any(m not in MEASURES for m in measures):
        raise ConfigError("map.measures", measures, "a list of: " + ", ".join(MEASURES))
    temps = head.get("temperatures", [])
    lo, hi = sorted((cfg.loading.T0, cfg.loading.T_end))
    if not isinstance(temps, list) or any(not isinstance(t, (int, float)) or isinstance(t, bool)
                                          or not lo <= t <= hi for t in temps):
        raise ConfigError("map.temperatures", temps, f"a list of temperatures within [{lo:g}, {hi:g}] °C "
                          "(the base's loading.T0 to T_end)")
    names = [a.name for a in axes]
    fixed = dict(head.get("fixed", {}))
    for k, v in fixed.items():
        if k not in names:
            raise ConfigError(f"map.fixed.{k}", v, "not an axis of the map; allowed: " + ", ".join(names))
        if v not in next(a for a in axes if a.name == k).values:
            raise ConfigError(f"map.fixed.{k}", v, "must be one of the axis' values")
    fixed = {a.name: fixed.get(a.name, a.values[len(a.values) // 2]) for a in axes}
    hm = head.get("heatmap")
    if hm is None:
        pairs = tuple((a.name, b.name) for a, b in itertools.combinations(axes, 2)
                      if len(a.values) > 1 and len(b.values) > 1)
    else:
        if not isinstance(hm, dict) or set(hm) != {"x", "y"} or hm["x"] not in names or hm["y"] not in names \
                or hm["x"] == hm["y"]:
            raise ConfigError("map.heatmap", hm, "must be {x = axis, y = another axis}; axes: " + ", ".join(names))
        pairs = ((hm["x"], hm["y"]),)
    spec = MapSpec(name, str(head.get("title", name)), base, axes, tuple(measures),
                   tuple(float(t) for t in temps), pairs, fixed, dict(doc.get("optimize", {})), text)
    designs = spec.designs()
    if all(d.doc is None for d in designs):
        raise ConfigError("axes", {a.name: list(a.values) for a in axes},
                          f"every design is impossible (the first: {designs[0].error})")
    return spec
