"""The errors colony_abm raises for bad input and broken rules."""


class ColonyError(Exception):
    """Base class of every error colony_abm raises on purpose."""


class ScenarioError(ColonyError, ValueError):
    """A scenario value is unknown, of the wrong type or out of range.

    The message is one line and names the field, e.g.
    ``arena.radius: must be > 0, got -3.0``.
    """


class TransitionError(ColonyError, RuntimeError):
    """A robot tried a state change the switching system does not allow."""
