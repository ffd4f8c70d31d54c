"""The package's errors: one base class, one subclass per kind of bad input.

``FalldetError`` subclasses ``ValueError`` (bad input is a bad value), so callers that
already catch ``ValueError`` keep working. The CLI (:mod:`falldet.run`) turns exactly
these into a one-line message and exit status 2; any other exception is a bug and
keeps its traceback.
"""

from __future__ import annotations


class FalldetError(ValueError):
    """Base class of every error falldet raises on bad input."""


class ConfigError(FalldetError):
    """A setting is unknown, of the wrong type or out of range (names the setting and the value)."""


class URDFError(FalldetError):
    """The URDF is missing, malformed, or not the four-link planar biped expected."""


class DiagramError(FalldetError):
    """A block diagram is wired wrongly: sizes, double wiring, unconnected input, algebraic loop."""


class DatasetError(FalldetError):
    """A data set directory, file or table is missing, corrupted or does not follow the schema."""


class SimulationError(FalldetError):
    """The simulation cannot go on as specified (e.g. an event handler that never settles)."""


__all__ = ["ConfigError", "DatasetError", "DiagramError", "FalldetError", "SimulationError", "URDFError"]
