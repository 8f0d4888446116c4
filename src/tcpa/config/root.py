"""`Config`, the whole run's configuration: one validated section per TOML table, checked as a
whole on construction, with its TOML reading and writing and dotted-key replacement.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import tomlio
from .schema import (SECTIONS, Contact, Core, Drive, Fiber, Geometry, Loading, Material, Mesh, Model,
                     Output, Periodic, Solver, Twist)
from .validation import ConfigError, check_config

__all__ = ["Config", "config_from_dict", "load_config", "default_config", "default_toml"]


@dataclass(frozen=True)
class Config:
    """A validated run configuration (units: mm, N, MPa, °C, degrees).

    Construction checks that each section is of its class and applies the rules that tie
    sections together (the coil does not self-intersect, the core fits in the fiber, the
    material's stiffness is positive definite over the run's temperatures, ...); each section
    has already applied its own fields' rules. Every refusal is a one-line `ConfigError`.

    Example:
        >>> from tcpa.config import Config, Geometry
        >>> cfg = Config(geometry=Geometry(pitch=5.0))
        >>> cfg.geometry.pitch, cfg.twist.chirality
        (5.0, 'homochiral')
    """

    model: Model = field(default_factory=Model)
    fiber: Fiber = field(default_factory=Fiber)
    periodic: Periodic = field(default_factory=Periodic)
    geometry: Geometry = field(default_factory=Geometry)
    twist: Twist = field(default_factory=Twist)
    material: Material = field(default_factory=Material)
    core: Core = field(default_factory=Core)
    loading: Loading = field(default_factory=Loading)
    mesh: Mesh = field(default_factory=Mesh)
    contact: Contact = field(default_factory=Contact)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    drive: Drive = field(default_factory=Drive)

    def __post_init__(self) -> None:
        for name, cls in SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(name, getattr(self, name), f"must be a {cls.__name__}")
        check_config(self)

    @property
    def fiber_twist_sign(self) -> int:
        """s = +1 right-handed fiber twist, -1 left-handed (s = h homochiral, -h heterochiral)."""
        h = self.geometry.sign
        return h if self.twist.chirality == "homochiral" else -h

    @classmethod
    def default(cls) -> Config:
        """The built-in default: the paper's validation coil (D = 4.35 mm, d = 1 mm, p = 4.57 mm,
        5 turns, α_f = 31°, P = 0.1 N, heated from 23 °C to 122 °C).

        Example:
            >>> Config.default().geometry.coil_diameter
            4.35
        """
        return cls()

    @classmethod
    def from_toml(cls, source: str | Path) -> Config:
        """A validated config from a TOML file or TOML text.

        Args:
            source: a `pathlib.Path`, or a str that is a path if it ends in '.toml' or names an
                existing file, and TOML text otherwise. Missing sections and keys take their
                defaults.

        Raises:
            ConfigError: unreadable file, malformed TOML, or an invalid key or value.

        Example:
            >>> Config.from_toml("[geometry]\\npitch = 5.0").geometry.pitch
            5.0
            >>> cfg = Config.from_toml("my_coil.toml")  # a file  # doctest: +SKIP
        """
        if tomlio.is_path(source):
            return load_config(source)
        return cls(**tomlio.sections_from_dict(tomlio.read_text(source)))

    def to_toml(self, comments: bool = True) -> str:
        """The config as TOML text; `Config.from_toml` of it gives back an equal config.

        Args:
            comments: document each key (units) in a trailing comment and list the unset
                optional keys commented out; False gives the bare keys and values.

        Example:
            >>> print(Config.default().to_toml(comments=False).splitlines()[1])
            kind = "coil"
        """
        return tomlio.to_toml(self, comments)

    def to_dict(self) -> dict:
        """`{section: {key: value}}` of every set value (unset optional keys omitted), in the
        TOML's units.

        Example:
            >>> Config.default().to_dict()["geometry"]["pitch"]
            4.57
        """
        return tomlio.to_dict(self)

    def replace(self, **changes: Any) -> Config:
        """A new validated config with some values changed.

        Args:
            **changes: dotted keys `"section.key"` (the TOML's names and units) with new values,
                checked by the same rules as the TOML (ints given for floats become floats; None
                unsets an optional key), and/or whole sections by name (`geometry=Geometry(...)`);
                dotted keys apply on top of a section given in the same call.

        Raises:
            ConfigError: an unknown section or key (named by its dotted key), a value against
                its rule, or a cross-section rule broken by the result.

        Example:
            >>> cfg = Config.default().replace(**{"geometry.pitch": 5.0, "twist.chirality": "heterochiral"})
            >>> cfg.geometry.pitch, cfg.fiber_twist_sign
            (5.0, -1)
        """
        sections: dict[str, Any] = {}
        dotted: dict[str, dict[str, Any]] = {}
        for key, value in changes.items():
            name, dot, name_in_section = key.partition(".")
            if name not in SECTIONS:
                raise ConfigError(key, value, "unknown section; allowed: " + ", ".join(SECTIONS))
            if dot:
                dotted.setdefault(name, {})[name_in_section] = value
            elif not isinstance(value, SECTIONS[name]):
                raise ConfigError(key, value, f"must be a {SECTIONS[name].__name__}")
            else:
                sections[name] = value
        for name, values in dotted.items():
            known = [f.name for f in dataclasses.fields(SECTIONS[name])]
            for key, value in values.items():
                if key not in known:
                    raise ConfigError(f"{name}.{key}", value,
                                      f"unknown key; allowed in [{name}]: " + ", ".join(known))
            sections[name] = dataclasses.replace(sections.get(name, getattr(self, name)), **values)
        return dataclasses.replace(self, **sections)


def config_from_dict(data: dict) -> Config:
    """Validate a parsed TOML document (`{section: {key: value}}`) and build the Config."""
    return Config(**tomlio.sections_from_dict(data))


def load_config(path: str | Path) -> Config:
    """Read a TOML file into a validated Config (a material table's path relative to the file)."""
    doc = tomlio.read_file(path)
    table = doc.get("material", {}).get("table") if isinstance(doc.get("material"), dict) else None
    if isinstance(table, str) and not Path(table).is_absolute():
        doc["material"]["table"] = str(Path(path).parent / table)
    return Config(**tomlio.sections_from_dict(doc))


def default_config() -> Config:
    """The built-in default config (`Config.default()`)."""
    return Config()


def default_toml() -> str:
    """The default config as commented TOML, what `tcpa config --default` prints."""
    head = ("# tcpa configuration (units: mm, N, MPa, °C, degrees).\n"
            "# The built-in default is the paper's validation coil.\n\n")
    return head + tomlio.to_toml(default_config())
