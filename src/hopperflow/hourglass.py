"""Classical hour-glass theory (HGT): radial flow with a constant stress ratio K.

The momentum balance of the radial conical-hopper flow (spec §2),

.. math::  \\frac{d\\hat\\sigma}{d\\hat r} = \\frac{2\\phi \\hat V^2}{\\hat r^5}
           + \\frac{2(K-1)\\hat\\sigma}{\\hat r} - \\phi,
           \\qquad \\hat\\sigma(1) = \\hat\\sigma(\\hat r_1) = 0,

with constant ``K`` has the closed-form eigenvalue

.. math::  \\hat V^2 = \\frac{(K+1)\\,(\\hat r_1^{3-2K} - 1)/(3-2K)}
                             {1 - \\hat r_1^{-2(K+1)}}

whose ``K = 3/2`` limit is ``(5/2) ln r1 / (1 - r1**-5)``; both are evaluated
through ``expm1`` so the limit is continuous.
"""

from __future__ import annotations

import math

import numpy as np

from . import _validate
from .errors import InputError


def expm1_ratio(a, x):
    """``expm1(a x) / a``, continuous through ``a = 0`` where it equals ``x``."""
    if isinstance(a, float) and isinstance(x, float):  # one case: skip the array machinery
        if a == 0:
            return x
        try:
            return math.expm1(a * x) / a
        except OverflowError:  # as numpy would: inf, which the callers refuse to return
            return math.inf
    a = np.asarray(a, dtype=float)
    x = np.asarray(x, dtype=float)
    safe = np.where(a == 0, 1.0, a)
    return np.where(a == 0, x, np.expm1(a * x) / safe)


def K_from_friction_angle(delta_deg):
    """Stress ratio at incipient Mohr-Coulomb yield, ``(1 + sin d) / (1 - sin d)``.

    Parameters
    ----------
    delta_deg : float or array_like
        Internal friction angle [deg], ``0 <= delta < 90``.

    Examples
    --------
    >>> round(K_from_friction_angle(30.0), 12)
    3.0
    """
    d = _validate.as_finite("hgt delta (internal friction angle)", delta_deg)
    if ((d < 0) | (d >= 90)).any():
        raise InputError(
            "hgt delta (internal friction angle) must lie in [0, 90) deg; "
            f"got {_validate._show(delta_deg)}"
        )
    s = np.sin(np.radians(d))
    return _validate.maybe_scalar((1 + s) / (1 - s))


def check_K(K) -> np.ndarray:
    arr = _validate.as_finite("hgt K (constant stress ratio)", K)
    if (arr < 1).any():
        raise InputError(
            "hgt K (constant stress ratio) must be >= 1 (K < 1 would make the "
            f"hoop stress smaller than the radial one); got {_validate._show(K)}"
        )
    return arr


@_validate.underflow_to_zero
def hgt_flow_rate(K, r1):
    """Dimensionless flow rate ``V_hat`` of the hour-glass theory.

    Parameters
    ----------
    K : float or array_like
        Constant stress ratio ``sigma_thth / sigma_rr`` [-], ``K >= 1``.
    r1 : float or array_like
        Top-surface radius over the arch radius, ``r1 / r0`` [-], ``> 1``.

    Returns
    -------
    V_hat : float or ndarray
        ``V / sqrt(g r0**5)`` [-].

    Examples
    --------
    >>> round(hgt_flow_rate(1.5, 10.0), 6)   # sqrt(2.5 ln 10 / (1 - 10**-5))
    2.399275
    """
    K = check_K(K)
    r1 = _check_r1(r1)
    L = np.log(r1)
    V2 = (K + 1) * expm1_ratio(3 - 2 * K, L) / -np.expm1(-2 * (K + 1) * L)
    V = np.sqrt(V2)
    _validate.finite_result("V_hat", V)
    return _validate.maybe_scalar(V)


@_validate.underflow_to_zero
def hgt_stress(r, K, r1, phi, V_hat=None):
    """Radial stress profile ``sigma_rr / (rho g r0)`` of the hour-glass theory.

    .. math::  \\hat\\sigma = \\phi\\, \\hat r^{2K-2}\\left[\\hat V^2
               \\frac{1 - \\hat r^{-2K-2}}{K+1} - \\frac{\\hat r^{3-2K}-1}{3-2K}\\right]

    ``V_hat`` defaults to :func:`hgt_flow_rate`, which makes the stress vanish
    at both ``r = 1`` and ``r = r1``.
    """
    K = check_K(K)
    r1 = _check_r1(r1)
    phi = _validate.in_open_interval("phi (solids volume fraction)", phi, 0, 1)
    r = _validate.positive("r", r)
    V = hgt_flow_rate(K, r1) if V_hat is None else _validate.positive("V_hat", V_hat)
    x, L = np.log(r), np.log(r1)
    V2 = V**2
    # integrated up from the arch, and (using that the whole integral vanishes) down from
    # the top; each point takes the form whose terms are smaller, so the factor r^(2K-2)
    # never multiplies a cancellation of large numbers
    up_a = V2 * -np.expm1(-(2 * K + 2) * x) / (K + 1)
    up_b = expm1_ratio(3 - 2 * K, x)
    down_a = V2 * (np.exp(-(2 * K + 2) * x) - np.exp(-(2 * K + 2) * L)) / (K + 1)
    down_b = np.exp((3 - 2 * K) * x) * expm1_ratio(3 - 2 * K, L - x)
    from_top = np.abs(down_a) + np.abs(down_b) < np.abs(up_a) + np.abs(up_b)
    bracket = np.where(from_top, down_b - down_a, up_a - up_b)
    sig = phi * r ** (2 * K - 2) * bracket
    _validate.finite_result("sigma_rr", sig)
    return sig


#: Largest top radius accepted; the solvers are checked up to here.
R1_MAX = 1e6


def _check_r1(r1):
    """``r1`` as a float (one valid float: the fast path) or an array; refuse r1 <= 1."""
    if type(r1) is float and 1 < r1 <= R1_MAX:
        return r1
    arr = _validate.as_finite("r1 (top radius / arch radius)", r1)
    if (arr <= 1).any() or (arr > R1_MAX).any():
        raise InputError(
            f"r1 (top radius / arch radius) must lie in (1, {R1_MAX:g}]; got {_validate._show(r1)}"
        )
    return arr
