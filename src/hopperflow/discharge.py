"""Dimensional discharge rate and the Beverloo correlation, for a cone or a wedge.

The free-fall arch spans the outlet, so the arch radius is ``r0 = D_o / (2 sin alpha)``
(cone; the slot width ``B`` for a wedge); the radial solution's
``V = V_hat sqrt(g r0**(2m+1))`` gives the mass flow rate ``W = rho phi F V`` with the
geometry's flux factor ``F`` (``2 pi (1 - cos alpha)`` for the cone, ``2 alpha`` per unit
length for the wedge). See :mod:`hopperflow.geometry`.

References
----------
Beverloo, W. A., Leniger, H. A. & van de Velde, J. (1961). The flow of granular solids
through orifices. Chem. Eng. Sci. 15, 260-269. doi:10.1016/0009-2509(61)85030-6

Sun, J. & Sundaresan, S. (2012). Radial hopper flow prediction using a constitutive
model with microstructure evolution. arXiv:1207.1751; Powder Technol. 242 (2013) 81-85.
"""

from __future__ import annotations

import math

import numpy as np

from . import _validate
from ._names import Label, name
from .errors import InputError
from .geometry import BEVERLOO_C, BEVERLOO_FORMS, resolve

#: Standard gravity [m/s^2].
G_STANDARD = 9.80665

#: Empty-annulus coefficient of the Beverloo correlation [-]; "of order 1",
#: 1.5 is the commonly quoted value for spheres.
BEVERLOO_K = 1.5

__all__ = [
    "BEVERLOO_C",
    "BEVERLOO_FORMS",
    "BEVERLOO_K",
    "G_STANDARD",
    "arch_radius",
    "beverloo_coefficient",
    "beverloo_rate",
    "discharge_rate",
]


def outlet_size(geometry, outlet_diameter=None, outlet_width=None):
    """The outlet size for ``geometry``: a cone takes a diameter, a wedge a width."""
    given = {"outlet_diameter": outlet_diameter, "outlet_width": outlet_width}
    wrong = [k for k, v in given.items() if v is not None and k != geometry.outlet_option]
    if wrong:
        raise InputError(
            f"{wrong[0].replace('_', ' ')} does not apply to a {geometry.name}; "
            f"a {geometry.name} takes its {geometry.outlet_name}"
        )
    size = given[geometry.outlet_option]
    if size is None:
        raise InputError(f"a {geometry.name} needs its {geometry.outlet_name} [m]")
    return _validate.positive(geometry.outlet_name, size, " m")


def _extent(geometry, per_length: bool) -> float:
    if not per_length:
        return geometry.extent
    if not geometry.per_length:
        raise InputError("per_length applies to a wedge, not a cone")
    return 1.0


@_validate.public
def arch_radius(outlet_diameter=None, alpha_deg=None, *, geometry=None, outlet_width=None):
    """Radius of the free-fall arch, ``r0 = size / (2 sin alpha)`` [m].

    Examples
    --------
    >>> round(arch_radius(0.1, 30.0), 12)
    0.1
    """
    geometry = resolve(geometry, alpha_deg)
    return geometry.arch_radius(outlet_size(geometry, outlet_diameter, outlet_width))


