"""Build-time generator (mkdocs-gen-files): the configuration reference, `config.md`.

Everything on the page comes from `tcpa.config` as it is when the site is built: the sections and
their fields (`tcpa.config.SECTIONS`), each field's type annotation, `doc` metadata (units) and
default, its value rule (`check` metadata), and the one-line `ConfigError` a bad value gets,
obtained by constructing the section with that value. The cross-section rules' messages are
obtained the same way, through `Config.replace`. Nothing is copied by hand, so the page cannot
drift from the code: a rule whose bad value is no longer refused fails the build.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, fields

import json

import mkdocs_gen_files

import tcpa
from tcpa.config import SECTIONS, Config, ConfigError, default_toml

PAGE = "config.md"


def toml_value(value) -> str:
    """A value as it is written in a TOML file, on one line."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def fmt_num(x: float) -> str:
    return f"{x:g}"


def allowed(rule: tuple) -> str:
    """The value rule in words, from the rule tuple."""
    kind = rule[0]
    if kind == "float":
        _, lo, hi, lo_open, hi_open = rule
        parts = []
        if lo != -math.inf:
            parts.append(f"{fmt_num(lo)} {'<' if lo_open else '≤'} x")
        if hi != math.inf:
            parts.append(f"x {'<' if hi_open else '≤'} {fmt_num(hi)}")
        if not parts:
            return "any finite number"
        if len(parts) == 2:
            return f"{fmt_num(lo)} {'<' if lo_open else '≤'} x {'<' if hi_open else '≤'} {fmt_num(hi)}"
        return parts[0]
    if kind == "int":
        return f"an integer from {rule[1]} to {rule[2]}"
    if kind == "choice":
        return "one of " + ", ".join(f"`{toml_value(c)}`" for c in rule[1])
    if kind == "bool":
        return "`true` or `false`"
    if kind == "poly":
        return "a list of 3 finite numbers `[c2, c1, c0]`"
    if kind == "range":
        return "a list `[low, high]` of 2 finite numbers, low < high"
    if kind == "float_or":
        words = ", ".join(f"`{toml_value(w)}`" for w in rule[5])
        return allowed(("float",) + tuple(rule[1:5])) + f", or {words}"
    if kind == "table":
        return "a list of `[x, y]` pairs of finite numbers, x increasing"
    if kind == "material_table":
        return "a CSV file's path (docs/calibration.md, 'Material tables')"
    raise AssertionError(f"unknown rule {rule!r}: teach docs/gen/config_reference.py about it")


def bad_value(rule: tuple):
    """A value the rule refuses: just outside a bound where there is one, else a wrong type."""
    kind = rule[0]
    if kind == "float":
        _, lo, hi, lo_open, hi_open = rule
        if lo != -math.inf:
            return float(lo) if lo_open else float(lo) - 1.0
        if hi != math.inf:
            return float(hi) if hi_open else float(hi) + 1.0
        return "1e-5"  # a string where a number is needed
    if kind == "int":
        return rule[1] - 1
    if kind == "choice":
        return "nonsense"
    if kind == "bool":
        return "yes"
    if kind == "poly":
        return [1.0, 2.0]
    if kind == "range":
        return [100.0, -150.0]
    if kind == "float_or":
        return "nonsense"
    if kind == "table":
        return [[1.0, 0.0], [0.5, 1.0]]
    if kind == "material_table":
        return "no_such_fiber.csv"
    raise AssertionError(f"unknown rule {rule!r}")


def refusal(section: type, name: str, value) -> str:
    """The exact message of the ConfigError that constructing the section with value raises."""
    try:
        section(**{name: value})
    except ConfigError as exc:
        return str(exc)
    raise RuntimeError(f"{section.section_name}.{name} = {value!r} was accepted: "
                       "docs/gen/config_reference.py's bad value no longer breaks the rule")


def type_name(f) -> str:
    t = str(f.type).replace(" | None", "")
    return t + (" (optional)" if f.metadata["optional"] else "")


def default_text(f) -> str:
    value = f.default if f.default is not MISSING else f.default_factory()
    if value is None:
        return "unset: derived (see the description)"
    return f"`{toml_value(value)}`"


