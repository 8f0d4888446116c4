"""tcpa: finite-element simulation of twisted and coiled polymer actuators.

The library in five names (units everywhere: mm, N, MPa, °C, degrees):

    >>> import tcpa
    >>> cfg = tcpa.Config.default().replace(**{"twist.chirality": "heterochiral"})
    >>> res = tcpa.simulate(cfg, progress=True)      # doctest: +SKIP
    >>> res.curve[["temperature", "stroke_percent"]]  # doctest: +SKIP
    >>> res.plot(); res.save("results")               # doctest: +SKIP
    >>> tcpa.load("results").summary["peak_stroke_percent"]  # doctest: +SKIP

`Config` is the validated, frozen configuration; `simulate` runs one case in memory and
returns a `Result`; `load` reads a result folder back; `study` runs one of the paper's studies
(or a study file) in parallel; `design_map` runs a design map (thousands of periodic-cell
designs) in parallel; `drive` drives the muscle electrically in time; `calibrate` fits material parameters to
measured curves. The command line (`tcpa run`, `tcpa study`, `tcpa map`, `tcpa optimize`)
sits on top of these.
"""

__version__ = "0.1.0"

from .config import Config, ConfigError  # noqa: E402

__all__ = ["Config", "ConfigError", "DriveResult", "MapResult", "Result", "StepFailure", "StudyResult",
           "calibrate", "design_map", "drive", "load", "simulate", "study", "__version__"]

_LAZY = {"simulate": ("simulation", "simulate"), "Result": ("results", "Result"),
         "load": ("results", "load"), "study": ("studies", "study"),
         "StudyResult": ("studies", "StudyResult"), "StepFailure": ("solve.stepping", "StepFailure"),
         "design_map": ("maps", "design_map"), "MapResult": ("maps", "MapResult"),
         "drive": ("heating", "drive"), "DriveResult": ("heating", "DriveResult"),
         "calibrate": ("calibration", "calibrate")}


def __getattr__(name: str):
    """The solver-side names are imported on first use, so that `import tcpa` (and the CLI's
    config commands) stay quick."""
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'tcpa' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
