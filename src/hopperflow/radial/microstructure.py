"""The microstructural model (Sun & Sundaresan 2011) in smooth-walled radial hopper flow.

Cone (Sun & Sundaresan 2012) and wedge alike: with ``v_r = -V/r**m`` the strain-rate
direction ``S_hat`` is fixed and there is no spin, so from an isotropic top the
fabric stays ``A = (A_rr / S_rr) S_hat`` and the fabric law becomes a Riccati equation
in ``s = ln(r1/r)``,

.. math::  \\frac{dA_{rr}}{ds} = a A_{rr}^2 + b A_{rr} + c,\\qquad A_{rr}(0) = 0,

with ``a = 3 c3, b = sqrt3 c2, c = 2 c1`` (cone) or ``a = 2 c3, b = c2, c = c1``
(wedge), solved in closed form. The general stress then gives every normal stress
over ``p`` linear in ``A_rr`` (the ``a4`` term vanishes):

- cone: ``mu_b = sqrt3 (eta - a3 A_rr)``, ``K = (1 + mu_b/3)/(1 - 2 mu_b/3)``,
  ``eta = b1 + sqrt3 b2 A_rr``, and ``K_z = sigma_phph/sigma_rr = K``;
- wedge: ``eta = b1 + 2 b2 A_rr``, ``e = (2/3) a3 A_rr``,
  ``K = (1 + eta + e)/(1 - eta + e)`` and the out-of-plane ratio
  ``K_z = sigma_zz/sigma_rr = (1 - 2 e)/(1 - eta + e)``.

The momentum balance of :mod:`hopperflow.geometry` with ``sigma(1) = sigma(r1) = 0``
gives ``V_hat`` as an eigenvalue, ``V_hat^2 = int G dr / (m int G r^(-2m-1) dr)``,
``G = exp(-m int (K - 1) d ln r)``, evaluated by Gauss-Legendre panels on the fabric's
boundary layer plus an exact exponential tail (:mod:`._core`). From an anisotropic
top fabric (``top_fabric=``) the same equations are integrated numerically instead.

References
----------
Sun, J. & Sundaresan, S. (2011). A constitutive model with microstructure evolution
for flow of rate-independent granular materials. J. Fluid Mech. 682, 590-616.
doi:10.1017/jfm.2011.251

Sun, J. & Sundaresan, S. (2012). Radial hopper flow prediction using a constitutive
model with microstructure evolution. arXiv:1207.1751; Powder Technol. 242 (2013) 81-85.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from ..errors import InputError
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ..geometry import resolve as resolve_geometry
from ..materials.sun_sundaresan import SunSundaresanParameters, resolve_parameters
from . import _core, _general
from ._common import R1_DEFAULT, check_r1

SQRT3 = _core.SQRT3


def _geometry(geometry):
    return _DEFAULT_GEOMETRY if geometry is None else resolve_geometry(geometry)


@_validate.public
@_validate.underflow_to_zero
def fabric_profile(
    r, r1=R1_DEFAULT, params: SunSundaresanParameters | None = None, mu=None, geometry=None
):
    """Closed-form fabric ``A_rr(r_hat)`` of the radial flow from an isotropic top.

    Parameters
    ----------
    r : float or array_like
        Radius over the arch radius, ``1 <= r <= r1`` [-].
    r1 : float
        Top-surface radius over the arch radius [-], ``> 1``.
    params : SunSundaresanParameters, optional
        Model constants; only ``c1, c2, c3`` matter. Defaults to those at ``mu``.
    mu : float, optional
        Friction coefficient, used when ``params`` is not given (the fabric
        constants do not depend on it).
    geometry : Cone or Wedge, optional
        Default the 30-degree cone.

    Examples
    --------
    >>> round(fabric_profile(1.0), 5)   # close to the stable root at the outlet
    -0.05135
    """
    geometry = _geometry(geometry)
    r1 = check_r1(r1)
    params = resolve_parameters(0.3 if mu is None else mu, params)
    r = _validate.positive("r", r)
    if (r > r1 * (1 + 1e-12)).any() or (r < 1 - 1e-12).any():
        raise InputError(f"r must lie in [1, r1] = [1, {float(np.max(r1)):g}]")
    case = _core.make_case(params, r1, nsd=True, check_stress=False, geometry=geometry)
    return _validate.maybe_scalar(case.A(np.log(r1 / r)))


@_validate.public
def radial_stress(A_rr, params: SunSundaresanParameters, nsd: bool = True, geometry=None):
    """Normal stresses over the pressure in radial flow, from the fabric ``A_rr``.

    Returns
    -------
    dict
        ``sigma_rr, sigma_thth, sigma_33`` (over ``p``; 33 is ``phi`` in the cone and
        ``z`` in the wedge), ``eta``, ``K = sigma_thth/sigma_rr``,
        ``Kz = sigma_33/sigma_rr`` and the bulk friction ``mu_b`` (see
        :meth:`hopperflow.geometry.Cone.bulk_friction`).
    """
    geometry = _geometry(geometry)
    A = _validate.as_finite("A_rr (radial fabric)", A_rr)
    if not isinstance(params, SunSundaresanParameters):
        raise InputError(
            f"params must be a SunSundaresanParameters; got {type(params).__name__} "
            "(build one with sun_sundaresan_parameters(mu))"
        )
    s0, s1 = _core.stress_coefficients(params, nsd, geometry)
    sig = [s0[i] + s1[i] * A for i in range(3)]
    eta = params.b1 + 2 * params.b2 * A / geometry.S_hat_diag[0]
    conv = geometry.converging_axes
    s_conv = sum(sig[i] for i in conv) / len(conv)
    if np.any(sig[0] <= 0) or np.any(s_conv <= 0):
        raise InputError(
            "A_rr gives a non-positive normal stress (K outside (0, inf)); allowed: fabrics "
            "for which sigma_rr/p and sigma_thth/p stay > 0"
        )
    return {
        "sigma_rr": sig[0],
        "sigma_thth": sig[1],
        "sigma_33": sig[2],
        "eta": eta,
        "K": sig[1] / sig[0],
        "Kz": sig[2] / sig[0],
        "mu_b": geometry.bulk_friction_of_stresses(sig[0], s_conv),
    }


@_validate.public
def stress_ratio(A_rr, params: SunSundaresanParameters, nsd: bool = True, geometry=None):
    """Friction, bulk friction and stress ratio from the fabric of the radial flow.

    Cone:

    .. math::  \\eta = b_1 + \\sqrt3 b_2 A_{rr},\\quad
               \\mu_b = \\sqrt3(\\eta - a_3 A_{rr}),\\quad
               K = \\frac{1 + \\mu_b/3}{1 - 2\\mu_b/3}

    Wedge: ``eta = b1 + 2 b2 A_rr``, ``K = (1 + eta + e)/(1 - eta + e)`` with
    ``e = (2/3) a3 A_rr`` and ``mu_b = (K - 1)/(K + 1)``.

    Returns
    -------
    eta, mu_b, K : ndarray
        Friction coefficient of the model, bulk friction, ``sigma_thth/sigma_rr``.
    """
    out = radial_stress(A_rr, params, nsd, geometry)
    return out["eta"], out["mu_b"], out["K"]


# ----------------------------------------------------------------- model functions
def flow_rate(params, r1, geometry, nsd: bool, top_fabric=None):
    """``V_hat`` (vectorised over params and r1) of the model with or without NSD."""
    if top_fabric is not None:
        return _one_case_general(params, r1, geometry, nsd, top_fabric)[0]
    V2 = _core.by_blocks(
        lambda p, x: _core.flow_integrals(_core.make_case(p, x, nsd, geometry=geometry))[0],
        params,
        r1,
    )
    return math.sqrt(V2) if type(V2) is float and V2 >= 0 else np.sqrt(V2)


def mean_K_profile(params, r1, geometry, nsd: bool = True):
    """Arithmetic mean over ``r_hat`` in [1, r1] of the K profile (vectorised)."""
    return _core.by_blocks(
        lambda p, x: _core.flow_integrals(_core.make_case(p, x, nsd, geometry=geometry), True)[1],
        params,
        np.asarray(r1, dtype=float),
    )


def _one_case_general(params, r1, geometry, nsd, top_fabric, r=None, phi=None):
    if not (params.is_scalar and np.ndim(r1) == 0):
        raise InputError("top_fabric takes one case: mu and r1 must be scalars")
    return _general.solve_general(params, float(r1), geometry, nsd, top_fabric, r, phi)


def profiles(params, r1: float, geometry, phi: float, r: np.ndarray, nsd: bool, top_fabric=None):
    """``V_hat`` and the profiles on ``r`` for :class:`~hopperflow.radial.RadialSolution`."""
    if top_fabric is None:  # the closed form; the stress from its linear coefficients
        case = _core.make_case(params, r1, nsd, geometry=geometry)
        V2, A, sigma = _core.solve_one(case, r, phi)
        den = A * case.d1
        den += case.d0  # sigma_rr / p
        K = A * case.n1
        K += case.n0
        K /= den
        K += 1
        Kz = A * case.z1
        Kz += case.z0
        Kz /= den
        eta = A * (2 * params.b2 / geometry.S_hat_diag[0])
        eta += params.b1
        return {
            "V_hat": math.sqrt(V2),
            "A_rr": A,
            "eta": eta,
            "K": K,
            "Kz": Kz,
            "sigma_rr": sigma,
        }
    # from an anisotropic top: the general stress of the integrated fabric, a4 term included
    V2, A3, sigma = _one_case_general(params, r1, geometry, nsd, top_fabric, r, phi)
    sig = _general._stress_over_p(A3, params, nsd, geometry)
    return {
        "V_hat": math.sqrt(V2),
        "A_rr": A3[:, 0],
        "A_33": A3[:, 2],
        "eta": params.b1 + params.b2 * (A3 @ np.array(geometry.S_hat_diag)),
        "K": sig[:, 1] / sig[:, 0],
        "Kz": sig[:, 2] / sig[:, 0],
        "sigma_rr": sigma,
    }


def end_values(params, r1, geometry, nsd: bool, top_fabric=None):
    """``V_hat``, ``K`` and ``Kz`` at the top and the outlet, vectorised."""
    if top_fabric is not None:
        r1f = float(r1)
        p = profiles(params, r1f, geometry, 0.5, np.array([1.0, r1f]), nsd, top_fabric)
        return {
            "V_hat": p["V_hat"],
            "K_top": p["K"][-1],
            "K_bottom": p["K"][0],
            "Kz_top": p["Kz"][-1],
            "Kz_bottom": p["Kz"][0],
        }
    V = np.asarray(flow_rate(params, r1, geometry, nsd))
    case = _core.make_case(params, r1, nsd, geometry=geometry)
    A_top = np.zeros_like(np.asarray(case.L, dtype=float))
    A_bottom = case.A(case.L)
    top = radial_stress(A_top, params, nsd, geometry)
    bottom = radial_stress(A_bottom, params, nsd, geometry)
    return {
        "V_hat": V,
        "K_top": np.broadcast_to(top["K"], V.shape),
        "K_bottom": np.broadcast_to(bottom["K"], V.shape),
        "Kz_top": np.broadcast_to(top["Kz"], V.shape),
        "Kz_bottom": np.broadcast_to(bottom["Kz"], V.shape),
    }
