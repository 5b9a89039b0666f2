"""The exceptions quadctl raises, one hierarchy under :class:`QuadctlError`.

===================  ==========================================================================
class                raised when
===================  ==========================================================================
``ConfigError``      a scenario, campaign, vehicle, ``set=`` override or law parameter is
                     invalid or cannot be read (also a ``ValueError``); the message names the key
``InputError``       a per-tick law's measurement, reference or ``dt`` is invalid: a missing or
                     unknown key (a velocity given to the output-feedback law), a non-unit
                     quaternion, a non-finite value (also a ``ValueError``)
``GuardError``       a law's own guard stopped it (``.guard``: ``attitude_barrier``,
                     ``tilt_singular``, ``non_finite_control``, ``thrust_direction``,
                     ``tilt_limit``, ``body_tilt``); a guard stopping a *simulated run* is not
                     an exception: it is ``Run.outcome``
``OutputError``      an output file could not be written
``Interrupted``      Ctrl-C during a campaign (also a ``KeyboardInterrupt``); ``.partial`` holds
                     the finished runs as ``{"columns", "data", ...}``
===================  ==========================================================================
"""

from __future__ import annotations

__all__ = [
    "QuadctlError",
    "ConfigError",
    "InputError",
    "GuardError",
    "OutputError",
    "Interrupted",
]


class QuadctlError(Exception):
    """Base class of every quadctl error."""


class ConfigError(QuadctlError, ValueError):
    """An invalid or unreadable scenario, campaign, vehicle, override or parameter."""


class InputError(QuadctlError, ValueError):
    """An invalid input to a per-tick law (key, shape, unit quaternion, finiteness, ``dt``)."""


class GuardError(QuadctlError):
    """A control law's guard refused the tick; ``.guard`` names it."""

    guard: str | None = None

    def __init__(self, message: str, guard: str | None = None):
        super().__init__(message)
        if guard is not None:
            self.guard = guard


class OutputError(QuadctlError, OSError):
    """An output file could not be written."""


class Interrupted(QuadctlError, KeyboardInterrupt):
    """A campaign stopped by Ctrl-C; ``.partial`` holds the runs that finished."""

    partial: dict | None = None
