"""The general (3-D tensor) constitutive model of Sun & Sundaresan (2011).

Functions act on 3x3 tensors and on stacks of shape ``(..., 3, 3)``. Conventions:
compressive stress positive; the velocity gradient is ``L[i, j] = d v_i / d x_j``,
so ``D = (L + L^T)/2`` (tension positive) and ``W = (L - L^T)/2``; ``S`` is the
deviator of ``D`` and ``S_hat = S / |D|``.

Norms (**OPEN** in the source, a named choice here): ``norm="half"`` (default) is
``|X| = sqrt(X:X / 2)``, the norm the radial reduction implies for ``|D|``, and is
used for ``|D|``, ``|A|`` and ``|S|`` alike; ``norm="full"`` uses ``sqrt(X:X)`` for
``|A|`` and ``|S|`` (``|D|`` keeps the half norm that ``S_hat`` and the material
constants were fitted with).

.. math::

    \\sigma = pI - p\\eta\\hat S + a_3 p(A\\hat S + \\hat S A - \\tfrac23(A:\\hat S)I)
            + a_4 p(A - \\tfrac12(A:\\hat S)\\hat S),\\qquad \\eta = b_1 + b_2 A:\\hat S

    p d/k = (a_1 + a_2|A|)(Z - Z_c)^\\alpha,\\qquad
    \\mathring A = c_1 S + c_2|D|A + c_3(A:S)A,\\quad \\mathring A = \\dot A + AW - WA

    \\dot Z = d_1(A:S - \\chi|S|) + d_2|D|(f(\\phi) - Z) + d_3\\,\\mathrm{tr}D,\\qquad
    \\dot\\phi = -\\phi\\,\\mathrm{tr}D

References
----------
Sun, J. & Sundaresan, S. (2011). A constitutive model with microstructure evolution
for flow of rate-independent granular materials. J. Fluid Mech. 682, 590-616.
doi:10.1017/jfm.2011.251
"""

from __future__ import annotations

import numpy as np

from . import _validate
from .errors import InputError
from .materials.sun_sundaresan import SunSundaresanParameters

NORMS = ("half", "full")
I3 = np.eye(3)


