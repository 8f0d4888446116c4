"""Run configuration: frozen, validated dataclasses loaded from TOML.

Units everywhere: mm, N, MPa, °C, and degrees for angles. Input is validated here, where it
enters; nothing deeper re-checks. Every error names the key, its value and what is allowed.

Modules: `schema` (the sections and their fields' rules), `validation` (the value rules and the
cross-section checks), `tomlio` (TOML reading and writing), `root` (`Config`), `presets`
(`resolve`, the config with the presets filled in).

Example:
    >>> from tcpa.config import Config, resolve
    >>> cfg = Config.default().replace(**{"geometry.pitch": 5.0, "mesh.per_turn": 16})
    >>> Config.from_toml(cfg.to_toml()) == cfg
    True
"""

from .presets import resolve
from .root import Config, config_from_dict, default_config, default_toml, load_config
from .schema import (MATERIAL_VARIANTS, SECTIONS, Contact, Core, Drive, Fiber, Geometry, Loading,
                     Material, Mesh, Model, Output, Solver, Twist)
from .tomlio import to_dict, to_toml
from .validation import ConfigError, config_warnings

__all__ = [
    "ConfigError",
    "Config",
    "Model",
    "Fiber",
    "Geometry",
    "Twist",
    "Material",
    "Core",
    "Loading",
    "Mesh",
    "Contact",
    "Solver",
    "Output",
    "Drive",
    "SECTIONS",
    "MATERIAL_VARIANTS",
    "load_config",
    "config_warnings",
    "config_from_dict",
    "default_config",
    "default_toml",
    "to_dict",
    "to_toml",
    "resolve",
]
