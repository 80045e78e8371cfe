"""Wall friction for the microstructural model: the fixed-point fabric under shear, the
quasi-static radial stress field across the hopper, and the flow rate it implies.

**Kinematics.** With ``v_r = -F(theta)/r^m`` and ``v_theta = 0`` (continuity holds for
any F), ``u = F/r^(m+1)`` and the shear ``t = F'/F``, the velocity gradient over u is
``[[2, -t, 0], [0, -1, 0], [0, 0, -1]]`` (cone) or ``[[1, -t, 0], [0, -1, 0], [0, 0, 0]]``
(wedge) in ``(r, theta, phi|z)``. Along a radial streamline t is constant, so the fabric
law of Sun & Sundaresan (2011), spin terms included, relaxes to a fixed point
``A*(t)`` (a stable node; ``A*(0)`` is the smooth-wall fabric). The law is homogeneous of
degree one in the velocity gradient, so ``A*`` depends only on its direction:
:func:`fixed_point_table` solves ``dA/dt = 0`` by Newton with continuation over
``tau = arctan t`` in [-90, 90] deg, the ends being simple shear. The stress is then
``sigma = p Sigma(t)`` from the general tensor formula (the a4 term no longer vanishes,
and stress and strain rate are not coaxial), with ``rho = Sigma_rth/Sigma_thth``,
``kappa = Sigma_rr/Sigma_thth`` and ``kappa3 = Sigma_33/Sigma_thth``. rho is odd and
monotone in t; its simple-shear limit caps the wall friction the model can carry,
``tan(phi_w) <= |rho(-inf)|`` (:func:`wall_friction_cap`).

**The quasi-static field** ``sigma = rho_b g r Y(theta)``: equilibrium gives, for the
wedge, ``Y_rth' = g_r - (2 Y_rr - Y_thth)``, ``Y_thth' = g_th - 3 Y_rth``, and for the cone
``Y_rth' = g_r - (3 Y_rr - Y_thth - Y_phph) - Y_rth cot(theta)``,
``Y_thth' = g_th - 4 Y_rth - (Y_thth - Y_phph) cot(theta)``, with ``g = (-cos, sin)`` for
vertical gravity or ``(-1, 0)`` along -r; the closure ``rho = Y_rth/Y_thth`` fixes t,
``Y_rr = kappa Y_thth``, ``Y_33 = kappa3 Y_thth``, and ``(ln F)' = t``. Symmetry at the axis,
``Y_rth/Y_thth = -tan(phi_w)`` at the wall (the wall's traction on the material points up
the wall); ``Y_thth(0)`` by shooting.

**Flow rate.** No exact radial flow with inertia exists once the walls are rough;
two approximations are offered and both reported:

(a) *perturbation* (after Brennen & Pearce 1978, Nguyen, Brennen & Sabersky 1979):
``sigma = rho_b g r Y0 + rho_b V^2 r^(-2m) Y1 + B r^lam Yh``: Y1 solves the equilibrium
linearised about Y0 with the inertial source ``m f^2`` (``f = F/<F>``), the homogeneous
mode Yh its eigenvalue lam (smooth walls: ``m (K - 1)``); ``<sigma_rr> = 0`` at the
outlet and the top give
``V_hat^2 = a0 (r1^lam - r1) / (a1 (r1^(-2m) - r1^lam))``, ``a0 = <Y0_rr>``, ``a1 = <Y1_rr>``;

(b) *slice balance*, the paper's cross-section-averaged equation with the wall shear:
``d<sigma_rr>/dr = J tan(phi_w) sigma_thth(alpha)/r + m (K_bar - 1) <sigma_rr>/r
+ rho_b (m beta V^2 / r^(2m+1) - g <cos theta>)``, ``J = 1/alpha`` (wedge) or
``sin(alpha)/(1 - cos(alpha))`` (cone), ``beta = <f^2>``, closures from the field:
``sigma_thth(alpha) = omega K_bar <sigma_rr>`` and ``K_bar(r) = (K_bar0/K_ss) K_smooth(r)``
so that the paper's evolving fabric is kept.

References
----------
Sun, J. & Sundaresan, S. (2011). A constitutive model with microstructure evolution
for flow of rate-independent granular materials. J. Fluid Mech. 682, 590-616.
doi:10.1017/jfm.2011.251

Brennen, C. & Pearce, J. C. (1978). Granular material flow in two-dimensional hoppers.
J. Appl. Mech. 45, 43-50. doi:10.1115/1.3424271

Nguyen, T. V., Brennen, C. & Sabersky, R. H. (1979). Gravity flow of granular materials
in conical hoppers. J. Appl. Mech. 46, 529-535. doi:10.1115/1.3424601
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from .. import _validate
from .. import constitutive as cm
from .._names import name, source
from ..errors import InputError, SolverError
from ..geometry import resolve as resolve_geometry
from ..materials.sun_sundaresan import resolve_parameters

GRAVITY = ("vertical", "radial")
#: Points of the fixed-point table in tau = arctan(t), and the stride of the coarse
#: continuation that starts Newton on all of them at once.
TABLE_POINTS = 721
_COARSE_STRIDE = 8


def _L_hat(tau, geometry):
    """The velocity gradient's direction at shear ``t = tan(tau)``, shape (..., 3, 3)."""
    tau = np.asarray(tau, dtype=float)
    c, s = np.cos(tau), np.sin(tau)
    L = np.zeros((*tau.shape, 3, 3))
    L[..., 0, 0] = geometry.m * c
    L[..., 0, 1] = -s
    L[..., 1, 1] = -c
    L[..., 2, 2] = -c if geometry.m == 2 else 0.0
    return L


def _A_of(x):
    """Symmetric traceless fabric from (A_rr, A_thth, A_rth)."""
    x = np.asarray(x, dtype=float)
    A = np.zeros((*x.shape[:-1], 3, 3))
    A[..., 0, 0], A[..., 1, 1], A[..., 0, 1], A[..., 1, 0] = (
        x[..., 0],
        x[..., 1],
        x[..., 2],
        x[..., 2],
    )
    A[..., 2, 2] = -x[..., 0] - x[..., 1]
    return A


