"""A general boundary-value solver for the smooth-walled radial flow, any closure K.

The momentum balance of the radial flow (cone ``m = 2``, wedge ``m = 1``)

.. math::  \\frac{d\\hat\\sigma}{d\\hat r} = m\\phi\\hat V^2\\hat r^{-2m-1}
           + m(K - 1)\\frac{\\hat\\sigma}{\\hat r} - \\phi,\\qquad
           \\hat\\sigma(1) = \\hat\\sigma(\\hat r_1) = 0,

with a stress ratio ``K(r_hat, sigma_hat, V_hat)`` that may depend on the solution
(mu(I), where the inertial number does) is a nonlinear eigenvalue problem for
``V_hat``. :func:`solve_bvp` solves it by collocation (scipy's ``solve_bvp``, V_hat an
unknown parameter) and checks the result; the closed forms of :mod:`.microstructure`
and :mod:`.hourglass` are its fast special cases, and the tests check it against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_bvp as _scipy_solve_bvp

from .. import _validate
from .._names import Label
from ..errors import SolverError
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ._common import check_r1


@dataclass(frozen=True)
class BVPSolution:
    """``V_hat`` and the profiles on the solver's final mesh (``r`` from 1 to ``r1``)."""

    V_hat: float
    r: np.ndarray
    sigma_rr: np.ndarray
    K: np.ndarray
    nodes: int
    sol: object

    def __repr__(self) -> str:
        return f"BVPSolution(V_hat={self.V_hat:.10g}, nodes={self.nodes})"


def solve_bvp(
    K,
    r1,
    geometry=None,
    phi: float = 0.6,
    tol: float = 1e-10,
    nodes: int = 60,
    V_guess: float = 2.0,
    max_nodes: int = 200_000,
) -> BVPSolution:
    """Solve the radial momentum balance for a closure ``K(r, sigma, V) -> array``.

    Parameters
    ----------
    K : callable
        Stress ratio (``m K_bar`` the sum of ``sigma_ii/sigma_rr`` over the converging
        directions) at radii ``r`` [-], stresses ``sigma`` (over ``rho_p g r0``) and flow
        rate ``V`` (arrays of the mesh's shape).
    r1 : float
        Top radius over the arch radius, ``> 1``.
    geometry : Cone or Wedge, optional
    phi : float
        Solids volume fraction (scales sigma).
    tol, nodes, max_nodes : float, int
        scipy's collocation tolerance, initial uniform mesh, mesh limit.
    V_guess : float
        Starting V_hat.
    """
    geometry = _DEFAULT_GEOMETRY if geometry is None else geometry
    m = geometry.m
    r1 = float(check_r1(r1))
    phi = float(_validate.in_open_interval(Label("solids_fraction"), phi, 0, 1))

    def f(r, y, p):
        V = p[0]
        s = y[0]
        return np.vstack([m * phi * V * V * r ** (-2 * m - 1) + m * (K(r, s, V) - 1) * s / r - phi])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0]])

    r = np.linspace(1.0, r1, nodes)
    guess = phi * (r - 1) * (r1 - r) / (r1 - 1)
    with np.errstate(all="ignore"):
        sol = _scipy_solve_bvp(f, bc, r, guess[None, :], p=[V_guess], tol=tol, max_nodes=max_nodes)
    if not sol.success:
        raise SolverError(f"the radial boundary-value problem did not converge ({sol.message})")
    V = float(sol.p[0])
    if not (math.isfinite(V) and V > 0 and np.isfinite(sol.y).all()):
        raise SolverError("the radial boundary-value problem gave a non-finite flow rate")
    with np.errstate(all="ignore"):
        Kx = np.asarray(K(sol.x, sol.y[0], V), dtype=float) * np.ones_like(sol.x)
    return BVPSolution(abs(V), sol.x, sol.y[0], Kx, sol.x.size, sol)