# Rules that span sections (tcpa.config.validation.check_config): a change that breaks each one,
# applied to the default config; the message is the one Config gives.
CROSS = [
    ({"geometry.fiber_diameter": 5.0}, "the fiber must be thinner than the coil"),
    ({"geometry.pitch": 1.0}, "the unloaded turns must not overlap"),
    ({"core.radius": 0.5}, "the core must lie inside the fiber"),
    ({"model.kind": "periodic", "contact.friction": 0.3}, "the periodic cell is frictionless"),
    ({"loading.T_end": 23.0}, "the heating step must change the temperature"),
    ({"loading.mode": "isometric", "loading.load": 0.1}, "an isometric test has no hanging load"),
    ({"loading.prestrain": 0.05}, "an isotonic test has no prestrain"),
    ({"model.kind": "fiber", "mesh.kind": "tet"}, "tetrahedra are meshed for the coil only"),
    ({"mesh.kind": "tet", "geometry.turns": 5.1}, "tet meshes are built in quarter turns"),
    ({"mesh.kind": "tet", "mesh.element": "hex27"}, "hex27 is a swept-mesh element"),
    ({"mesh.element": "hex27"}, "hex27 needs full integration"),
    ({"mesh.around": 10}, "the section's divisions come in quarters"),
    ({"model.kind": "periodic", "loading.end": "guided"}, "a periodic cell has no end"),
    ({"model.kind": "periodic", "mesh.kind": "tet", "geometry.turns": 5.0},
     "a periodic cell's end faces must match"),
    ({"material.nu12": 0.49, "material.E22_glassy": 5000.0},
     "the fiber's stiffness must be positive definite over the run"),
]


def cross_refusal(changes: dict) -> str:
    try:
        Config.default().replace(**changes)
    except ConfigError as exc:
        return str(exc)
    raise RuntimeError(f"Config.default().replace(**{changes!r}) was accepted: a cross-section "
                       "example in docs/gen/config_reference.py no longer breaks its rule")


def page() -> str:
    out = [
        "# Configuration reference",
        "",
        "A run is configured by a TOML file with the sections below (`tcpa run my.toml`), or in "
        "Python by `tcpa.Config.from_toml(...)` and `cfg.replace(**{\"section.key\": value})`. "
        "Every key not given takes its default. Units everywhere: mm, N, MPa, °C, degrees.",
        "",
        f"!!! note \"Generated from the code\"\n    This page is generated when the site is built "
        f"(tcpa {tcpa.__version__}) from `tcpa.config.SECTIONS`: each key's type, documentation, "
        "default and value rule are the schema's, and each *bad value* line is the message that "
        "constructing the section with that value actually raises (`tcpa.ConfigError`). The same "
        "line is what `tcpa run` and `tcpa config --check` print (after `tcpa: error: `, exit "
        "status 2) for a bad file.",
        "",
        "A key whose default is *unset* is optional: left out, its value is derived from a preset or "
        "from other keys (`tcpa.config.resolve`; `config.resolved.toml` in a result folder records "
        "the values used).",
        "",
        "Sections: " + ", ".join(f"[`[{name}]`](#{name})" for name in SECTIONS) + ".",
        "",
    ]
    for name, section in SECTIONS.items():
        doc = " ".join((section.__doc__ or "").split())
        doc = doc.removeprefix(f"[{name}]:").strip()  # the heading names the table already
        doc = doc[:1].upper() + doc[1:]
        out += [f"## `[{name}]` {{ #{name} }}", "", doc, ""]
        for f in fields(section):
            key = f"{name}.{f.name}"
            rule = f.metadata["check"]
            bad = bad_value(rule)
            out += [
                f"### `{key}` {{ #{key} }}",
                "",
                f.metadata["doc"],
                "",
                f"- **Type:** {type_name(f)}",
                f"- **Default:** {default_text(f)}",
                f"- **Allowed:** {allowed(rule)} <small>(rule `{rule!r}`)</small>",
                f"- **A bad value** (`{f.name} = {toml_value(bad)}`): `{refusal(section, f.name, bad)}`",
                "",
            ]
    out += [
        "## Rules across sections { #cross-section }",
        "",
        "Checked when a whole `Config` is made (`tcpa.config.validation.check_config`), after each "
        "section's own rules. Each row: a change to the default config that breaks the rule, and "
        "the message it gets.",
        "",
        "| Rule | Change to the default config | Message |",
        "| --- | --- | --- |",
    ]
    for changes, what in CROSS:
        change = ", ".join(f"`{k} = {toml_value(v)}`" for k, v in changes.items())
        msg = cross_refusal(changes).replace("|", "\\|")
        out.append(f"| {what} | {change} | `{msg}` |")
    out += [
        "",
        "## The default config file { #default-file }",
        "",
        "What `tcpa config --default` prints: every key with its default and its documentation.",
        "",
        "```toml",
        default_toml().rstrip("\n"),
        "```",
        "",
    ]
    return "\n".join(out)


with mkdocs_gen_files.open(PAGE, "w") as fh:
    fh.write(page())
mkdocs_gen_files.set_edit_path(PAGE, "gen/config_reference.py")