def _residual(x, L, params):
    dA = cm._fabric_rate(_A_of(x), L, params)
    return np.stack([dA[..., 0, 0], dA[..., 1, 1], dA[..., 0, 1]], axis=-1)


def _jacobian(x, L, params, h=1e-7):
    J = np.empty((*x.shape[:-1], 3, 3))
    f0 = _residual(x, L, params)
    for k in range(3):
        xk = np.array(x, dtype=float)
        xk[..., k] += h
        J[..., :, k] = (_residual(xk, L, params) - f0) / h
    return f0, J


@dataclass(frozen=True, repr=False)
class FixedPointTable:
    """The fixed-point fabric and its stress direction over the shear, for one material.

    Arrays over ``tau = arctan(t)`` from -90 to 90 deg: ``A`` (n, 3, 3), ``rho``,
    ``kappa``, ``kappa3``, and ``growth``, the largest real part of the fabric law's
    Jacobian eigenvalues at the fixed point (negative: a stable node)."""

    mu: float
    nsd: bool
    geometry: object
    tau: np.ndarray
    A: np.ndarray
    rho: np.ndarray
    kappa: np.ndarray
    kappa3: np.ndarray
    growth: np.ndarray

    def __repr__(self) -> str:
        return (
            f"FixedPointTable({self.geometry.name}, mu={self.mu:g}, nsd={self.nsd}, "
            f"cap={self.cap:.6g})"
        )

    @property
    def cap(self) -> float:
        """``|rho(-inf)|``: the largest wall friction coefficient the model carries."""
        return float(abs(self.rho[0]))

    @functools.cached_property
    def _splines(self):
        return (
            CubicSpline(self.tau, self.rho),
            CubicSpline(self.tau, self.kappa),
            CubicSpline(self.tau, self.kappa3),
        )

    def tau_of_rho(self, rho):
        """Invert the monotone rho(tau) (Newton on the spline, vectorised)."""
        rho = np.asarray(rho, dtype=float)
        sp, _, _ = self._splines
        d = sp.derivative()
        tau = np.interp(rho, self.rho, self.tau)
        for _ in range(6):
            tau = np.clip(tau - (sp(tau) - rho) / d(tau), self.tau[0], self.tau[-1])
        return tau

    def closure3(self, rho):
        """``(t, kappa, kappa3)`` only: the field's right-hand side needs no derivatives."""
        lo, h, vals, ders = self._hermite
        x = (rho - lo) / h
        i = np.clip(x.astype(int), 0, vals.shape[1] - 2)
        u = x - i
        u2 = u * u
        u3 = u2 * u
        a, b = 2 * u3 - 3 * u2, u3 - u2
        # Hermite basis: h00 = 1 + a, h01 = -a, h10 = b - u2 + u, h11 = b
        v0, v1, d0, d1 = vals[:, i], vals[:, i + 1], ders[:, i], ders[:, i + 1]
        return v0 + a * (v0 - v1) + h * ((b - u2 + u) * d0 + b * d1)

    def closure(self, rho):
        """``(t, kappa, kappa3, dkappa/drho, dkappa3/drho)`` at stress ratios ``rho``
        (|rho| below 0.999 of the cap): cubic Hermite on a fine uniform grid in rho, built
        once from the splines in tau (error ~1e-13), so that each call is a few numpy
        operations."""
        lo, h, vals, ders = self._hermite
        x = (np.asarray(rho, dtype=float) - lo) / h
        i = np.clip(x.astype(int), 0, vals.shape[1] - 2)
        u = x - i
        u2, u3 = u * u, u * u * u
        h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
        v0, v1, d0, d1 = vals[:, i], vals[:, i + 1], ders[:, i], ders[:, i + 1]
        out = h00 * v0 + h * h10 * d0 + h01 * v1 + h * h11 * d1
        t, k, k3 = out
        # the derivatives of kappa and kappa3: of the interpolant itself
        g00, g10, g01, g11 = 6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u
        dk = (g00 * v0[1:] + h * g10 * d0[1:] + g01 * v1[1:] + h * g11 * d1[1:]) / h
        return t, k, k3, dk[0], dk[1]

    @functools.cached_property
    def _hermite_lists(self):
        """:attr:`_hermite` as Python lists: indexing a list is several times faster than
        indexing an array element, and the right-hand side of a small stack does little
        else."""
        lo, h, vals, ders = self._hermite
        return lo, h, vals.tolist(), ders.tolist()

    @functools.cached_property
    def _hermite(self):
        sp, sk, s3 = self._splines
        lim = 0.999 * self.cap
        rho = np.linspace(-lim, lim, 4001)
        tau = self.tau_of_rho(rho)
        drho = sp.derivative()(tau)
        vals = np.array([np.tan(tau), sk(tau), s3(tau)])
        ders = np.array(
            [
                1 / np.cos(tau) ** 2 / drho,
                sk.derivative()(tau) / drho,
                s3.derivative()(tau) / drho,
            ]
        )
        return rho[0], rho[1] - rho[0], vals, ders


