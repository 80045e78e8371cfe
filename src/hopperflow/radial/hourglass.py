"""Hour-glass theory (HGT): the smooth-walled radial flow with a constant stress ratio K.

The momentum balance of the radial flow (``m = 2`` cone, ``m = 1`` wedge),

.. math::  \\frac{d\\hat\\sigma}{d\\hat r} = m\\phi\\hat V^2 \\hat r^{-2m-1}
           + m(K-1)\\frac{\\hat\\sigma}{\\hat r} - \\phi,
           \\qquad \\hat\\sigma(1) = \\hat\\sigma(\\hat r_1) = 0,

with constant ``K`` has the closed-form eigenvalue

.. math::  \\hat V^2 = \\frac{(K+1)\\,(\\hat r_1^{\\,1+m-mK} - 1)/(1+m-mK)}
                             {1 - \\hat r_1^{-m(K+1)}}

whose limit at ``K = (1+m)/m`` (3/2 for the cone, 2 for the wedge) is
``(K+1) ln r1 / (1 - r1**(-m(K+1)))``; both are evaluated through ``expm1`` so the
limit is continuous. Below that K the walls cannot carry the weight and ``V_hat``
grows without bound with ``r1``.

References
----------
Savage, S. B. (1965). The mass flow of granular materials derived from coupled
velocity-stress fields. Br. J. Appl. Phys. 16, 1885-1888. doi:10.1088/0508-3443/16/12/311

Davidson, J. F. & Nedderman, R. M. (1973). The hour-glass theory of hopper flow.
Trans. Inst. Chem. Eng. 51, 29-35.

Nedderman, R. M. (1992). Statics and Kinematics of Granular Materials, ch. 10.
Cambridge University Press. doi:10.1017/CBO9780511600043
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from .._names import Label, name, source
from ..errors import InputError
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ._common import check_r1, expm1_ratio


@_validate.public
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
    d = _validate.as_finite(Label("hgt_delta"), delta_deg)
    if ((d < 0) | (d >= 90)).any():
        raise InputError(
            f"{Label('hgt_delta')} must lie in [0, 90) deg; got {_validate._show(delta_deg)}"
        )
    s = np.sin(np.radians(d))
    return _validate.maybe_scalar((1 + s) / (1 - s))


def check_K(K) -> np.ndarray:
    arr = _validate.as_finite(name("hgt_K"), K)
    if (arr < 1).any():
        raise InputError(
            f"{name('hgt_K')} must be >= 1 (K < 1 would make the "
            f"hoop stress smaller than the radial one); got {_validate._show(K)}"
        )
    return arr


#: Largest exponent m (K - 1) ln r1 of the stress profile's factor r^(m(K-1)) (e^700 is
#: near the largest float).
MAX_STRESS_EXPONENT = 700.0


def check_stress_range(K: float, r1: float, geometry, key: str) -> None:
    """Refuse a K so large over ``r1`` that the stress profile's factor ``r^(m(K-1))``
    overflows, naming the input ``key`` it came from (``hgt_K``, ``hgt_delta``) and the
    range that works."""
    m, L = geometry.m, math.log(r1)
    if m * (K - 1) * L <= MAX_STRESS_EXPONENT:
        return
    K_max = 1 + MAX_STRESS_EXPONENT / (m * L)
    r1_max = math.exp(MAX_STRESS_EXPONENT / (m * (K - 1)))
    if key == "hgt_delta":
        delta_max = math.degrees(math.asin((K_max - 1) / (K_max + 1)))
        allowed = f"{source(key)} below {delta_max:.6g} deg"
    else:
        allowed = f"{source(key)} below {K_max:.4g}" if key == "hgt_K" else f"K below {K_max:.4g}"
    # r1 > 1 always: a bound on r1 that close to 1 is no way out (K ~ 1e300 gives 1.0)
    shorter = f", or {source('r1')} below {r1_max:.6g} at this K" if r1_max > 1 + 1e-6 else ""
    raise InputError(
        f"K = {K:.4g} over r1 = {r1:g} makes the stress profile overflow (r1^(m(K - 1)) beyond "
        f"e^{MAX_STRESS_EXPONENT:g}); allowed: {allowed} at this r1{shorter}"
    )


@_validate.public
@_validate.underflow_to_zero
def hgt_flow_rate(K, r1, geometry=None):
    """Dimensionless flow rate ``V_hat`` of the hour-glass theory.

    Parameters
    ----------
    K : float or array_like
        Constant stress ratio ``sigma_thth / sigma_rr`` [-], ``K >= 1``.
    r1 : float or array_like
        Top-surface radius over the arch radius, ``r1 / r0`` [-], ``> 1``.
    geometry : Cone or Wedge, optional
        Default the cone. Only the exponent ``m`` matters.

    Returns
    -------
    V_hat : float or ndarray
        ``V / sqrt(g r0**(2m+1))`` [-].

    Examples
    --------
    >>> round(hgt_flow_rate(1.5, 10.0), 6)   # sqrt(2.5 ln 10 / (1 - 10**-5))
    2.399275
    >>> from hopperflow import Wedge
    >>> round(hgt_flow_rate(2.0, 10.0, Wedge(30)), 6)   # sqrt(3 ln 10 / (1 - 10**-3))
    2.629576
    """
    m = (_DEFAULT_GEOMETRY if geometry is None else geometry).m
    K = check_K(K)
    r1 = check_r1(r1)
    L = np.log(r1)
    V2 = (K + 1) * expm1_ratio(1 + m - m * K, L) / -np.expm1(-m * (K + 1) * L)
    V = np.sqrt(V2)
    _validate.finite_result("V_hat", V)
    return _validate.maybe_scalar(V)


@_validate.public
@_validate.underflow_to_zero
def hgt_stress(r, K, r1, phi, V_hat=None, geometry=None):
    """Radial stress profile ``sigma_rr / (rho g r0)`` of the hour-glass theory.

    .. math::  \\hat\\sigma = \\phi\\, \\hat r^{m(K-1)}\\left[\\hat V^2
               \\frac{1 - \\hat r^{-m(K+1)}}{K+1} - \\frac{\\hat r^{1+m-mK}-1}{1+m-mK}\\right]

    ``V_hat`` defaults to :func:`hgt_flow_rate`, which makes the stress vanish
    at both ``r = 1`` and ``r = r1``.
    """
    m = (_DEFAULT_GEOMETRY if geometry is None else geometry).m
    K = check_K(K)
    r1 = check_r1(r1)
    phi = _validate.in_open_interval(Label("solids_fraction"), phi, 0, 1)
    r = _validate.positive("r", r)
    V = hgt_flow_rate(K, r1, geometry) if V_hat is None else _validate.positive("V_hat", V_hat)
    x, L = np.log(r), np.log(r1)
    V2 = V**2
    q = 1 + m - m * K
    # integrated up from the arch, and (using that the whole integral vanishes) down from
    # the top; each point takes the form whose terms are smaller, so the factor r^(m(K-1))
    # never multiplies a cancellation of large numbers
    up_a = V2 * -np.expm1(-m * (K + 1) * x) / (K + 1)
    up_b = expm1_ratio(q, x)
    down_a = V2 * (np.exp(-m * (K + 1) * x) - np.exp(-m * (K + 1) * L)) / (K + 1)
    down_b = np.exp(q * x) * expm1_ratio(q, L - x)
    from_top = np.abs(down_a) + np.abs(down_b) < np.abs(up_a) + np.abs(up_b)
    bracket = np.where(from_top, down_b - down_a, up_a - up_b)
    sig = phi * r ** (m * (K - 1)) * bracket
    _validate.finite_result("sigma_rr", sig)
    return sig


# ----------------------------------------------------------------- model functions
def model_K(params, r1, geometry, hgt_K=None, hgt_delta=None):
    """HGT's constant K and where it came from: given, from a friction angle ``delta``
    [deg], or by default the arithmetic mean over ``r_hat`` of the microstructural (NSD)
    K profile, as Sun & Sundaresan (2012) compare with."""
    if hgt_K is not None and hgt_delta is not None:
        raise InputError("give at most one of hgt_K and hgt_delta")
    if hgt_K is not None:
        return check_K(hgt_K), "given K"
    if hgt_delta is not None:
        return np.asarray(K_from_friction_angle(hgt_delta)), "friction angle delta"
    from .microstructure import mean_K_profile

    return mean_K_profile(params, r1, geometry), "arithmetic mean over r of the NSD K profile"


def flow_rate(params, r1, geometry, hgt_K=None, hgt_delta=None):
    K, _ = model_K(params, r1, geometry, hgt_K, hgt_delta)
    return hgt_flow_rate(K, r1, geometry)


def profiles(params, r1: float, geometry, phi: float, r, hgt_K=None, hgt_delta=None):
    K, origin = model_K(params, r1, geometry, hgt_K, hgt_delta)
    K = float(K)
    key = "hgt_K" if hgt_K is not None else "hgt_delta" if hgt_delta is not None else "K"
    check_stress_range(K, float(r1), geometry, key)
    V = float(hgt_flow_rate(K, r1, geometry))
    Ks = np.full_like(r, K)
    return {
        "V_hat": V,
        "A_rr": None,
        "eta": None,
        "K": Ks,
        # Haar-von Karman in the cone; the classical theory says nothing of sigma_zz
        "Kz": Ks.copy() if geometry.axisymmetric else None,
        "sigma_rr": hgt_stress(r, K, r1, phi, V, geometry),
        "hgt_K": K,
        "hgt_K_source": origin,
    }


def end_values(params, r1, geometry, hgt_K=None, hgt_delta=None):
    K, _ = model_K(params, r1, geometry, hgt_K, hgt_delta)
    V = np.asarray(hgt_flow_rate(K, r1, geometry))
    Kb = np.broadcast_to(K, V.shape)
    return {"V_hat": V, "K_top": Kb, "K_bottom": Kb}
