"""Shooting across a hopper in theta, shared by the theta-resolved stress fields (internal).

A radial stress field ``sigma = rho_b g r Y(theta)`` solves first-order ODEs in theta
from the axis (symmetry; a regular series start in the cone) to the wall, with one
free constant at the axis found by shooting on a wall condition. :func:`shoot`
integrates many values of that constant at once, stacked into one vectorised system
(one set of adaptive steps for all, so differences between members are smooth in the
parameter: central differences of a stack ``p (1 + eps)``, ``p``, ``p (1 - eps)`` give
the derivatives Newton needs without variational equations written by hand).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import SolverError

#: Tolerances of the theta integration: converged to ~1e-11 relative.
RTOL = 1e-11
ATOL = 1e-13
#: Relative step of the central differences in the shooting parameter: large enough that
#: the second difference (~ EPS^2) stands well above the integration error (~ RTOL).
EPS = 1e-3


@dataclass
class Shot:
    """End state (``y``, shape (n_state, n_members)) at ``theta`` and its derivative."""

    theta: float
    y: np.ndarray
    dy: np.ndarray
    sol: object = None


def shoot(
    rhs, start, params, theta_end: float, dense: bool = False, rtol: float | None = None
) -> Shot:
    """Integrate ``dy/dtheta = rhs(theta, y)`` (vectorised over members) from the axis.

    ``start(params) -> (theta0, y0)`` gives the start of every member (``y0`` of shape
    (n_state, n_members)); ``params`` is the array of shooting parameters.
    """
    rtol = RTOL if rtol is None else rtol
    params = np.atleast_1d(np.asarray(params, dtype=float))
    theta0, y0 = start(params)
    n_state = y0.shape[0]

    def f(theta, flat):
        return rhs(theta, flat.reshape(n_state, -1)).ravel()

    with np.errstate(all="ignore"):
        sol = solve_ivp(
            f,
            (theta0, theta_end),
            y0.ravel(),
            method="DOP853",
            rtol=rtol,
            atol=ATOL * rtol / RTOL,
            dense_output=dense,
        )
    y = sol.y[:, -1].reshape(n_state, -1)
    if not sol.success or not np.isfinite(y).all():
        raise SolverError(
            "the stress field could not be integrated across the hopper "
            f"({sol.message.rstrip('.')}); no radial stress field exists for these inputs"
        )
    with np.errstate(all="ignore"):
        dy = rhs(theta_end, y)
    return Shot(theta_end, y, dy, sol if dense else None)


def stencil(p: float) -> np.ndarray:
    """The members ``p (1 - eps), p, p (1 + eps)`` of a central-difference stack."""
    return p * np.array([1 - EPS, 1.0, 1 + EPS])


def differences(values: np.ndarray, p: float):
    """First and second derivatives in ``p`` from values on :func:`stencil`."""
    h = EPS * p
    lo, mid, hi = values
    return (hi - lo) / (2 * h), (hi - 2 * mid + lo) / (h * h)