def _tensor(name: str, X) -> np.ndarray:
    """``X`` as a float array of 3x3 tensors; refuses other shapes, NaN and inf."""
    if isinstance(X, (str, bytes)):
        raise InputError(f"{name} must be a 3x3 tensor (or a stack, shape (..., 3, 3))")
    try:
        arr = np.asarray(X, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a 3x3 tensor (or a stack, shape (..., 3, 3))") from None
    if arr.shape[-2:] != (3, 3):
        raise InputError(
            f"{name} must be a 3x3 tensor (or a stack, shape (..., 3, 3)); got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise InputError(f"{name} must be finite; got NaN or inf in it")
    return arr


def _finite(name: str, value):
    _validate.finite_result(name, value)
    return value


def ddot(X, Y):
    """Double contraction ``X:Y`` over the last two axes."""
    return _ddot(_tensor("X", X), _tensor("Y", Y))


def _ddot(X, Y):
    return np.einsum("...ij,...ij->...", X, Y)


def tnorm(X, norm: str = "half"):
    """Tensor norm: ``sqrt(X:X/2)`` (``'half'``) or ``sqrt(X:X)`` (``'full'``)."""
    _validate.choice("norm", norm, NORMS)
    return _tnorm(_tensor("X", X), norm)


def _tnorm(X, norm):
    sq = _ddot(X, X)
    return np.sqrt(sq / 2 if norm == "half" else sq)


def deviator(X):
    """``X - tr(X)/3 I``."""
    return _deviator(_tensor("X", X))


def _deviator(X):
    return X - np.trace(X, axis1=-2, axis2=-1)[..., None, None] / 3 * I3


def rate_parts(L):
    """Strain rate ``D``, spin ``W`` and deviatoric rate ``S`` of a velocity gradient."""
    return _rate_parts(_tensor("velocity gradient L", L))


def _rate_parts(L):
    Lt = np.swapaxes(L, -1, -2)
    D = (L + Lt) / 2
    return D, (L - Lt) / 2, _deviator(D)


def S_hat(D):
    """``S / |D|`` with ``|D| = sqrt(D:D/2)``; refuses a vanishing strain rate."""
    D = _tensor("strain rate D", D)
    mag = _tnorm(D, "half")
    if (mag == 0).any():
        raise InputError(
            "the strain rate D is zero: S_hat = S/|D| is undefined; give a flowing state (|D| > 0)"
        )
    return _deviator(D) / mag[..., None, None]


def friction(A, D, params: SunSundaresanParameters):
    """Model friction coefficient ``eta = b1 + b2 A:S_hat`` [-]."""
    return params.b1 + params.b2 * _ddot(_tensor("fabric A", A), S_hat(D))


def stress_over_p(A, D, params: SunSundaresanParameters, nsd: bool = True):
    """Stress divided by the pressure, ``sigma / p`` (compressive positive)."""
    return _stress_over_p(_tensor("fabric A", A), S_hat(D), params, nsd)


def _stress_over_p(A, Sh, params, nsd):
    """Unchecked core of :func:`stress_over_p`, from ``S_hat`` itself."""
    AS = _ddot(A, Sh)[..., None, None]
    eta = params.b1 + params.b2 * AS
    out = I3 - eta * Sh
    if nsd:
        out = out + params.a3 * (A @ Sh + Sh @ A - 2 / 3 * AS * I3)
        out = out + params.a4 * (A - AS / 2 * Sh)
    return out


def stress(p, A, D, params: SunSundaresanParameters, nsd: bool = True):
    """Cauchy stress ``sigma`` (compressive positive), same units as ``p``.

    ``nsd=False`` drops the normal-stress-difference terms (``a3 = a4 = 0``).

    Examples
    --------
    >>> from hopperflow import sun_sundaresan_parameters
    >>> p = sun_sundaresan_parameters(0.3)
    >>> D = np.diag([2.0, -1.0, -1.0])            # conical radial flow
    >>> A = -0.05 * np.diag([1.0, -0.5, -0.5])
    >>> s = stress(1.0, A, D, p)
    >>> round(float(s[1, 1] / s[0, 0]), 4)       # K of the radial reduction
    1.7835
    """
    p = _validate.as_finite("pressure p", p)
    return _finite("stress", p[..., None, None] * stress_over_p(A, D, params, nsd))


def jamming_factor(Z, A, params: SunSundaresanParameters, norm: str = "half"):
    """``(a1 + a2|A|)(Z - Zc)^alpha`` where positive, else 0 (the unjammed state)."""
    _validate.choice("norm", norm, NORMS)
    Z = _validate.as_finite("coordination number Z", Z)
    amp = params.a1 + params.a2 * _tnorm(_tensor("fabric A", A), norm)
    excess = np.maximum(Z - params.Zc, 0.0)
    return np.where((amp > 0) & (excess > 0), amp * excess**params.alpha, 0.0)


def pressure(
    Z, A, params: SunSundaresanParameters, stiffness=1.0, diameter=1.0, norm: str = "half"
):
    """Pressure from the coordination number, ``p = (k/d)(a1 + a2|A|)(Z - Zc)^alpha``.

    Where ``Z <= Zc`` (too few contacts) or ``a1 + a2|A| <= 0`` (the fit's amplitude
    has run out) the material is unjammed and the pressure is **zero** -- an explicit
    state, not an error. ``stiffness`` ``k`` [N/m] and ``diameter`` ``d`` [m] default
    to 1, giving the dimensionless ``p d / k``.
    """
    k = _validate.positive("stiffness k", stiffness, " N/m")
    d = _validate.positive("particle diameter d", diameter, " m")
    return _finite("pressure", k / d * jamming_factor(Z, A, params, norm))


def coordination_target(phi, params: SunSundaresanParameters):
    """``f(phi) = Zc + beta1 (phi - phi_c)^beta2`` for ``phi > phi_c``, ``Zc`` below."""
    return _coordination_target(_validate.as_finite("volume fraction phi", phi), params)


def _coordination_target(phi, params):
    excess = np.maximum(phi - params.phi_c, 0.0)
    return params.Zc + params.beta1 * excess**params.beta2


def fabric_rate(A, L, params: SunSundaresanParameters):
    """Material rate ``dA/dt = c1 S + c2|D|A + c3(A:S)A - A W + W A``."""
    A, L = _tensor("fabric A", A), _tensor("velocity gradient L", L)
    return _finite("dA/dt", _fabric_rate(A, L, params))


def _fabric_rate(A, L, params):
    D, W, S = _rate_parts(L)
    magD = _tnorm(D, "half")[..., None, None]
    jaumann = params.c1 * S + params.c2 * magD * A + params.c3 * _ddot(A, S)[..., None, None] * A
    return jaumann - A @ W + W @ A


def coordination_rate(Z, A, L, phi, params: SunSundaresanParameters, norm: str = "half"):
    """``dZ/dt = d1(A:S - chi|S|) + d2|D|(f(phi) - Z) + d3 tr D``."""
    _validate.choice("norm", norm, NORMS)
    A, L = _tensor("fabric A", A), _tensor("velocity gradient L", L)
    Z = _validate.as_finite("coordination number Z", Z)
    phi = _validate.as_finite("volume fraction phi", phi)
    return _finite("dZ/dt", _coordination_rate(Z, A, L, phi, params, norm))


def _coordination_rate(Z, A, L, phi, params, norm):
    D, _, S = _rate_parts(L)
    return (
        params.d1 * (_ddot(A, S) - params.chi * _tnorm(S, norm))
        + params.d2 * _tnorm(D, "half") * (_coordination_target(phi, params) - Z)
        + params.d3 * np.trace(D, axis1=-2, axis2=-1)
    )


def volume_fraction_rate(phi, L):
    """``dphi/dt = -phi tr D`` (mass conservation)."""
    phi = _validate.as_finite("volume fraction phi", phi)
    return _volume_fraction_rate(phi, _tensor("velocity gradient L", L))


def _volume_fraction_rate(phi, L):
    return -phi * np.trace(L, axis1=-2, axis2=-1)


def principal_stress_ratio(sigma):
    """Largest over smallest principal stress (compressive positive), e.g. K in radial flow."""
    ev = np.linalg.eigvalsh(_tensor("stress sigma", sigma))
    if (ev[..., 0] == 0).any():
        raise InputError("the stress has a zero principal stress: the ratio is undefined")
    return ev[..., -1] / ev[..., 0]


def bulk_friction(sigma):
    """Invariant bulk friction ``tau / P``: ``tau = |sigma'|`` (half norm), ``P = tr sigma / 3``.

    In simple shear without NSD it equals ``eta``; in conical radial flow it is the
    radial ``mu_b`` over ``sqrt(3)``.
    """
    sigma = _tensor("stress sigma", sigma)
    P = np.trace(sigma, axis1=-2, axis2=-1) / 3
    if (P == 0).any():
        raise InputError("the mean stress tr(sigma)/3 is zero: tau/P is undefined")
    return _tnorm(_deviator(sigma), "half") / P
