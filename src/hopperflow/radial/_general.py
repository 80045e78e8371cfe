"""The microstructural radial flow from any diagonal top fabric, by ODE integration (internal).

The closed form of :mod:`._core` needs the fabric to start isotropic at the top, so
that it stays proportional to ``S_hat``. A user may give an anisotropic top fabric
(e.g. ``A_zz != 0`` in a wedge, left over from filling): then the fabric law

    dA/d(strain) = c1 S_hat + c2 A + c3 (A:S_hat) A     (no spin in radial flow)

is integrated component by component along the streamline, the stress comes from the
general tensor formula (:func:`hopperflow.constitutive.stress_over_p`), and the
momentum balance's integrating factor and both flow integrals are carried as extra
states. DOP853 at rtol 1e-12.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constitutive as cm
from ..errors import InputError, SolverError

RTOL = 1e-12
ATOL = 1e-14


def _top_fabric(top_fabric) -> np.ndarray:
    arr = np.asarray(top_fabric, dtype=float) if top_fabric is not None else None
    if arr is None or arr.shape != (3,) or not np.isfinite(arr).all():
        raise InputError(
            "top_fabric must be three finite numbers (A_rr, A_thth, A_33) at the top surface"
        )
    if abs(arr.sum()) > 1e-12 * max(1.0, float(np.abs(arr).max())):
        raise InputError(
            f"top_fabric must be traceless (A_rr + A_thth + A_33 = 0); got sum {arr.sum():.3g}"
        )
    return arr - arr.sum() / 3


def _stress_over_p(A_diag, params, nsd, geometry):
    """``sigma/p`` (diagonal) at fabric diagonals ``A_diag`` of shape (..., 3)."""
    A = np.zeros((*A_diag.shape[:-1], 3, 3))
    idx = np.arange(3)
    A[..., idx, idx] = A_diag
    Sh = np.diag(geometry.S_hat_diag)  # normalised: |S_hat| = 1 in the half norm
    sig = cm._stress_over_p(A, Sh, params, nsd)
    return sig[..., idx, idx]


def solve_general(params, r1: float, geometry, nsd: bool, top_fabric, r=None, phi=None):
    """``V_hat**2`` and, on the grid ``r``, the fabric diagonal and ``sigma_rr``."""
    from scipy.integrate import solve_ivp  # imported here: the command line starts faster

    A0 = _top_fabric(top_fabric)
    S = np.array(geometry.S_hat_diag)
    k = geometry.strain_per_log_r
    m = geometry.m
    conv = list(geometry.converging_axes)
    L = math.log(r1)

    def rhs(s, y):
        A = y[:3]
        dA = k * (params.c1 * S + params.c2 * A + params.c3 * (A @ S) * A)
        sig = _stress_over_p(A, params, nsd, geometry)
        Kbar = sig[conv].mean() / sig[0]
        rr = r1 * math.exp(-s)
        G = math.exp(m * y[3])
        return [*dA, Kbar - 1, G * rr, m * G * rr ** (-2 * m)]

    y0 = [*A0, 0.0, 0.0, 0.0]
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        try:
            sol = solve_ivp(
                rhs, (0.0, L), y0, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True
            )
        except FloatingPointError:
            sol = None
    if sol is None or not sol.success or not np.isfinite(sol.y).all():
        raise SolverError(
            "the radial flow from the given top fabric could not be integrated "
            "(the fabric or the stress ratio diverges inside the hopper)"
        )
    sig_ends = _stress_over_p(sol.y[:3, [0, -1]].T, params, nsd, geometry)
    if (sig_ends <= 0).any() or (_stress_over_p(sol.y[:3].T, params, nsd, geometry) <= 0).any():
        raise InputError(
            "the top fabric and parameter set give a non-positive normal stress in the "
            "hopper, where K leaves (0, inf); change top_fabric or the parameters"
        )
    N, D = sol.y[4, -1], sol.y[5, -1]
    V2 = N / D
    if r is None:
        return V2, None, None
    s = L - np.log(r)
    Y = sol.sol(s)
    A = Y[:3].T
    G = np.exp(m * Y[3])
    sigma = phi * (Y[4] - V2 * Y[5]) / G
    sigma[0] = 0.0  # the arch: zero by the choice of V_hat (to the integration error)
    sigma[-1] = 0.0
    return V2, A, sigma