@functools.lru_cache(maxsize=32)
def _fixed_points(mu: float, geometry_name: str, overrides: tuple):
    """The fixed-point fabric over the shear, ``(params, tau, L, X, growth)``: the fabric
    law does not involve the stress, so one solve serves both models (with and without
    normal-stress differences)."""
    geometry = resolve_geometry(geometry_name)
    params = resolve_parameters(mu, dict(overrides) or None)
    tau = np.linspace(-math.pi / 2, math.pi / 2, TABLE_POINTS)
    L = _L_hat(tau, geometry)
    # t = 0: the smooth-wall fixed point A = (chi/2) S_hat (S_hat of the radial flow)
    chi = float(params.chi)
    sd = geometry.S_hat_diag
    x0 = np.array([chi / 2 * sd[0], chi / 2 * sd[1], 0.0])
    # continuation on a coarse grid (each Newton started from its neighbour), then Newton
    # on the whole fine grid at once, started from the coarse solution interpolated
    coarse = tau[::_COARSE_STRIDE]
    Lc = L[::_COARSE_STRIDE]
    Xc = np.empty((coarse.size, 3))
    mid = coarse.size // 2
    for order in (range(mid, coarse.size), range(mid, -1, -1)):
        x = x0.copy()
        for i in order:
            for _ in range(50):
                f, J = _jacobian(x, Lc[i], params)
                step = np.linalg.solve(J, -f)
                x = x + step
                if np.max(np.abs(step)) < 1e-14:
                    break
            else:
                raise SolverError(f"no fixed-point fabric found at t = tan({coarse[i]:.4f})")
            Xc[i] = x
    X = np.stack([np.interp(tau, coarse, Xc[:, k]) for k in range(3)], axis=-1)
    for _ in range(30):
        f, J = _jacobian(X, L, params)
        step = np.linalg.solve(J, -f[..., None])[..., 0]
        X = X + step
        if np.max(np.abs(step)) < 1e-14:
            break
    else:
        raise SolverError("the fixed-point fabric did not converge on the fine grid")
    growth = np.max(np.linalg.eigvals(_jacobian(X, L, params)[1]).real, axis=-1)
    return params, tau, L, X, growth


@functools.lru_cache(maxsize=32)
def _table(mu: float, nsd: bool, geometry_name: str, overrides: tuple) -> FixedPointTable:
    geometry = resolve_geometry(geometry_name)
    params, tau, L, X, growth = _fixed_points(mu, geometry_name, overrides)
    A = _A_of(X)
    D = (L + np.swapaxes(L, -1, -2)) / 2
    S = D - np.trace(D, axis1=-2, axis2=-1)[..., None, None] / 3 * np.eye(3)
    Sh = S / cm._tnorm(D, "half")[..., None, None]
    Sig = cm._stress_over_p(A, Sh, params, nsd)
    rho = Sig[:, 0, 1] / Sig[:, 1, 1]
    if not (np.all(np.diff(rho) > 0) or np.all(np.diff(rho) < 0)):
        raise SolverError("rho(t) of the fixed-point fabric is not monotone for these constants")
    return FixedPointTable(
        float(params.mu),
        nsd,
        geometry,
        tau,
        A,
        rho,
        Sig[:, 0, 0] / Sig[:, 1, 1],
        Sig[:, 2, 2] / Sig[:, 1, 1],
        growth,
    )


def fixed_point_table(mu, model: str = "nsd", geometry="cone", params=None) -> FixedPointTable:
    """The fixed-point fabric ``A*(t)`` and ``rho, kappa, kappa3`` over the shear (cached)."""
    _validate.choice("model", model, ("nsd", "no-nsd"))
    mu = float(_validate.as_finite(name("particle_friction"), mu))
    if mu < 0:
        raise InputError(f"{name('particle_friction')} must be >= 0; got {mu:g}")
    overrides = tuple(sorted(dict(params or {}).items()))
    return _table(mu, model == "nsd", resolve_geometry(geometry).name, overrides)


def wall_friction_cap(mu, model: str = "nsd", geometry="cone", params=None) -> float:
    """``|rho(-inf)|``: the largest ``tan(phi_w)`` the model's fabric under simple shear at
    the wall can carry; rougher walls would need a shear layer (no slip)."""
    return fixed_point_table(mu, model, geometry, params).cap


# ------------------------------------------------------------------ the field
_THETA0 = 1e-6


