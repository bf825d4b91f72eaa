"""Exception tree of valve_twin: every error the package raises on purpose derives from here."""


class ValveTwinError(Exception):
    """Root of all valve_twin errors."""


class ParameterError(ValveTwinError, ValueError):
    """A model parameter is out of its bounds, of the wrong type, or unknown."""


class IntegrationError(ValveTwinError, RuntimeError):
    """An integration failed (step-size underflow, non-finite state, too many steps)."""


class RecordingError(ValveTwinError, OSError):
    """A recording cannot be written or read (unwritable path, disk full, not an MCAP file)."""
