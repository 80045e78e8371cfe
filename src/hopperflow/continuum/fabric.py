"""The microstructural model of Sun & Sundaresan (2011) in UFL: stress, fabric law, upwind DG.

The finite-element pieces the fabric solver (:mod:`.fabric_solver`) and the prescribed-
flow check (:mod:`.radial_fabric`) share. Every function takes the ``ufl`` module and
UFL expressions; nothing here imports FEniCSx itself.

Stress (compressive positive, the same formula as :func:`hopperflow.constitutive.stress`):

.. math::  \\sigma = pI - p\\eta\\hat S + a_3 p(A\\hat S + \\hat S A - \\tfrac23(A:\\hat S)I)
           + a_4 p(A - \\tfrac12(A:\\hat S)\\hat S),\\quad \\eta = b_1 + b_2 A:\\hat S,
           \\quad \\hat S = S/|D|,

and the steady fabric law along the streamlines (the Jaumann rate with
``dA/dt = u . grad A``),

.. math::  (u\\cdot\\nabla)A + AW - WA = c_1 S + c_2 |D| A + c_3 (A:S) A,

with ``|X| = sqrt(X:X / 2)``. The fabric is a symmetric traceless 3x3 tensor; in the
meridional plane ``(x, z)`` of a cone (``x`` the distance from the axis) or the
cross-section of a wedge its unknowns are ``a = (A_xx, A_xz, A_zz)`` and the
out-of-plane component is ``A_33 = -A_xx - A_zz`` (hoop in a cone, along the slot in a
wedge). Without swirl the spin has only its ``xz`` part and the ``33`` row of the fabric
law carries no spin term; its equation is the trace of the other two, so the three
unknowns carry it exactly.

Discretisation: discontinuous Galerkin with the upwind flux (Reed & Hill 1973; Brezzi,
Marini & Suli 2004): on every facet the downwind element sees the jump from its upwind
neighbour, and on the inflow boundary the given fabric, weighted by the inflow speed
``(|u.n| - u.n)/2``, with ``|u.n|`` smoothed as ``sqrt((u.n)^2 + delta^2)`` so that the
Jacobian is continuous.

References
----------
Sun, J. & Sundaresan, S. (2011). A constitutive model with microstructure evolution
for flow of rate-independent granular materials. J. Fluid Mech. 682, 590-616.
doi:10.1017/jfm.2011.251

Reed, W. H. & Hill, T. R. (1973). Triangular mesh methods for the neutron transport
equation. Los Alamos report LA-UR-73-479.

Brezzi, F., Marini, L. D. & Suli, E. (2004). Discontinuous Galerkin methods for
first-order hyperbolic problems. Math. Models Methods Appl. Sci. 14, 1893-1903.
doi:10.1142/S0218202504003866
"""

from __future__ import annotations

from dataclasses import dataclass

#: Smoothing of the absolute normal velocity in the upwind weight (units of the solver's
#: velocity scale).
UPWIND_SMOOTHING = 1e-8
#: The fabric's unknowns in the plane: (A_xx, A_xz, A_zz).
COMPONENTS = ("A_xx", "A_xz", "A_zz")


@dataclass(frozen=True)
class ModelConstants:
    """The model constants as UFL-usable values (floats or ``fem.Constant``).

    ``nsd`` is folded into ``a3`` and ``a4`` (zero without NSD) by the builders, so that
    one compiled form serves both variants and every friction coefficient.
    """

    b1: object
    b2: object
    a3: object
    a4: object
    c1: object
    c2: object
    c3: object

    @classmethod
    def of(cls, params, nsd: bool, make=float) -> ModelConstants:
        """From a :class:`~hopperflow.materials.sun_sundaresan.SunSundaresanParameters`;
        ``make`` turns each float into the value the forms take (e.g. a Constant)."""
        a3 = float(params.a3) if nsd else 0.0
        a4 = float(params.a4) if nsd else 0.0
        vals = dict(
            b1=params.b1, b2=params.b2, a3=a3, a4=a4, c1=params.c1, c2=params.c2, c3=params.c3
        )
        return cls(**{k: make(float(v)) for k, v in vals.items()})


