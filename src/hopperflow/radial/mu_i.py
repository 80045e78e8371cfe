"""mu(I) rheology in the smooth-walled radial hopper flow, cone or wedge.

With ``sigma = p I - mu(I) p S_hat`` and no fabric, every normal stress over ``p`` is
``1 - mu S_hat_ii``: ``K = (1 + mu/sqrt3)/(1 - 2 mu/sqrt3)`` in the cone and
``(1 + mu)/(1 - mu)`` in the wedge. Unlike the microstructural model, ``mu`` depends on
the inertial number, which the flow sets locally:

.. math::  I = \\frac{2|D| d}{\\sqrt{p/\\rho_p}}
             = \\frac{2 k \\hat V (d/r_0)\\,\\hat r^{-(m+1)}}{\\sqrt{\\hat p}},\\qquad
           \\hat p = \\frac{\\hat\\sigma_{rr}}{1 - \\mu\\hat S_{rr}}

(``k`` = sqrt3 in the cone, 1 in the wedge: ``|D| = k V / r^(m+1)``), so ``K`` depends on
``r_hat``, ``sigma_hat``, ``V_hat`` and ``d/r0`` and the eigenvalue problem is nonlinear:
:func:`hopperflow.radial.bvp.solve_bvp` solves it. At the arch and the free surface
(``sigma -> 0``) ``I -> inf`` and ``mu -> mu_2``; as ``d/r0 -> 0`` the layers where I is
not small vanish and the flow tends to HGT with ``K(mu_s)``.

References
----------
Jop, P., Forterre, Y. & Pouliquen, O. (2006). A constitutive law for dense granular
flows. Nature 441, 727-730. doi:10.1038/nature04801
"""

from __future__ import annotations

import numpy as np

from .. import _validate
from .._names import Label
from ..errors import InputError
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ..materials.mu_i import JOP_2006_GLASS_BEADS, MuIParameters
from . import bvp
from ._common import R1_DEFAULT
from .hourglass import hgt_flow_rate


def K_of_mu(mu, geometry):
    """Stress ratio ``K_bar`` of the radial flow at friction ``mu`` (no fabric)."""
    sd = geometry.S_hat_diag
    conv = geometry.converging_axes
    sr = 1 - mu * sd[0]
    st = sum(1 - mu * sd[i] for i in conv) / len(conv)
    return st / sr


def _mu_of_state(r, sigma, V, d_over_r0, params: MuIParameters, geometry):
    """mu at each node: the root of ``I^2 sigma = c^2 (1 - S_rr mu(I))`` (monotone in I)."""
    s_r = geometry.S_hat_diag[0]
    c = 2 * geometry.strain_per_log_r * V * d_over_r0 * np.asarray(r) ** (-(geometry.m + 1))
    sigma = np.asarray(sigma, dtype=float)
    pos = sigma > 0
    sig = np.where(pos, sigma, 1.0)
    lo = c * np.sqrt((1 - s_r * params.mu_2) / sig)
    hi = c * np.sqrt((1 - s_r * params.mu_s) / sig)
    # Newton on g(I) = I^2 sigma - c^2 (1 - S_rr mu(I)), increasing and convex on the
    # bracket [lo, hi]: from hi it descends monotonically onto the root
    dmu, I0 = params.mu_2 - params.mu_s, params.I0
    x = hi
    for _ in range(12):
        g = x * x * sig - c * c * (1 - s_r * params.mu(x))
        dg = 2 * x * sig + c * c * s_r * dmu * I0 / (x + I0) ** 2
        x = np.clip(x - g / np.where(dg > 0, dg, 1.0), lo, hi)
    mu = params.mu(x)
    return np.where(pos, mu, params.mu_2)  # no pressure: I = inf


def solve(
    d_over_r0,
    r1=R1_DEFAULT,
    geometry=None,
    phi: float = 0.6,
    params: MuIParameters = JOP_2006_GLASS_BEADS,
    tol: float = 1e-8,
    nodes: int = 60,
):
    """The radial flow of a mu(I) material; returns a :class:`~.bvp.BVPSolution` whose
    ``K`` profile follows the local inertial number.

    Parameters
    ----------
    d_over_r0 : float
        Particle diameter over the arch radius [-], > 0 (the size effect).
    r1 : float
        Top radius over the arch radius [-].
    geometry : Cone or Wedge, optional
    phi : float
        Solids volume fraction [-]: sigma, hence I, scales with it.
    params : MuIParameters
        Default: Jop et al.'s glass beads.

    Examples
    --------
    >>> sol = solve(1e-3)          # glass beads, 30-degree cone, r1 = 10
    >>> round(sol.V_hat, 4), round(hgt_limit(), 4)   # the size effect: below HGT(K(mu_s))
    (1.487, 1.4932)
    """
    geometry = _DEFAULT_GEOMETRY if geometry is None else geometry
    d = float(_validate.positive("d/r0 (particle diameter over arch radius)", d_over_r0))
    phi = float(_validate.in_open_interval(Label("solids_fraction"), phi, 0, 1))
    if d > 1:
        raise InputError(
            f"d/r0 (particle diameter over arch radius) must be <= 1: a continuum description "
            f"of the outlet needs it to span several grains; got {d:g}"
        )
    limit = 1 / geometry.S_hat_diag[0]
    if params.mu_2 >= limit:
        raise InputError(
            f"mu_2 = {params.mu_2:g} makes sigma_rr vanish (K infinite) in a {geometry.name}; "
            f"allowed: mu_2 < {limit:.4g}"
        )
    K_s = float(K_of_mu(params.mu_s, geometry))
    V0 = float(hgt_flow_rate(K_s, r1, geometry))

    def K(r, sigma, V):
        return K_of_mu(_mu_of_state(r, sigma, V, d, params, geometry), geometry)

    return bvp.solve_bvp(K, r1, geometry, phi, tol=tol, nodes=nodes, V_guess=V0)


def hgt_limit(r1=R1_DEFAULT, geometry=None, params: MuIParameters = JOP_2006_GLASS_BEADS):
    """The ``d/r0 -> 0`` limit: HGT with ``K(mu_s)``."""
    geometry = _DEFAULT_GEOMETRY if geometry is None else geometry
    return float(hgt_flow_rate(float(K_of_mu(params.mu_s, geometry)), r1, geometry))