class _Field:
    """The quasi-static field's equations for one table, gravity and wall."""

    def __init__(self, table: FixedPointTable, gravity: str, velocity: bool = True):
        self.T = table
        self.n = 1 if table.geometry.m == 2 else 0
        self.vertical = gravity == "vertical"
        self.limit = 0.999 * table.cap
        # the shots of the root search leave ln F out: near the cap t = F'/F is large and
        # ln F would set the steps while the wall condition does not depend on it
        self.velocity = velocity

    def g(self, theta):
        return (-math.cos(theta), math.sin(theta)) if self.vertical else (-1.0, 0.0)

    def rhs(self, theta, y):
        if y.shape[1] <= 4:
            return self._rhs_floats(theta, y)
        Yrt, Ytt = y[0], y[1]
        with np.errstate(all="ignore"):
            rho = Yrt / Ytt
        ok = np.isfinite(rho) & (np.abs(rho) < self.limit) & (Ytt > 0)
        rho = np.where(ok, rho, 0.0)
        t, k, k3 = self.T.closure3(rho)
        gr, gt = self.g(theta)
        Yrr, Y33 = k * Ytt, k3 * Ytt
        if self.n:
            cot = math.cos(theta) / math.sin(theta)
            dYrt = gr - (3 * Yrr - Ytt - Y33) - Yrt * cot
            dYtt = gt - 4 * Yrt - (Ytt - Y33) * cot
        else:
            dYrt = gr - (2 * Yrr - Ytt)
            dYtt = gt - 3 * Yrt
        z = np.zeros_like(Ytt)
        out = [np.where(ok, dYrt, z), np.where(ok, dYtt, z)]
        if self.velocity:
            out.append(np.where(ok, t, z))
        return np.array(out)

    def _rhs_floats(self, theta, y):
        """:meth:`rhs` member by member in floats (cheaper than numpy for a small stack)."""
        flat = self.rhs_list(y.shape[1])(theta, y.ravel().tolist())
        return np.array(flat).reshape(y.shape)

    def rhs_list(self, members: int):
        """:meth:`rhs` on a flat list of ``members`` stacked states (the layout of
        ``y.ravel()``), in plain floats: for the small stacks of the root search."""
        lo, h, (v_t, v_k, v_3), (d_t, d_k, d_3) = self.T._hermite_lists
        n_last = len(v_t) - 2
        limit, cone, vertical, velocity = self.limit, bool(self.n), self.vertical, self.velocity
        m = members

        def rhs(theta, y):
            if vertical:
                gr, gt = -math.cos(theta), math.sin(theta)
            else:
                gr, gt = -1.0, 0.0
            cot = math.cos(theta) / math.sin(theta) if cone else 0.0
            out = [0.0] * len(y)
            for j in range(m):
                Yrt, Ytt = y[j], y[m + j]
                if not Ytt > 0:
                    continue
                rho = Yrt / Ytt
                if not abs(rho) < limit:
                    continue
                x = (rho - lo) / h
                i = min(max(int(x), 0), n_last)
                u = x - i
                u2 = u * u
                u3 = u2 * u
                a, b = 2 * u3 - 3 * u2, u3 - u2
                c = b - u2 + u
                k = v_k[i] + a * (v_k[i] - v_k[i + 1]) + h * (c * d_k[i] + b * d_k[i + 1])
                k3 = v_3[i] + a * (v_3[i] - v_3[i + 1]) + h * (c * d_3[i] + b * d_3[i + 1])
                Yrr, Y33 = k * Ytt, k3 * Ytt
                if cone:
                    out[j] = gr - (3 * Yrr - Ytt - Y33) - Yrt * cot
                    out[m + j] = gt - 4 * Yrt - (Ytt - Y33) * cot
                else:
                    out[j] = gr - (2 * Yrr - Ytt)
                    out[m + j] = gt - 3 * Yrt
                if velocity:
                    out[2 * m + j] = (
                        v_t[i] + a * (v_t[i] - v_t[i + 1]) + h * (c * d_t[i] + b * d_t[i + 1])
                    )
            return out

        return rhs

    def start(self, y0):
        y0 = np.asarray(y0, dtype=float)
        extra = [np.zeros_like(y0)] if self.velocity else []
        if not self.n:
            return 0.0, np.array([np.zeros_like(y0), y0, *extra])
        T = self.T
        mid = T.tau.size // 2
        gr = self.g(0.0)[0]
        c = (gr - (3 * T.kappa[mid] - 1 - T.kappa3[mid]) * y0) / 2
        return _THETA0, np.array([c * _THETA0, y0, *extra])

    def F(self, alpha, y0, rho_w, rtol=None):
        from . import _dop853, _shooting

        y0 = np.atleast_1d(np.asarray(y0, dtype=float))
        if y0.size <= 4:  # a small stack: the float integrator (scipy's DOP853 step rule)
            rtol = _shooting.RTOL if rtol is None else rtol
            theta0, start = self.start(y0)
            try:
                flat = _dop853.integrate(
                    self.rhs_list(y0.size), theta0, start.ravel().tolist(), alpha,
                    rtol, _shooting.ATOL * rtol / _shooting.RTOL,
                )  # fmt: skip
            except _dop853.IntegrationError as exc:
                raise SolverError(
                    f"the stress field could not be integrated across the hopper ({exc}); "
                    "no radial stress field exists for these inputs"
                ) from None
            y = np.array(flat).reshape(start.shape)
        else:
            y = _shooting.shoot(self.rhs, self.start, y0, alpha, rtol=rtol).y
        Yrt, Ytt = y[0], y[1]
        with np.errstate(all="ignore"):
            rho = Yrt / Ytt
        bad = ~np.isfinite(rho) | (np.abs(rho) >= self.limit) | (Ytt <= 0)
        return np.where(bad, np.nan, rho - rho_w)


def _bracket(prob, alpha, rho_w, T):
    """A bracket of Y_thth(0): F(y0) = rho(alpha) - rho_w rises with y0 (more stress on
    the axis, less shear at the wall), from NaN (the shear reaches the cap before the
    wall) to a plateau. Start at the smooth field's axis value and step by factors of 2."""
    mid = T.tau.size // 2
    k0, k3 = T.kappa[mid], T.kappa3[mid]
    smooth = 1 - 2 * k0 if prob.n == 0 else 1 + k3 - 3 * k0
    y = 1 / smooth if smooth > 0 else 1.0
    f = prob.F(alpha, [y], rho_w, rtol=1e-6)[0]
    for _ in range(40):
        if np.isfinite(f) and f > 0:
            y_dn = y / 2
            f_dn = prob.F(alpha, [y_dn], rho_w, rtol=1e-6)[0]
            if not np.isfinite(f_dn) or f_dn < 0:
                return y_dn, y
            y, f = y_dn, f_dn
        else:
            y_up = 2 * y
            if y_up > 1e8:
                return None, None
            f_up = prob.F(alpha, [y_up], rho_w, rtol=1e-6)[0]
            if np.isfinite(f_up) and f_up > 0:
                return y, y_up
            y, f = y_up, f_up
    return None, None


@dataclass(frozen=True, repr=False)
class RoughField:
    """The quasi-static field ``sigma = rho_b g r Y(theta)`` of one hopper, and the
    shear ``t(theta)`` and velocity ``F(theta)/<F>`` it implies."""

    table: FixedPointTable
    alpha_deg: float
    tan_phi_w: float
    gravity: str
    theta: np.ndarray
    Y_rr: np.ndarray
    Y_thth: np.ndarray
    Y_rth: np.ndarray
    Y_33: np.ndarray
    t: np.ndarray
    f: np.ndarray  # F / <F>
    Y_thth_axis: float
    _sol: object = None
    _lnF_norm: float = 0.0

    def __repr__(self) -> str:
        return (
            f"RoughField({self.table.geometry.name}, alpha={self.alpha_deg:g}, "
            f"tan_phi_w={self.tan_phi_w:g}, Y_thth(0)={self.Y_thth_axis:.6g}, "
            f"wall velocity ratio={self.wall_velocity_ratio:.4g})"
        )

    @property
    def wall_velocity_ratio(self) -> float:
        return float(self.f[-1])

    @property
    def t_wall(self) -> float:
        return float(self.t[-1])

    def mean(self, y):
        """Cross-section mean: over theta (wedge) or with weight sin(theta) (cone)."""
        w = np.sin(self.theta) if self.table.geometry.m == 2 else np.ones_like(self.theta)
        return float(_trapz(y * w, self.theta) / _trapz(w, self.theta))


