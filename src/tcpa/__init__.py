"""tcpa: finite-element simulation of twisted and coiled polymer actuators."""

__version__ = "0.1.0"
