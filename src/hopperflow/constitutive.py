"""The general (3-D tensor) constitutive model of Sun & Sundaresan (2011), spec §1.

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
"""

from __future__ import annotations

import numpy as np

from . import _validate
from .errors import InputError
from .material import MaterialParameters

NORMS = ("half", "full")
I3 = np.eye(3)


def ddot(X, Y):
    """Double contraction ``X:Y`` over the last two axes."""
    return np.einsum("...ij,...ij->...", X, Y)


def tnorm(X, norm: str = "half"):
    """Tensor norm: ``sqrt(X:X/2)`` (``'half'``) or ``sqrt(X:X)`` (``'full'``)."""
    _validate.choice("norm", norm, NORMS)
    sq = ddot(X, X)
    return np.sqrt(sq / 2 if norm == "half" else sq)


def deviator(X):
    """``X - tr(X)/3 I``."""
    X = np.asarray(X, dtype=float)
    return X - np.trace(X, axis1=-2, axis2=-1)[..., None, None] / 3 * I3


def rate_parts(L):
    """Strain rate ``D``, spin ``W`` and deviatoric rate ``S`` of a velocity gradient."""
    L = np.asarray(L, dtype=float)
    Lt = np.swapaxes(L, -1, -2)
    D = (L + Lt) / 2
    return D, (L - Lt) / 2, deviator(D)


def S_hat(D):
    """``S / |D|`` with ``|D| = sqrt(D:D/2)``; refuses a vanishing strain rate."""
    D = np.asarray(D, dtype=float)
    mag = tnorm(D, "half")
    if (mag == 0).any():
        raise InputError(
            "the strain rate D is zero: S_hat = S/|D| is undefined; give a flowing state (|D| > 0)"
        )
    return deviator(D) / mag[..., None, None]


def friction(A, D, params: MaterialParameters):
    """Model friction coefficient ``eta = b1 + b2 A:S_hat`` [-]."""
    return params.b1 + params.b2 * ddot(A, S_hat(D))


def stress_over_p(A, D, params: MaterialParameters, nsd: bool = True):
    """Stress divided by the pressure, ``sigma / p`` (compressive positive)."""
    A = np.asarray(A, dtype=float)
    Sh = S_hat(D)
    AS = ddot(A, Sh)[..., None, None]
    eta = params.b1 + params.b2 * AS
    out = I3 - eta * Sh
    if nsd:
        out = out + params.a3 * (A @ Sh + Sh @ A - 2 / 3 * AS * I3)
        out = out + params.a4 * (A - AS / 2 * Sh)
    return out


def stress(p, A, D, params: MaterialParameters, nsd: bool = True):
    """Cauchy stress ``sigma`` (compressive positive), same units as ``p``.

    ``nsd=False`` drops the normal-stress-difference terms (``a3 = a4 = 0``).

    Examples
    --------
    >>> from hopperflow import material_parameters
    >>> p = material_parameters(0.3)
    >>> D = np.diag([2.0, -1.0, -1.0])            # conical radial flow
    >>> A = -0.05 * np.diag([1.0, -0.5, -0.5])
    >>> s = stress(1.0, A, D, p)
    >>> round(float(s[1, 1] / s[0, 0]), 4)       # K of the radial reduction
    1.7835
    """
    return np.asarray(p, dtype=float)[..., None, None] * stress_over_p(A, D, params, nsd)


def jamming_factor(Z, A, params: MaterialParameters, norm: str = "half"):
    """``(a1 + a2|A|)(Z - Zc)^alpha`` where positive, else 0 (the unjammed state)."""
    Z = np.asarray(Z, dtype=float)
    amp = params.a1 + params.a2 * tnorm(A, norm)
    excess = np.maximum(Z - params.Zc, 0.0)
    return np.where((amp > 0) & (excess > 0), amp * excess**params.alpha, 0.0)


def pressure(Z, A, params: MaterialParameters, stiffness=1.0, diameter=1.0, norm: str = "half"):
    """Pressure from the coordination number, ``p = (k/d)(a1 + a2|A|)(Z - Zc)^alpha``.

    Where ``Z <= Zc`` (too few contacts) or ``a1 + a2|A| <= 0`` (the fit's amplitude
    has run out) the material is unjammed and the pressure is **zero** -- an explicit
    state, not an error. ``stiffness`` ``k`` [N/m] and ``diameter`` ``d`` [m] default
    to 1, giving the dimensionless ``p d / k``.
    """
    k = _validate.positive("stiffness k", stiffness, " N/m")
    d = _validate.positive("particle diameter d", diameter, " m")
    return k / d * jamming_factor(Z, A, params, norm)


def coordination_target(phi, params: MaterialParameters):
    """``f(phi) = Zc + beta1 (phi - phi_c)^beta2`` for ``phi > phi_c``, ``Zc`` below."""
    excess = np.maximum(np.asarray(phi, dtype=float) - params.phi_c, 0.0)
    return params.Zc + params.beta1 * excess**params.beta2


def fabric_rate(A, L, params: MaterialParameters):
    """Material rate ``dA/dt = c1 S + c2|D|A + c3(A:S)A - A W + W A``."""
    A = np.asarray(A, dtype=float)
    D, W, S = rate_parts(L)
    magD = tnorm(D, "half")[..., None, None]
    jaumann = params.c1 * S + params.c2 * magD * A + params.c3 * ddot(A, S)[..., None, None] * A
    return jaumann - A @ W + W @ A


def coordination_rate(Z, A, L, phi, params: MaterialParameters, norm: str = "half"):
    """``dZ/dt = d1(A:S - chi|S|) + d2|D|(f(phi) - Z) + d3 tr D``."""
    D, _, S = rate_parts(L)
    return (
        params.d1 * (ddot(A, S) - params.chi * tnorm(S, norm))
        + params.d2 * tnorm(D, "half") * (coordination_target(phi, params) - Z)
        + params.d3 * np.trace(D, axis1=-2, axis2=-1)
    )


def volume_fraction_rate(phi, L):
    """``dphi/dt = -phi tr D`` (mass conservation)."""
    return -np.asarray(phi) * np.trace(np.asarray(L, dtype=float), axis1=-2, axis2=-1)


def principal_stress_ratio(sigma):
    """Largest over smallest principal stress (compressive positive), e.g. K in radial flow."""
    ev = np.linalg.eigvalsh(np.asarray(sigma, dtype=float))
    return ev[..., -1] / ev[..., 0]


def bulk_friction(sigma):
    """Invariant bulk friction ``tau / P``: ``tau = |sigma'|`` (half norm), ``P = tr sigma / 3``.

    In simple shear without NSD it equals ``eta``; in conical radial flow it is the
    radial ``mu_b`` over ``sqrt(3)``.
    """
    sigma = np.asarray(sigma, dtype=float)
    return tnorm(deviator(sigma), "half") / (np.trace(sigma, axis1=-2, axis2=-1) / 3)