def fabric_tensor(ufl, a):
    """The 3x3 fabric from its unknowns ``a = (A_xx, A_xz, A_zz)`` (traceless)."""
    return ufl.as_tensor([[a[0], a[1], 0], [a[1], a[2], 0], [0, 0, -a[0] - a[2]]])


def in_plane(ufl, T):
    """The unknowns' components ``(T_xx, T_xz, T_zz)`` of a 3x3 tensor."""
    return ufl.as_vector([T[0, 0], T[0, 1], T[1, 1]])


def half_norm(ufl, X, eps=None):
    """``|X| = sqrt(X:X / 2)``; with ``eps``, ``sqrt(|X|^2 + eps^2)``."""
    sq = ufl.inner(X, X) / 2
    return ufl.sqrt(sq if eps is None else sq + eps**2)


def deviator(ufl, X):
    return X - ufl.tr(X) / 3 * ufl.Identity(3)


def stress_over_p(ufl, A, S_hat, k: ModelConstants):
    """``sigma / p`` of the model (compressive positive) from ``A`` and ``S_hat``."""
    I3 = ufl.Identity(3)
    AS = ufl.inner(A, S_hat)
    eta = k.b1 + k.b2 * AS
    out = I3 - eta * S_hat
    out += k.a3 * (ufl.dot(A, S_hat) + ufl.dot(S_hat, A) - 2.0 / 3.0 * AS * I3)
    out += k.a4 * (A - AS / 2 * S_hat)
    return out


def model_stress(ufl, p, A, D, k: ModelConstants, eps=None):
    """The model's Cauchy stress ``sigma`` (compressive positive) at pressure ``p``,
    fabric ``A`` and strain rate ``D`` (3x3); ``S_hat = S / |D|_eps``."""
    S_hat = deviator(ufl, D) / half_norm(ufl, D, eps)
    return p * stress_over_p(ufl, A, S_hat, k)


def friction(ufl, A, S_hat, k: ModelConstants):
    """``eta = b1 + b2 A:S_hat``."""
    return k.b1 + k.b2 * ufl.inner(A, S_hat)


def fabric_source(ufl, A, D, spin, k: ModelConstants, eps=None):
    """Right-hand side of the steady fabric law minus the spin terms:
    ``c1 S + c2 |D|_eps A + c3 (A:S) A - (A W - W A)`` (3x3)."""
    S = deviator(ufl, D)
    rate = k.c1 * S + k.c2 * half_norm(ufl, D, eps) * A + k.c3 * ufl.inner(A, S) * A
    return rate - (ufl.dot(A, spin) - ufl.dot(spin, A))


def spin_tensor(ufl, u):
    """The 3x3 spin ``W = (grad u - grad u^T)/2`` of an in-plane velocity (no swirl)."""
    g = ufl.grad(u)
    w = (g[0, 1] - g[1, 0]) / 2
    return ufl.as_tensor([[0, w, 0], [-w, 0, 0], [0, 0, 0]])


def transport_residual(ufl, a, psi, u, source, r, n, dx, dS, ds_in, a_in):
    """The upwind DG residual of ``(u.grad) a = source`` (vectors of the unknowns),
    weighted by ``r`` (the axisymmetric measure ``x``, or the number 1), fed with
    ``a_in`` through the inflow boundary ``ds_in``; ``n`` the facet normal."""

    def inflow(un):  # (|u.n| - u.n)/2 >= 0, smooth
        return (ufl.sqrt(un**2 + UPWIND_SMOOTHING**2) - un) / 2

    F = ufl.inner(ufl.dot(ufl.grad(a), u) - source, psi) * r * dx
    un = ufl.dot(u("+"), n("+"))
    jump = a("+") - a("-")
    flux = inflow(un) * ufl.inner(jump, psi("+")) - inflow(-un) * ufl.inner(jump, psi("-"))
    F += flux * (r if isinstance(r, (int, float)) else r("+")) * dS
    F += inflow(ufl.dot(u, n)) * ufl.inner(a - a_in, psi) * r * ds_in
    return F
