"""TOML reading and writing of the config: a file or TOML text to checked sections, and a config
back to a plain dict or to TOML text (with each key's documentation and units as a comment).
"""

from __future__ import annotations

import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import tomli_w

from .schema import SECTIONS
from .validation import ConfigError, check_value

__all__ = ["read_file", "read_text", "is_path", "sections_from_dict", "to_dict", "to_toml"]


def is_path(source: str | Path) -> bool:
    """Whether `source` names a file rather than holding TOML text: a Path, a str ending in
    '.toml', or a str naming an existing file."""
    if isinstance(source, Path):
        return True
    if source.endswith(".toml"):
        return True
    try:
        return Path(source).is_file()
    except (OSError, ValueError):  # too long a name, or a NUL in TOML text
        return False


def read_file(path: str | Path) -> dict:
    """The parsed TOML document in a file; ConfigError('<file>', path, ...) if unreadable."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError("<file>", str(path), f"cannot be read ({exc.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("<file>", str(path), f"is not valid TOML ({exc})") from None


def read_text(text: str) -> dict:
    """The parsed TOML document in `text`; ConfigError('<text>', its start, ...) if malformed."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        start = text if len(text) <= 40 else text[:37] + "..."
        raise ConfigError("<text>", start, f"is not valid TOML ({exc})") from None


def sections_from_dict(data: Any) -> dict[str, Any]:
    """Each section of a parsed TOML document, checked key by key in the document's order (a
    missing section gets its defaults)."""
    if not isinstance(data, dict):
        raise ConfigError("<file>", data, "must be a TOML document")
    for name in data:
        if name not in SECTIONS:
            raise ConfigError(name, data[name], "unknown section; allowed: " + ", ".join(SECTIONS))
    return {name: _section(name, cls, data.get(name, {})) for name, cls in SECTIONS.items()}


def _section(name: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(name, data, "must be a table")
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            raise ConfigError(f"{name}.{key}", data[key],
                              f"unknown key; allowed in [{name}]: " + ", ".join(known))
    values = {key: check_value(f"{name}.{key}", value, known[key].metadata["check"])
              for key, value in data.items()}
    return cls(**values)


def to_dict(cfg: Any) -> dict:
    """Plain dict of every set value (optional fields left unset are omitted)."""
    out: dict = {}
    for name in SECTIONS:
        sec = getattr(cfg, name)
        out[name] = {f.name: getattr(sec, f.name) for f in fields(sec) if getattr(sec, f.name) is not None}
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, dict):  # an inline table (a material table's columns)
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return tomli_w.dumps({"x": v}).split("=", 1)[1].strip()


def to_toml(cfg: Any, comments: bool = True, exclude: tuple[str, ...] = ()) -> str:
    """The config as TOML; with comments, each key carries its documentation and units and the
    unset optional keys are shown commented out; the sections in exclude are left out."""
    lines: list[str] = []
    for name in SECTIONS:
        if name in exclude:
            continue
        sec = getattr(cfg, name)
        lines.append(f"[{name}]")
        for f in fields(sec):
            value = getattr(sec, f.name)
            doc = f.metadata["doc"]
            if value is None:
                if comments:
                    lines.append(f"# {f.name} = ...  # {doc}")
                continue
            entry = f"{f.name} = {_toml_value(value)}"
            lines.append(f"{entry:<28} # {doc}" if comments else entry)
        lines.append("")
    return "\n".join(lines)