@_validate.public
def discharge_rate(
    V_hat,
    density,
    phi,
    outlet_diameter=None,
    alpha_deg=None,
    g=G_STANDARD,
    *,
    geometry=None,
    outlet_width=None,
    per_length: bool = False,
):
    """Mass discharge rate from the radial solution.

    .. math::  W = \\rho\\phi F\\,\\hat V\\sqrt{g r_0^{2m+1}},
               \\qquad r_0 = \\frac{D_o}{2\\sin\\alpha}

    Parameters
    ----------
    V_hat : float or array_like
        Dimensionless flow rate ``V / sqrt(g r0**(2m+1))`` [-].
    density : float
        Particle (solid) density ``rho`` [kg/m^3].
    phi : float
        Solids volume fraction [-], in (0, 1).
    outlet_diameter : float
        Outlet diameter ``D_o`` [m] of a cone.
    alpha_deg : float, optional
        Hopper half-angle [deg], in (0, 90); or give it in ``geometry``.
    g : float
        Gravitational acceleration [m/s^2].
    geometry : Cone or Wedge, optional
        Default ``Cone(alpha_deg)`` (30 deg without an angle).
    outlet_width : float
        Slot width ``B`` [m] of a wedge.
    per_length : bool
        For a wedge: the rate per unit slot length [kg/(s m)], without a length.

    Returns
    -------
    W : float or ndarray
        Mass flow rate [kg/s] (for a wedge: over its ``length``, or per metre).

    Examples
    --------
    >>> round(discharge_rate(1.0, 2500.0, 0.6, 0.1, 30.0), 4)
    12.5041
    >>> from hopperflow import Wedge
    >>> round(discharge_rate(1.0, 2500.0, 0.6, geometry=Wedge(30.0, length=1.0),
    ...                      outlet_width=0.1), 4)
    155.5537
    """
    geometry = resolve(geometry, alpha_deg)
    V = _validate.positive("V_hat", V_hat)
    rho = _validate.positive(name("particle_density"), density, " kg/m^3")
    phi = _validate.in_open_interval(name("solids_fraction"), phi, 0, 1)
    g = _validate.positive(name("g"), g, " m/s^2")
    size = outlet_size(geometry, outlet_diameter, outlet_width)
    geometry.arch_radius(size)  # checks the size
    extent = _extent(geometry, per_length)
    # W = rho phi F V sqrt(g r0^(2m+1)) = rho phi sqrt(g) size^(m+1/2) C_exact(V): no
    # intermediate r0^(2m+1) to overflow at small half-angles
    C = geometry.flux_ratio() * V / math.sqrt(2 * math.sin(geometry.alpha))
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):  # overflow: refused below
        W = rho * phi * np.sqrt(g) * np.asarray(size) ** (geometry.m + 0.5) * C * extent
    _validate.rate_or_refuse(
        "W", W,
        [(geometry.outlet_option, size, geometry.m + 0.5), ("particle_density", rho, 1),
         ("solids_fraction", phi, 1), ("g", g, 0.5), (None, C * extent, 1)],
    )  # fmt: skip
    return _validate.maybe_scalar(W)


@_validate.public
def beverloo_coefficient(V_hat, alpha_deg=None, form: str = "small-angle", *, geometry=None):
    """Beverloo coefficient ``C`` implied by a radial flow rate.

    Cone: ``form='small-angle'`` is the paper's relation
    ``C = pi V_hat / (4 sqrt(2 sin alpha_h))``; ``form='exact'`` keeps the cone
    geometry, ``C = 2 pi (1 - cos alpha_h) V_hat / (2 sin alpha_h)**(5/2)``.
    Both compare ``W`` with ``C rho phi sqrt(g) D_o**(5/2)``, i.e. Beverloo
    without the empty annulus. Wedge: ``C = 2 alpha V_hat / (2 sin alpha)**(3/2)``
    (exact) or ``V_hat / sqrt(2 sin alpha)``, against ``C rho phi sqrt(g) L B**(3/2)``.

    Examples
    --------
    >>> round(beverloo_coefficient(1.550, 30.0), 2)
    1.22
    """
    _validate.choice("Beverloo form", form, BEVERLOO_FORMS)
    return resolve(geometry, alpha_deg).beverloo_coefficient(V_hat, form)


@_validate.public
def beverloo_rate(
    density,
    phi,
    outlet_diameter=None,
    C=BEVERLOO_C,
    particle_diameter=0.0,
    k=BEVERLOO_K,
    g=G_STANDARD,
    *,
    geometry=None,
    outlet_width=None,
    per_length: bool = False,
):
    """Beverloo's correlation, ``W = C rho phi sqrt(g) (D_o - k d)**(5/2)`` [kg/s].

    For a wedge (slot of width ``B`` and length ``L``):
    ``W = C rho phi sqrt(g) L (B - k d)**(3/2)``. ``particle_diameter = 0`` (the
    default) drops the empty-annulus correction. The half-angle plays no part.
    """
    from .correlations import beverloo_core

    geometry = resolve(geometry)
    rho = _validate.positive(name("particle_density"), density, " kg/m^3")
    phi = _validate.in_open_interval(name("solids_fraction"), phi, 0, 1)
    D = outlet_size(geometry, outlet_diameter, outlet_width)
    W = beverloo_core(
        rho * phi, D, particle_diameter, C, k, g, geometry.m + 0.5, Label(geometry.outlet_option)
    )
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        W = W * _extent(geometry, per_length)
    _validate.rate_or_refuse(
        "W", W, [(geometry.outlet_option, D, geometry.m + 0.5), ("particle_density", rho, 1),
                 ("solids_fraction", phi, 1), ("beverloo_c", C, 1),
                 (None, _extent(geometry, per_length), 1), ("g", g, 0.5)],
    )  # fmt: skip
    return _validate.maybe_scalar(W)
