"""Dimensional discharge rate and the Beverloo correlation (spec §2).

The free-fall arch spans the outlet, so the arch radius is
``r0 = D_o / (2 sin alpha_h)``; the radial solution's ``V = V_hat sqrt(g r0**5)``
gives the mass flow rate ``W = 2 pi rho phi (1 - cos alpha_h) V``.
"""

from __future__ import annotations

import numpy as np

from . import _validate
from .errors import InputError

#: Standard gravity [m/s^2].
G_STANDARD = 9.80665

#: Beverloo's measured discharge coefficient [-] (Beverloo et al. 1961).
BEVERLOO_C = 0.58

#: Empty-annulus coefficient of the Beverloo correlation [-]; "of order 1",
#: 1.5 is the commonly quoted value for spheres.
BEVERLOO_K = 1.5

BEVERLOO_FORMS = ("small-angle", "exact")


def _half_angle(alpha_deg) -> np.ndarray:
    return np.radians(
        _validate.in_open_interval("alpha (hopper half-angle)", alpha_deg, 0, 90, " deg")
    )


def arch_radius(outlet_diameter, alpha_deg):
    """Radius of the free-fall arch, ``r0 = D_o / (2 sin alpha_h)`` [m].

    Examples
    --------
    >>> round(arch_radius(0.1, 30.0), 12)
    0.1
    """
    D = _validate.positive("outlet diameter", outlet_diameter, " m")
    return _validate.maybe_scalar(D / (2 * np.sin(_half_angle(alpha_deg))))


def discharge_rate(V_hat, density, phi, outlet_diameter, alpha_deg, g=G_STANDARD):
    """Mass discharge rate of a conical hopper from the radial solution.

    .. math::  W = 2\\pi\\rho\\phi(1-\\cos\\alpha_h)\\,\\hat V\\sqrt{g r_0^5},
               \\qquad r_0 = \\frac{D_o}{2\\sin\\alpha_h}

    Parameters
    ----------
    V_hat : float or array_like
        Dimensionless flow rate ``V / sqrt(g r0**5)`` [-].
    density : float
        Particle (solid) density ``rho`` [kg/m^3].
    phi : float
        Solids volume fraction [-], in (0, 1).
    outlet_diameter : float
        Outlet diameter ``D_o`` [m].
    alpha_deg : float
        Hopper half-angle [deg], in (0, 90).
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    W : float or ndarray
        Mass flow rate [kg/s].

    Examples
    --------
    >>> round(discharge_rate(1.0, 2500.0, 0.6, 0.1, 30.0), 4)
    12.5041
    """
    V = _validate.positive("V_hat", V_hat)
    rho = _validate.positive("density", density, " kg/m^3")
    phi = _validate.in_open_interval("phi (solids volume fraction)", phi, 0, 1)
    g = _validate.positive("g", g, " m/s^2")
    a = _half_angle(alpha_deg)
    r0 = arch_radius(outlet_diameter, alpha_deg)
    return _validate.maybe_scalar(
        2 * np.pi * rho * phi * (1 - np.cos(a)) * V * np.sqrt(g * np.asarray(r0) ** 5)
    )


def beverloo_coefficient(V_hat, alpha_deg, form: str = "small-angle"):
    """Beverloo coefficient ``C`` implied by a radial flow rate.

    ``form='small-angle'`` is the paper's relation
    ``C = pi V_hat / (4 sqrt(2 sin alpha_h))``; ``form='exact'`` keeps the cone
    geometry, ``C = 2 pi (1 - cos alpha_h) V_hat / (2 sin alpha_h)**(5/2)``.
    Both compare ``W`` with ``C rho phi sqrt(g) D_o**(5/2)``, i.e. Beverloo
    without the empty annulus.

    Examples
    --------
    >>> round(beverloo_coefficient(1.550, 30.0), 2)
    1.22
    """
    _validate.choice("Beverloo form", form, BEVERLOO_FORMS)
    V = _validate.positive("V_hat", V_hat)
    a = _half_angle(alpha_deg)
    if form == "small-angle":
        C = np.pi * V / (4 * np.sqrt(2 * np.sin(a)))
    else:
        C = 2 * np.pi * (1 - np.cos(a)) * V / (2 * np.sin(a)) ** 2.5
    return _validate.maybe_scalar(C)


def beverloo_rate(
    density, phi, outlet_diameter, C=BEVERLOO_C, particle_diameter=0.0, k=BEVERLOO_K, g=G_STANDARD
):
    """Beverloo's correlation, ``W = C rho phi sqrt(g) (D_o - k d)**(5/2)`` [kg/s].

    ``particle_diameter = 0`` (the default) drops the empty-annulus correction.
    """
    rho = _validate.positive("density", density, " kg/m^3")
    phi = _validate.in_open_interval("phi (solids volume fraction)", phi, 0, 1)
    D = _validate.positive("outlet diameter", outlet_diameter, " m")
    C = _validate.positive("Beverloo C", C)
    g = _validate.positive("g", g, " m/s^2")
    d = _validate.as_finite("particle diameter", particle_diameter)
    if np.any(d < 0):
        raise InputError(f"particle diameter must be >= 0 m; got {particle_diameter!r}")
    eff = D - _validate.as_finite("Beverloo k", k) * d
    if np.any(eff <= 0):
        raise InputError(
            "outlet diameter must exceed k * particle diameter for Beverloo's "
            f"correlation; got D_o - k d = {float(np.min(eff)):g} m"
        )
    return _validate.maybe_scalar(C * rho * phi * np.sqrt(g) * eff**2.5)