def _trapz(y, x):
    # Simpson on the uniform grid (odd number of points)
    h = x[1] - x[0]
    return h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


#: The narrowest hopper [deg] whose rough-wall field is computed: below ~0.05 deg the
#: integration across theta (and the perturbation's dense output) breaks down.
MIN_ALPHA_DEG = 0.1


def _check_case(mu, alpha_deg, tan_phi_w, model, geometry, gravity, params):
    _validate.choice("gravity", gravity, GRAVITY)
    geometry = resolve_geometry(geometry, alpha_deg)
    if geometry.half_angle_deg < MIN_ALPHA_DEG:
        raise InputError(
            f"{name('half_angle_deg')} must be at least {MIN_ALPHA_DEG:g} deg for the "
            f"rough-wall field (its integration across theta breaks down below); got "
            f"{geometry.half_angle_deg:g}"
        )
    T = fixed_point_table(mu, model, geometry, params)
    tpw = float(_validate.as_finite(name("wall_friction"), tan_phi_w))
    if tpw < 0:
        raise InputError(f"{name('wall_friction')} must be >= 0; got {tpw:g}")
    if tpw >= T.cap:
        raise InputError(
            f"{name('wall_friction')} = {tpw:g} is at or above the wall-friction cap "
            f"{T.cap:.6g} of the {model} model at mu = {T.mu:g}: the fabric cannot carry that "
            f"shear at a slipping wall; allowed: {source('wall_friction')} below the cap"
        )
    return geometry, T, tpw


def _root(prob, alpha, rho_w, lo, hi) -> float:
    """Y_thth(0) in [lo, hi] where the wall condition holds: regula falsi (Illinois) on
    single shots at a loose tolerance close to the root, then Newton on a central-difference
    stack at the full tolerance (one or two steps). F < 0 or NaN (the cap reached first)
    below the root, F > 0 above."""
    from . import _shooting

    def F(y, rtol):
        return float(prob.F(alpha, [y], rho_w, rtol=rtol)[0])

    f_hi = F(hi, 1e-8)
    f_lo = F(lo, 1e-8)
    if not np.isfinite(f_lo):  # bisect until the low end has a field
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            f_mid = F(mid, 1e-8)
            if not np.isfinite(f_mid):
                lo = mid
            elif f_mid > 0:
                hi, f_hi = mid, f_mid
            else:
                lo, f_lo = mid, f_mid
                break
        else:
            raise SolverError("the shooting on Y_thth(0) found no field below the root")
    if np.isfinite(f_lo) and f_lo < 0:
        side = 0
        for _ in range(60):
            y = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            f = F(y, 1e-8)
            if not np.isfinite(f) or f < 0:
                lo, f_lo = y, (f if np.isfinite(f) else f_lo)
                if side == -1:
                    f_hi /= 2
                side = -1
            else:
                hi, f_hi = y, f
                if side == 1:
                    f_lo /= 2
                side = 1
            if hi - lo < 1e-6 * hi:
                break
    y0 = 0.5 * (lo + hi)
    # the bracket came from loose shots: widen it so the full-tolerance root lies inside
    lo, hi = lo * (1 - 1e-3), hi * (1 + 1e-3)
    for _ in range(30):  # Newton, kept inside the bracket
        vals = prob.F(alpha, _shooting.stencil(y0), rho_w)
        f, d1 = vals[1], _shooting.differences(vals, y0)[0]
        if not np.isfinite(f) or f < 0:
            lo = y0
        else:
            hi = y0
        newton = bool(np.isfinite(f) and np.isfinite(d1) and d1)
        new = y0 - f / d1 if newton else 0.5 * (lo + hi)
        if not lo <= new <= hi:
            new, newton = 0.5 * (lo + hi), False
        # Newton converges quadratically: a step below 1e-7 leaves an error ~1e-14, so the
        # new point is the root without another (three-member) shot to confirm it
        if abs(new - y0) <= (1e-7 if newton else 1e-12) * y0:
            return new
        y0 = new
    raise SolverError("the shooting on Y_thth(0) did not converge")


def _largest_alpha_with_field(prob, rho_w, T, alpha, tol_deg: float = 0.01):
    """Bisection in the half-angle between 0.5 deg and ``alpha`` (which has no field) for
    the largest angle whose shooting bracket exists [deg]; None if 0.5 deg has none."""
    lo = math.radians(0.5)
    if _bracket(prob, lo, rho_w, T)[0] is None:
        return None
    hi = alpha
    while math.degrees(hi - lo) > tol_deg:
        mid = 0.5 * (lo + hi)
        if _bracket(prob, mid, rho_w, T)[0] is None:
            hi = mid
        else:
            lo = mid
    return math.degrees(lo)


def _axis_start(prob, alpha, rho_w, T, case) -> float:
    """:func:`field`'s ``Y_thth(0)`` (:func:`_bracket`, :func:`_root`), or the one-line
    refusal in the user's terms: no field at this half-angle (and the largest with one),
    or none found this close to the wall-friction cap. ``case``: the geometry, tan(phi_w),
    model and gravity, for the messages."""
    geometry, tpw, model, gravity = case
    lo, hi = _bracket(prob, alpha, rho_w, T)
    if lo is None:
        largest = _largest_alpha_with_field(prob, rho_w, T, alpha)
        where = (
            f"; the largest half-angle with one is {largest:.3g} deg"
            if largest is not None
            else "; none was found down to 0.5 deg"
        )
        raise InputError(
            f"no radial stress field exists at alpha = {geometry.half_angle_deg:g} deg with "
            f"tan(phi_w) = {tpw:g} ({model}, mu = {T.mu:g}, {gravity} gravity){where}"
        )
    try:
        return _root(prob, alpha, rho_w, lo, hi)
    except SolverError as exc:  # said in the user's terms: how close to the cap it is
        raise SolverError(
            f"no rough-wall stress field found at tan(phi_w) = {tpw:g}, within "
            f"{100 * (1 - tpw / T.cap):.2g} % of its cap {T.cap:.6g} ({model}, mu = {T.mu:g}): "
            f"{exc}; try a wall friction a little further below the cap"
        ) from None


