"""Exceptions and warnings raised by hopperflow.

Every error about a user's input is an :class:`InputError` (a ``ValueError``)
whose message names the input, what was given and what is allowed, in one
line. The command line prints that line and exits with status 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """An input that makes no physical sense or is outside the allowed range."""


class SolverError(ArithmeticError):
    """A computation produced a non-finite or otherwise unusable result."""


class ExtrapolationWarning(UserWarning):
    """The material fits are used outside the friction range they were made for."""


class UnboundedFlowWarning(UserWarning):
    """A smooth-walled radial flow whose stress ratio is too low for the walls to carry the
    weight (K < 3/2 in a cone, K < 2 in a wedge): its V_hat grows without bound with r1."""
