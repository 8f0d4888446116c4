"""Resolution of a config against its material presets: every optional constant the user left
unset replaced by the value a run uses, as summary.json and config.resolved.toml record it.
"""

from __future__ import annotations

import dataclasses

from ..materials import EPOXY, NYLON66
from .root import Config

__all__ = ["resolve"]


def resolve(cfg: Config) -> Config:
    """The config with every optional material and core constant filled from the preset
    (material.preset's elastic constants in MPa, sigmoid in °C and 1/°C, CTE polynomials in
    1/°C; core.material's E in MPa, α in 1/°C), material.T_ref (°C) set to loading.T0 where
    unset and fiber.length (mm) to 40 r_f where unset. Values the user gave are kept.

    Example:
        >>> from tcpa.config import Config, resolve
        >>> r = resolve(Config.default())
        >>> r.material.E11_glassy, r.material.T_ref, r.core.E, r.fiber.length
        (2390.0, 23.0, 1000.0, 20.0)
    """
    m = cfg.material
    fill = NYLON66 if m.preset == "nylon66" else {k: NYLON66[k] for k in ("alpha11", "alpha22", "density")}
    mat = dataclasses.replace(m, **{k: (getattr(m, k) if getattr(m, k) is not None else v)
                                    for k, v in fill.items()},
                              T_ref=m.T_ref if m.T_ref is not None else cfg.loading.T0)
    c = cfg.core
    core = dataclasses.replace(c, **{k: (getattr(c, k) if getattr(c, k) is not None else v)
                                     for k, v in EPOXY.items()})
    fiber = cfg.fiber
    if fiber.length is None:
        fiber = dataclasses.replace(fiber, length=40.0 * cfg.geometry.fiber_radius)
    return dataclasses.replace(cfg, material=mat, core=core, fiber=fiber)