def field(
    mu,
    alpha_deg,
    tan_phi_w,
    model: str = "nsd",
    geometry="cone",
    gravity: str = "vertical",
    params=None,
    n: int = 201,
) -> RoughField:
    """The quasi-static radial stress field of the microstructural model with wall friction.

    Parameters
    ----------
    mu : float
        Particle friction coefficient [-].
    alpha_deg : float
        Half-angle [deg].
    tan_phi_w : float
        Wall friction coefficient, ``0 <= tan(phi_w) <`` :func:`wall_friction_cap`.
    model : {'nsd', 'no-nsd'}
    geometry : 'cone' or 'wedge'
    gravity : {'vertical', 'radial'}
        Vertical (default) or along -r as in the smooth-wall paper.
    n : int
        Points in theta (odd; made odd).
    """
    from . import _shooting

    geometry, T, tpw = _check_case(mu, alpha_deg, tan_phi_w, model, geometry, gravity, params)
    alpha = math.radians(geometry.half_angle_deg)
    prob = _Field(T, gravity, velocity=False)
    rho_w = -tpw
    y0 = _axis_start(prob, alpha, rho_w, T, (geometry, tpw, model, gravity))
    n = int(n) | 1
    prob = _Field(T, gravity)
    shot = _shooting.shoot(prob.rhs, prob.start, np.array([y0]), alpha, dense=True, rtol=1e-12)
    theta = np.linspace(0.0, alpha, n)
    Y = shot.sol.sol(np.maximum(theta, shot.sol.t[0]))
    Yrt, Ytt, lnF = Y
    if prob.n:
        Yrt[0], Ytt[0], lnF[0] = 0.0, y0, 0.0
    t, k, k3, _, _ = T.closure(Yrt / Ytt)
    Fv = np.exp(lnF - lnF.max())
    out = RoughField(
        T, geometry.half_angle_deg, tpw, gravity, theta, k * Ytt, Ytt, Yrt, k3 * Ytt, t, Fv, y0
    )
    mean_F = out.mean(Fv)
    object.__setattr__(out, "f", Fv / mean_F)
    object.__setattr__(out, "_sol", shot.sol.sol)
    object.__setattr__(out, "_lnF_norm", float(lnF.max() + math.log(mean_F)))
    return out


# ------------------------------------------------------------ the flow rate
def _mean_cos(geometry, gravity):
    if gravity == "radial":
        return 1.0
    a = geometry.alpha
    return math.sin(a) / a if geometry.m == 1 else (1 + math.cos(a)) / 2


def _J(geometry):
    a = geometry.alpha
    return 1 / a if geometry.m == 1 else math.sin(a) / (1 - math.cos(a))


@dataclass(frozen=True)
class SliceClosures:
    """What the slice balance takes from the field: ``K_bar0`` (mean transverse over mean
    radial stress), ``omega`` (wall normal stress over ``K_bar0 <Y_rr>``), ``beta = <f^2>``,
    ``mean_cos`` and the smooth-wall steady ``K_ss``."""

    K_bar0: float
    omega: float
    beta: float
    mean_cos: float
    K_ss: float


def slice_closures(fld: RoughField) -> SliceClosures:
    g = fld.table.geometry
    transverse = fld.Y_thth if g.m == 1 else (fld.Y_thth + fld.Y_33) / 2
    mean_rr = fld.mean(fld.Y_rr)
    K_bar0 = fld.mean(transverse) / mean_rr
    mid = fld.table.tau.size // 2
    return SliceClosures(
        K_bar0,
        float(fld.Y_thth[-1] / (K_bar0 * mean_rr)),
        fld.mean(fld.f**2),
        _mean_cos(g, fld.gravity),
        float(1 / fld.table.kappa[mid]),
    )


def slice_rate(fld: RoughField, r1: float, params=None, panels: int = 96) -> float:
    """V_hat of the cross-section-averaged slice balance (method (b))."""
    from ..radial import _core
    from ..radial._common import check_r1

    r1 = float(check_r1(r1))
    g = fld.table.geometry
    m = g.m
    c = slice_closures(fld)
    P = resolve_parameters(fld.table.mu, params)
    case = _core.make_case(P, r1, fld.table.nsd, geometry=g)
    a = c.K_bar0 / c.K_ss
    wall = _J(g) * fld.tan_phi_w * c.omega * a
    # exponent of G: int (wall K_bar + m (K_bar - 1)) d ln r, with K = 1 + dJ/ds of the core
    L = case.L
    # Gauss-Legendre panels in s = ln(r1/r), graded into the fabric's boundary layer
    edges = np.unique(np.concatenate([np.geomspace(1e-6, L, panels), [0.0, L]]))
    x, w = np.polynomial.legendre.leggauss(12)
    lo, hi = edges[:-1, None], edges[1:, None]
    s = ((lo + hi) / 2 + (hi - lo) / 2 * x).ravel()
    ws = ((hi - lo) / 2 * w).ravel()

    def exponent(s):  # int_s^L (...) ds' measured from the arch, as a function of s
        Js = case.J(s) + s  # int_0^s K ds'
        JL = case.J(L) + L
        return (wall + m * a) * (JL - Js) - m * (L - s)

    e = exponent(s)
    lnr = L - s
    G = np.exp(-e)
    N = np.sum(ws * G * np.exp(lnr))  # int G dr = int G r d ln r
    D = np.sum(ws * G * np.exp(-2 * m * lnr))  # int G r^(-2m-1) dr = int G r^(-2m) d ln r
    V2 = c.mean_cos * N / (m * c.beta * D)
    _validate.finite_result("V_hat (slice balance)", V2)
    return math.sqrt(V2)


#: Knots (uniform in theta) of the cubic splines of the zeroth-order coefficients that
#: the linearised problems evaluate: smooth to the third derivative between knots, which
#: keeps the explicit integrator's steps long (linear interpolation on a fine grid did not).
_COEFF_KNOTS = 97


def _coefficients(fld: RoughField):
    """The linearised closure and the inertial source as cubic splines in theta (from the
    field's dense solution, once): ``kappa - rho kappa'``, ``kappa'``, the same for kappa3,
    and ``m f^2``; returned as the knot spacing and per-series polynomial coefficients."""
    cached = getattr(fld, "_coeff_cache", None)
    if cached is not None:
        return cached
    T, g = fld.table, fld.table.geometry
    alpha = math.radians(fld.alpha_deg)
    theta = np.linspace(0.0, alpha, _COEFF_KNOTS)
    Yrt, Ytt, lnF = fld._sol(np.maximum(theta, fld._sol.t_min))
    rho = Yrt / Ytt
    rho[0] = 0.0
    _, k, k3, dk, dk3 = T.closure(rho)
    series = [k - rho * dk, dk, k3 - rho * dk3, dk3, g.m * np.exp(2 * (lnF - fld._lnF_norm))]
    polys = [CubicSpline(theta, y).c.T.tolist() for y in series]  # per knot: [c3, c2, c1, c0]
    out = (alpha / (_COEFF_KNOTS - 1), polys)
    object.__setattr__(fld, "_coeff_cache", out)
    return out


def _linear_rhs(fld: RoughField, n_exp: float, inertial: bool):
    """Right-hand side of the field equations linearised about ``fld`` (exponent
    ``n_exp`` of r), with the inertial source ``m f^2`` or none."""
    h, (P0, P1, P2, P3, P4) = _coefficients(fld)
    last = len(P0) - 1
    cone = fld.table.geometry.m == 2

    def rhs(theta, y):
        dYrt, dYtt = y
        i = min(int(theta / h), last)
        x = theta - i * h
        a = P0[i]
        A_t = ((a[0] * x + a[1]) * x + a[2]) * x + a[3]
        a = P1[i]
        A_r = ((a[0] * x + a[1]) * x + a[2]) * x + a[3]
        a = P2[i]
        B_t = ((a[0] * x + a[1]) * x + a[2]) * x + a[3]
        a = P3[i]
        B_r = ((a[0] * x + a[1]) * x + a[2]) * x + a[3]
        if inertial:
            a = P4[i]
            src = ((a[0] * x + a[1]) * x + a[2]) * x + a[3]
        else:
            src = 0.0
        dYrr = A_t * dYtt + A_r * dYrt
        dY33 = B_t * dYtt + B_r * dYrt
        if cone:
            cot = math.cos(theta) / math.sin(theta)
            return [
                src - (n_exp + 2) * dYrr + dYtt + dY33 - dYrt * cot,
                -(n_exp + 3) * dYrt - (dYtt - dY33) * cot,
            ]
        return [src - (n_exp + 1) * dYrr + dYtt, -(n_exp + 2) * dYrt]

    def start(y_axis):
        if not cone:
            return 0.0, [0.0, y_axis]
        src = P4[0][3] if inertial else 0.0
        c = (src + (2 - (n_exp + 2) * P0[0][3]) * y_axis) / 2
        return _THETA0, [c * _THETA0, y_axis]

    return rhs, start


def _forced_and_free(fld, n_exp, theta):
    """The linearised field with the inertial source from axis value 0 and without it
    from axis value 1, on ``theta`` (increasing, ending at the wall), in one RK45 solve."""
    from scipy.integrate import solve_ivp

    rhs_p, start_p = _linear_rhs(fld, n_exp, True)
    rhs_h, start_h = _linear_rhs(fld, n_exp, False)
    t0, y0p = start_p(0.0)
    _, y0h = start_h(1.0)

    def rhs(t, y):
        return [*rhs_p(t, y[:2]), *rhs_h(t, y[2:])]

    alpha = math.radians(fld.alpha_deg)
    pts = np.clip(np.asarray(theta, dtype=float), t0, alpha)
    with np.errstate(under="ignore"):
        sol = solve_ivp(
            rhs, (t0, alpha), [*y0p, *y0h], method="RK45", rtol=1e-10, atol=1e-13, t_eval=pts
        )
    if not sol.success:
        raise SolverError(f"the linearised field could not be integrated ({sol.message})")
    return sol.y[:2], sol.y[2:]


def perturbation_rate(fld: RoughField, r1: float) -> tuple[float, float]:
    """V_hat of the perturbation about the radial stress field (method (a)), and the
    homogeneous mode's exponent lambda."""
    from ..radial._common import check_r1

    r1 = float(check_r1(r1))
    T, g = fld.table, fld.table.geometry
    m = g.m
    rho_w = -fld.tan_phi_w
    # Y1 is affine in its axis value: Y1 = Y_p + y1 Y_h with Y_p the forced field from 0
    # and Y_h the unforced one from 1, integrated together (one set of steps) on the
    # field's own theta points; the wall condition fixes y1
    Y_p, Y_h = _forced_and_free(fld, -2 * m, fld.theta)
    w_p = Y_p[0][-1] - rho_w * Y_p[1][-1]
    w_h = Y_h[0][-1] - rho_w * Y_h[1][-1]
    y1 = -w_p / w_h

    # Yh: the exponent lambda that lets the homogeneous field meet the wall
    K_ss = 1 / float(T.kappa[T.tau.size // 2])
    lam0 = m * (K_ss - 1)

    def wall(lam):  # one homogeneous shot: the float integrator (RK45, as solve_ivp's)
        from . import _dop853

        rhs, start = _linear_rhs(fld, lam, False)
        t0, y0 = start(1.0)
        try:
            end = math.radians(fld.alpha_deg)
            dYrt, dYtt = _dop853.integrate(rhs, t0, y0, end, 1e-10, 1e-13, _dop853.RK45)
        except _dop853.IntegrationError as exc:
            raise SolverError(f"the linearised field could not be integrated ({exc})") from None
        return dYrt - rho_w * dYtt

    lam = lam0
    if fld.tan_phi_w:  # the wall residual falls monotonically with lambda: safeguarded secant
        # started from the slice balance's homogeneous exponent, close to the root
        c = slice_closures(fld)
        lam = _secant(wall, _J(g) * fld.tan_phi_w * c.omega * c.K_bar0 + m * (c.K_bar0 - 1), fld)
    dYrt, dYtt = Y_p + y1 * Y_h
    _, k, _, dk, _ = T.closure(fld.Y_rth / fld.Y_thth)
    rho0 = fld.Y_rth / fld.Y_thth
    Y1_rr = (k - rho0 * dk) * dYtt + dk * dYrt
    a0, a1 = fld.mean(fld.Y_rr), fld.mean(Y1_rr)
    V2 = a0 * (r1**lam - r1) / (a1 * (r1 ** (-2 * m) - r1**lam))
    _validate.finite_result("V_hat (perturbation)", V2)
    if V2 <= 0:
        raise SolverError("the perturbation gives no positive flow rate for these inputs")
    return math.sqrt(V2), float(lam)


def _secant(wall, a: float, fld: RoughField) -> float:
    """The root of the falling ``wall(lambda)`` from ``a``: a secant kept inside the
    bracket it builds, to ~1e-9 (the rate goes as r1^lambda)."""
    fa = wall(a)
    b = a + (0.2 if fa > 0 else -0.2)
    fb = wall(b)
    lo = hi = None
    for _ in range(60):
        if fa > 0:
            lo = a if lo is None else max(lo, a)
        else:
            hi = a if hi is None else min(hi, a)
        if fb > 0:
            lo = b if lo is None else max(lo, b)
        else:
            hi = b if hi is None else min(hi, b)
        c = b - fb * (b - a) / (fb - fa) if fb != fa else b + 0.5
        if lo is not None and hi is not None and not min(lo, hi) < c < max(lo, hi):
            c = 0.5 * (lo + hi)
        a, fa, b = b, fb, c
        fb = wall(b)
        if abs(b - a) < 1e-9 * max(1.0, abs(b)):  # V_hat to ~1e-9 (r1^lam)
            return b
    raise SolverError(
        "no homogeneous mode found for the perturbation estimate at alpha = "
        f"{fld.alpha_deg:g} deg, tan(phi_w) = {fld.tan_phi_w:g} (its secant did not "
        "converge in 60 steps)"
    )


def rough(
    mu,
    alpha_deg,
    tan_phi_w,
    models=("nsd", "no-nsd"),
    geometry="cone",
    gravity: str = "vertical",
    r1=None,
) -> dict:
    """Both flow-rate estimates with wall friction, per model: the content of
    ``hopperflow rough --json`` (``models.<name>.{wall_friction_cap, t_wall,
    wall_velocity_ratio, methods.{perturbation, slice}.{V_hat, C_exact, C_small_angle}}``)."""
    from ..radial._common import R1_DEFAULT

    r1 = R1_DEFAULT if r1 is None else r1
    out = {}
    geo = resolve_geometry(geometry, alpha_deg)
    for model in models:
        fld = field(mu, alpha_deg, tan_phi_w, model, geo, gravity)
        V_a, lam = perturbation_rate(fld, r1)
        V_b = slice_rate(fld, r1)
        methods = {}
        for method, V in (("perturbation", V_a), ("slice", V_b)):
            methods[method] = {
                "V_hat": V,
                "C_exact": geo.beverloo_coefficient(V, "exact"),
                "C_small_angle": geo.beverloo_coefficient(V, "small-angle"),
            }
        out[model] = {
            "wall_friction_cap": fld.table.cap,
            "t_wall": fld.t_wall,
            "wall_velocity_ratio": fld.wall_velocity_ratio,
            "Y_thth_axis": fld.Y_thth_axis,
            "lambda": lam,
            "methods": methods,
            "spread": abs(V_a - V_b) / max(V_a, V_b),
        }
    return out


def sweep(
    mu, alpha_deg, tan_phi_w, models=("nsd", "no-nsd"), geometry="cone", gravity="vertical", r1=None
) -> list[dict]:
    """One row per (model, alpha, tan(phi_w)): both rate estimates and the field's wall
    quantities; cases without a field (or above the cap) give a row with the reason."""
    rows = []
    for a in np.atleast_1d(np.asarray(alpha_deg, dtype=float)):
        for tw in np.atleast_1d(np.asarray(tan_phi_w, dtype=float)):
            try:
                res = rough(mu, float(a), float(tw), models, geometry, gravity, r1)
            except (InputError, SolverError) as exc:
                for model in models:
                    rows.append(
                        {
                            "model": model,
                            "alpha_deg": float(a),
                            "tan_phi_w": float(tw),
                            "error": str(exc),
                        }
                    )
                continue
            for model, m in res.items():
                rows.append(
                    {
                        "model": model,
                        "alpha_deg": float(a),
                        "tan_phi_w": float(tw),
                        "wall_velocity_ratio": m["wall_velocity_ratio"],
                        "t_wall": m["t_wall"],
                        "C_exact_perturbation": m["methods"]["perturbation"]["C_exact"],
                        "C_exact_slice": m["methods"]["slice"]["C_exact"],
                        "V_hat_perturbation": m["methods"]["perturbation"]["V_hat"],
                        "V_hat_slice": m["methods"]["slice"]["V_hat"],
                    }
                )
    return rows
