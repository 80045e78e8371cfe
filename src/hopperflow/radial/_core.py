"""Closed-form machinery behind the microstructural radial model (internal).

Along the flow, ``s = ln(r1/r)`` runs from the top (0) to the arch (``L = ln r1``).
The fabric obeys ``dA/ds = a A^2 + b A + c`` (cone: ``a = 3 c3, b = sqrt3 c2,
c = 2 c1``; wedge: ``a = 2 c3, b = c2, c = c1``; see :func:`make_case`), ``A(0) = 0``;
it relaxes to its stable root ``q`` at the rate ``lam = sqrt(b^2 - 4ac)``:

    A(s) = c phi / (1 - wa phi),   phi = (1 - exp(-lam s))/lam,   wa = -a q = (b + lam)/2.

With ``K - 1 = (n0 + n1 A) / (d0 + d1 A)`` the integral ``J(s)`` of ``K - 1`` is
closed-form too (see :class:`Case`). ``V^2`` is a ratio of two integrals of
``G = exp(m (J - J(L)))`` (Gauss-Legendre panels over the boundary layer plus an exact
exponential tail); ``sigma`` is the running integral of the same integrand on the
output grid (Gauss-Lobatto cells). ``m`` is 2 for the cone and 1 for the wedge.

A :class:`Case` holds the per-case constants as Python floats (one case: the fast
path) or as arrays that broadcast together (many cases).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..errors import InputError, SolverError
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ..materials.sun_sundaresan import PARAMETER_NAMES, SunSundaresanParameters
from ._common import expm1_ratio

SQRT3 = math.sqrt(3.0)

# Panel breaks in units of the fabric length 1/lam; past 40/lam, exp(-lam s) < 5e-18
# and the integrands are exact exponentials, integrated in closed form.
_BREAKS_LIST = (0.5, 2.0, 6.0, 15.0, 27.5, 40.0)
_BREAKS = np.array(_BREAKS_LIST)
# 12 nodes per panel reach machine precision against a 20-digit mpmath solution.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
# The panel nodes and weights for lam = 1 (divide by lam), when L >= 40/lam.
_UNIT_EDGES = np.concatenate([[0.0], _BREAKS])
_UNIT_HALF = 0.5 * np.diff(_UNIT_EDGES)[:, None]
_UNIT_S = ((_UNIT_EDGES[:-1, None] + _UNIT_HALF) + _UNIT_HALF * _GL_X).ravel()
_UNIT_W = (_UNIT_HALF * _GL_W).ravel()
_UNIT_WIDEST = float(np.max(np.diff(_UNIT_EDGES)))
# A 12-point panel integrates the integrands to rounding while rate * width stays below
# _PANEL_RATE (for exp(c s) alone 8 would do), and below _PANEL_RATE * _RATE_REF / rate
# when K is large: then K's pole at mu_b = 3/2 lies close and the integrands are rougher.
_PANEL_RATE = 3.0
# The integrands' growth rate the cell limits below are set for (2K + 2 with K = 2.5).
_RATE_REF = 7.0
# 5-point Gauss-Lobatto rule on [0, 1] for the cells of a profile grid (exact for degree
# 7): the three inner nodes from the lower end, the weights of the end points and of the
# inner nodes. The end points are the grid points, whose values are needed anyway.
_LOBATTO_X = 0.5 + np.array([-0.5, 0.0, 0.5]) * math.sqrt(3 / 7)
_LOBATTO_W = np.array([1 / 20, 49 / 180, 16 / 45, 49 / 180])
# Longest profile cell in s integrated as one. The integrand varies like exp((2K + 2) s),
# about exp(7 s) with the fitted constants, and the rule's error is 7e-10 width^9 f^(8):
# ~2e-13 relative at the limit, ~2e-16 on the default grid. In the fabric boundary layer
# below the top (s < _BL_SPAN / lam) the limit is _MAX_CELL_BL / lam.
_MAX_CELL = 0.05  # times (_RATE_REF / rate)^2 where the integrands grow faster
_MAX_CELL_BL = 0.5
_BL_SPAN = 8.0
# Cases are evaluated in blocks: node arrays of a block stay in cache, and fresh
# allocations of large temporaries (page faults) would cost more than the arithmetic.
BLOCK = 1024
# Below this |kappa| the log form of J gives way to its linear limit, and below this
# lam, phi = (1 - exp(-lam s))/lam is s to double precision.
_KAPPA_TINY = 1e-200
_LAM_TINY = 1e-150

_NO_FIXED_POINT = (
    "fabric constants give c2^2 < 8 c1 c3: the fabric equation has no real "
    "fixed point; choose c1, c2, c3 with c2^2 >= 8 c1 c3"
)
_DIVERGES = (
    "fabric constants make A_rr diverge inside the hopper (the top value A_rr = 0 "
    "lies beyond the unstable fixed point); change c1, c2, c3"
)


def _roots_scalar(a: float, b: float, c: float):
    """``lam`` and ``wa = -a q`` (``q`` the stable root) of ``a A^2 + b A + c``."""
    disc = b * b - 4 * a * c
    if disc < 0 or (a == 0 and b == 0 and c != 0):
        raise InputError(_NO_FIXED_POINT)
    lam = math.sqrt(disc) if a != 0 else -b
    return lam, (b + lam) / 2


def _roots_array(a, b, c):
    disc = b * b - 4 * a * c
    if (disc < 0).any() or ((a == 0) & (b == 0) & (c != 0)).any():
        raise InputError(_NO_FIXED_POINT)
    lam = np.where(a != 0, np.sqrt(disc), -b)
    return lam, (b + lam) / 2


class Case:
    """Constants of one or many radial cases, and the profiles as functions of s.

    Everything follows from ``phi(s) = (1 - E)/lam`` (one ``expm1``; ``phi -> s`` as
    lam -> 0). With ``wa = -a q = (b + lam)/2``, the fabric is ``A = c phi / (1 - wa phi)``
    (``A(0) = 0``, ``dA/ds(0) = c``, ``A -> q``). ``K - 1 = (n0 + n1 A)/(d0 + d1 A)``
    becomes ``N(phi) / P(phi)`` with ``P = Q0 - kappa phi`` (``Q0 = d0``,
    ``kappa = d0 wa - d1 c``), and as ``ds = dphi / (1 - lam phi)``, partial fractions give

        J(s) = int_0^s (K - 1) ds' = k_inf s + c_J log1p(-kappa phi / Q0),

    ``k_inf`` the value at the fixed point; as kappa -> 0 the log term tends to
    ``c_lin phi``. No constant here grows without bound when the fixed point ``q`` does
    (weak fabric relaxation, ``b -> 0`` with ``a = 0``).
    """

    def __init__(self, a, lam, wa, c, L, n0, n1, d0, d1, m: int, lam_positive: bool = True):
        self.a, self.lam, self.wa, self.c, self.L = a, lam, wa, c, L
        self.n0, self.n1, self.d0, self.d1 = n0, n1, d0, d1
        self.m = m
        self.lam_positive = lam_positive
        self.has_stress = False

    def set_stress(self, rate) -> Case:
        """The constants of K and J, once ``mu_b`` is known to stay in (-3, 3/2).

        ``rate`` is the growth rate in s of the integrands G r and G r^(-2m),
        ``m (K_max + 1)`` (at least 3), from the K at the two ends (K is monotone).
        """
        n0, n1, c, wa, lam = self.n0, self.n1, self.c, self.wa, self.lam
        self.rate = rate
        self.has_stress = True
        self.Q0 = self.d0  # = sigma_rr / p at the top, > 0
        self.kappa = self.d0 * wa - self.d1 * c
        # N = n0 + (n1 c - n0 wa) phi = k_inf P + beta_J (1 - lam phi)
        self.k_inf = (n1 * c + n0 * (lam - wa)) / (lam * self.Q0 - self.kappa)
        beta_J = n0 - self.k_inf * self.Q0
        self.kq = -self.kappa / self.Q0
        self.c_lin = beta_J / self.Q0
        if isinstance(self.kappa, float):
            self.kappa_regular = abs(self.kappa) >= _KAPPA_TINY
        else:
            self.kappa_regular = bool((np.abs(self.kappa) >= _KAPPA_TINY).all())
        if self.kappa_regular:
            self.c_J = self.c_lin / self.kq
        return self

    def expand(self) -> Case:
        """The same cases with a trailing axis, to evaluate at nodes ``(..., n)``."""
        if isinstance(self.L, float):
            return self
        fields = (self.a, self.lam, self.wa, self.c, self.L, self.n0, self.n1, self.d0, self.d1)
        case = Case(
            *(np.asarray(v)[..., None] for v in fields), self.m, lam_positive=self.lam_positive
        )
        if self.has_stress:
            case.set_stress(np.asarray(self.rate)[..., None])
        return case

    def phi(self, s):
        """``phi = (1 - exp(-lam s))/lam``, which tends to ``s`` as lam -> 0."""
        if self.lam_positive:
            phi = np.expm1(s * -self.lam)
            phi *= -1 / self.lam  # (in place for arrays: one fewer temporary)
            return phi
        tiny = np.abs(self.lam) < _LAM_TINY  # phi = s to double precision
        lam_safe = np.where(tiny, 1.0, self.lam)
        return np.where(tiny, s, -np.expm1(-self.lam * s) / lam_safe)

    def A_of_phi(self, phi):
        return self.c * phi / (1 - self.wa * phi)

    def J_of_phi(self, s, phi):
        """``J(s) = int_0^s (K - 1) ds'`` in closed form (see the class)."""
        return self.k_inf * s + self.J_rest(phi)

    def J_rest(self, phi):
        """``J - k_inf s``: the part of J the fabric's relaxation adds."""
        if self.kappa_regular:
            j = np.log1p(self.kq * phi)
            j *= self.c_J
            return j
        small = np.abs(self.kappa) < _KAPPA_TINY
        kq = np.where(small, 1.0, self.kq)
        return np.where(small, self.c_lin * phi, self.c_lin / kq * np.log1p(kq * phi))

    def A(self, s):
        return self.A_of_phi(self.phi(s))

    def K(self, s):
        A = self.A(s)
        return 1 + (self.n0 + self.n1 * A) / (self.d0 + self.d1 * A)

    def J(self, s):
        return self.J_of_phi(s, self.phi(s))


def stress_coefficients(params: SunSundaresanParameters, nsd: bool, geometry):
    """``sigma_ii / p = s0[i] + s1[i] A_rr`` for ``i`` in (r, theta, phi|z) in radial flow.

    With the fabric ``A = (A_rr / S_rr) S_hat`` of an isotropic top (``S_hat`` fixed and
    diagonal, no spin), the general stress of Sun & Sundaresan (2011) reduces to
    ``sigma/p = I - eta S_hat + 2 a3 alpha (S_hat^2 - 2/3 I)`` with ``alpha = A_rr/S_rr``
    and ``eta = b1 + 2 b2 alpha``; the ``a4`` term vanishes. Floats for one case, else
    arrays that broadcast.
    """
    b1, b2, a3 = params.b1, params.b2, params.a3 if nsd else 0.0
    sd = geometry.S_hat_diag
    sr = sd[0]
    s0 = tuple(1 - b1 * si for si in sd)
    s1 = tuple((-2 * b2 * si + 2 * a3 * (si * si - 2 / 3)) / sr for si in sd)
    return s0, s1


@functools.cache
def _linear_map(geometry_type) -> tuple:
    """For ``x0 + x1 A_rr`` with x = n (``sigma_rr (K_bar - 1) / p``), d (``sigma_rr / p``)
    and z (``sigma_33 / p``): ``(x0 at b1 = 0, d x0/d b1, d x1/d b2, d x1/d a3)``, from
    :func:`stress_coefficients` (every coefficient is linear in b1, b2 and a3)."""
    sd = geometry_type.S_hat_diag
    sr = sd[0]
    conv = geometry_type.converging_axes

    def row(i):
        return 1.0, -sd[i], -2 * sd[i] / sr, 2 * (sd[i] * sd[i] - 2 / 3) / sr

    r, z = row(0), row(2)
    mean_conv = [sum(row(i)[k] for i in conv) / len(conv) for k in range(4)]
    n = tuple(mc - rr for mc, rr in zip(mean_conv, r, strict=True))
    return n, r, z


def _linear_coefficients(params, nsd: bool, geometry):
    """``n0, n1, d0, d1, z0, z1``: ``K_bar - 1 = (n0 + n1 A)/(d0 + d1 A)``, ``m K_bar`` the sum
    of ``sigma_ii/sigma_rr`` over the converging directions, ``d0 + d1 A = sigma_rr / p`` and
    ``z0 + z1 A = sigma_33 / p``."""
    b1, b2, a3 = params.b1, params.b2, params.a3 if nsd else 0.0
    (n0, nb1, nb2, na3), (d0, db1, db2, da3), (z0, zb1, zb2, za3) = _linear_map(type(geometry))
    return (
        n0 + nb1 * b1,
        nb2 * b2 + na3 * a3,
        d0 + db1 * b1,
        db2 * b2 + da3 * a3,
        z0 + zb1 * b1,
        zb2 * b2 + za3 * a3,
    )


def _check_stress_ends(case: Case, geometry, A_ends) -> None:
    """Refuse a parameter set whose stress ratio leaves (0, inf) inside the hopper.

    ``sigma_rr/p`` and the converging mean are linear in A and A is monotone in s, so
    the extremes are at the two ends. The bulk friction (the geometry's measure of
    K) names the limit that was crossed."""
    (lo, lo_text), (hi, hi_text) = geometry.bulk_friction_bounds
    for where, A in zip(("top", "outlet"), A_ends, strict=True):
        sr = case.d0 + case.d1 * A
        st = sr + case.n0 + case.n1 * A
        with np.errstate(divide="ignore", invalid="ignore"):
            mb = geometry.bulk_friction_of_stresses(sr, st)
        name = f"bulk friction {geometry.bulk_friction_symbol}"
        if np.any(mb >= hi) or np.any(sr <= 0):
            bad = float(np.max(np.where(np.isfinite(mb), mb, np.inf)))
            raise InputError(
                f"the parameter set gives {name} = {bad:.4g} >= {hi_text} at the {where}, "
                f"where K diverges; allowed: {geometry.bulk_friction_symbol} < {hi_text}"
            )
        if np.any(mb <= lo) or np.any(st <= 0):
            raise InputError(
                f"the parameter set gives {name} = {float(np.min(mb)):.4g} <= {lo_text} at the "
                f"{where}, where K <= 0; allowed: {geometry.bulk_friction_symbol} > {lo_text}"
            )


def make_case(
    params: SunSundaresanParameters,
    r1,
    nsd: bool,
    check_stress: bool = True,
    geometry=None,
) -> Case:
    """Build and check the constants; refuse parameter sets the solution cannot take.

    With ``check_stress=False`` only the fabric is set up (K and J need the stress checked).
    ``geometry`` is a :class:`~hopperflow.Cone` (default, 30 deg) or
    :class:`~hopperflow.Wedge`; only its kinematics matter here, not its angle."""
    if geometry is None:
        geometry = _DEFAULT_GEOMETRY
    if isinstance(r1, np.ndarray) and r1.ndim == 0:
        r1 = float(r1)
    n0, n1, d0, d1, z0, z1 = _linear_coefficients(params, nsd, geometry)
    m = geometry.m
    if params.is_scalar and isinstance(r1, float):
        k, sr_hat = geometry.strain_per_log_r, geometry.S_hat_diag[0]
        a, b, c = 2 * k * params.c3 / sr_hat, k * params.c2, k * params.c1 * sr_hat
        lam, wa = _roots_scalar(a, b, c)
        L = math.log(r1)
        phi_L = -math.expm1(-lam * L) / lam if abs(lam) >= _LAM_TINY else L
        if 1 - wa * phi_L <= 0:
            raise InputError(_DIVERGES)
        A_L = c * phi_L / (1 - wa * phi_L)
        A_ends = (0.0, A_L)
        case = Case(a, lam, wa, c, L, n0, n1, d0, d1, m, lam_positive=lam >= _LAM_TINY)
        case.z0, case.z1 = z0, z1
        if check_stress:
            sr_L = d0 + d1 * A_L  # sigma_rr / p and the converging mean at the outlet
            st_L = sr_L + n0 + n1 * A_L
            if d0 > 0 and d0 + n0 > 0 and sr_L > 0 and st_L > 0:  # the usual case
                K_max = max((d0 + n0) / d0, st_L / sr_L)
                return case.set_stress(max(m * (K_max + 1), 3.0))
    else:
        arrs = np.broadcast_arrays(
            *(
                np.asarray(v, dtype=float)
                for v in (params.c1, params.c2, params.c3, r1, n0, n1, d0, d1, z0, z1)
            )
        )
        c1, c2, c3, r1, n0, n1, d0, d1, z0, z1 = arrs
        k, sr_hat = geometry.strain_per_log_r, geometry.S_hat_diag[0]
        a, b, c = 2 * k * c3 / sr_hat, k * c2, k * c1 * sr_hat
        lam, wa = _roots_array(a, b, c)
        L = np.log(r1)
        lam_positive = bool((lam >= _LAM_TINY).all())
        with np.errstate(divide="ignore", invalid="ignore"):
            phi_L = np.where(np.abs(lam) >= _LAM_TINY, -np.expm1(-lam * L) / lam, L)
        if (1 - wa * phi_L <= 0).any():
            raise InputError(_DIVERGES)
        A_ends = (np.zeros_like(L), c * phi_L / (1 - wa * phi_L))
        case = Case(a, lam, wa, c, L, n0, n1, d0, d1, m, lam_positive=lam_positive)
        case.z0, case.z1 = z0, z1
    if check_stress:
        _check_stress_ends(case, geometry, A_ends)
        K_ends = [1 + (case.n0 + case.n1 * A) / (case.d0 + case.d1 * A) for A in A_ends]
        case.set_stress(np.maximum(m * (np.maximum(*K_ends) + 1), 3.0))
    return case


def _panel_limit(rate):
    """Largest ``rate * width`` of a panel (see _PANEL_RATE)."""
    if isinstance(rate, float):
        return _PANEL_RATE * min(1.0, _RATE_REF / rate)
    return _PANEL_RATE * np.minimum(1.0, _RATE_REF / rate)


def _panels(case: Case):
    """Gauss-Legendre nodes and weights in s over the fabric boundary layer, and ``sb``,
    where the exact exponential tail starts. Nodes have shape ``case_shape + (P*n,)``.

    The panels are laid in units of the fabric length 1/lam; where the integrands grow
    too fast for one panel (K large, see :func:`_panel_limit`), it is split.
    """
    if isinstance(case.lam, float) and case.lam_positive:  # one case
        lam, L = case.lam, case.L
        if (
            _BREAKS_LIST[-1] <= lam * L
            and case.rate * _UNIT_WIDEST <= _panel_limit(case.rate) * lam
        ):
            return _UNIT_S / lam, _UNIT_W / lam, _BREAKS_LIST[-1] / lam  # the usual case
        edges = np.array([0.0, *(min(b / lam, L) for b in _BREAKS_LIST)])
    else:
        lam, L = np.asarray(case.lam)[..., None], np.asarray(case.L)[..., None]
        if case.lam_positive:
            breaks = np.minimum(_BREAKS / lam, L)
        else:
            ok = lam >= _LAM_TINY  # no boundary layer where the fabric does not relax
            scale = np.where(ok, 1.0 / np.where(ok, lam, 1.0), np.inf)
            breaks = np.minimum(_BREAKS * scale, L)
        edges = np.concatenate([np.zeros_like(breaks[..., :1]), breaks], axis=-1)
    width = edges[..., 1:] - edges[..., :-1]
    # sub-panels per panel, the same for all cases of a block
    rate = np.asarray(case.rate)[..., None]
    m = np.ceil(np.max((width * rate / _panel_limit(rate)).reshape(-1, width.shape[-1]), axis=0))
    m = np.maximum(m, 1).astype(int)
    if (m > 1).any():
        panel = np.repeat(np.arange(m.size), m)
        k = np.arange(panel.size) - np.concatenate([[0], np.cumsum(m)[:-1]])[panel]
        sub = edges[..., panel] + width[..., panel] * (k / m[panel])
        edges = np.concatenate([sub, edges[..., -1:]], axis=-1)
    lo, hi = edges[..., :-1, None], edges[..., 1:, None]
    half = 0.5 * (hi - lo)
    s = (lo + hi) / 2 + half * _GL_X
    w = half * _GL_W
    shape = (*s.shape[:-2], -1)
    sb = edges[..., -1]
    return s.reshape(shape), w.reshape(shape), float(sb) if sb.ndim == 0 else sb


def _flow_sums(case: Case, w, sb, g_N, g_D, JL, Jsb):
    """``N = int G dr`` and ``D = int m G r^(-2m-1) dr`` (up to a common factor) from
    ``g_N = G r`` and ``g_D = G r^(-2m)`` at the panel nodes, plus the exact tail."""
    m = case.m
    if g_N.ndim == 1:  # one case
        N, D = float(w @ g_N), m * float(w @ g_D)
    else:
        N = np.add.reduce(w * g_N, axis=-1)
        D = m * np.add.reduce(w * g_D, axis=-1)
    # Past sb the fabric sits at its fixed point: J = J(sb) + k_inf (s - sb) exactly.
    T = case.L - sb
    gb = m * (Jsb - JL)
    exp = math.exp if isinstance(gb, float) else np.exp
    N = N + exp(gb + T) * expm1_ratio(m * case.k_inf - 1, T)
    D = D + m * exp(gb - 2 * m * T) * expm1_ratio(m * (case.k_inf + 2), T)
    return N, D


def flow_integrals(case: Case, mean_K: bool = False):
    """``V^2`` and, with ``mean_K``, the mean of K over r in [1, r1]."""
    s, w, sb = _panels(case)
    at_nodes = case.expand()
    Ls = np.asarray(case.L)[..., None]
    sbs = np.asarray(sb)[..., None]
    J = at_nodes.J(np.concatenate([s, Ls, sbs], axis=-1))  # one pass: nodes, L, sb
    JL = J[..., -2:-1]
    m = case.m
    t = m * (J[..., :-2] - JL)
    x = s - Ls  # = -ln r
    N, D = _flow_sums(case, w, sb, np.exp(t - x), np.exp(t + 2 * m * x), JL[..., 0], J[..., -1])
    if not mean_K:
        return N / D, None
    T = case.L - sb
    Kint = np.add.reduce(w * at_nodes.K(s) * np.exp(-x), axis=-1) + (1 + case.k_inf) * np.expm1(T)
    return N / D, Kint / np.expm1(case.L)


def by_blocks(func, params: SunSundaresanParameters, r1):
    """Evaluate ``func(params, r1) -> array`` over broadcast cases, in blocks of BLOCK."""
    if isinstance(r1, float) and params.is_scalar:
        return func(params, r1)
    r1 = np.asarray(r1, dtype=float)
    arrays = {f: np.asarray(getattr(params, f)) for f in (*PARAMETER_NAMES, "mu")}
    varying = {k: v for k, v in arrays.items() if v.ndim}
    shape = np.broadcast_shapes(r1.shape, *(v.shape for v in varying.values()))
    n = math.prod(shape)
    if n <= BLOCK:
        return func(params, r1 if r1.ndim else float(r1))
    flat = {k: np.broadcast_to(v, shape).ravel() for k, v in varying.items()}
    r1f = np.broadcast_to(r1, shape).ravel()
    out = np.empty(n)
    for start in range(0, n, BLOCK):
        block = slice(start, start + BLOCK)
        sub = dataclasses.replace(params, **{k: v[block] for k, v in flat.items()})
        out[block] = func(sub, r1f[block])
    return out.reshape(shape)


def _fine_grid(s: np.ndarray, width: np.ndarray, lam: float, rate: float = _RATE_REF):
    """The profile grid ``s`` (descending, cell widths ``width``), with its cells split
    where they are too wide.

    A cell may span at most ``_MAX_CELL`` in s (less where the integrands grow faster
    than ``exp(_RATE_REF s)``), and ``_MAX_CELL_BL / lam`` inside the fabric boundary
    layer below the top (``s < _BL_SPAN / lam``), so the accuracy of the stress does not
    depend on the output grid. Returns the fine grid and the indices of
    the original points in it (None when nothing was split).
    """
    max_cell = _MAX_CELL * min(1.0, _RATE_REF / rate) ** 2  # K near its pole: stricter
    if lam >= _LAM_TINY:
        bl_limit, span = min(_MAX_CELL_BL / lam, max_cell), _BL_SPAN / lam
    else:
        bl_limit, span = max_cell, 0.0
    # the cells in the boundary layer (lower end below span) are the last n_bl ones
    n_bl = min(int(np.searchsorted(s[::-1], span)), width.size)
    if np.maximum.reduce(width) <= max_cell and (
        n_bl == 0 or np.maximum.reduce(width[-n_bl:]) <= bl_limit
    ):
        return s, None
    limit = np.full(width.size, max_cell)
    limit[width.size - n_bl :] = bl_limit  # (n_bl = 0: an empty slice)
    m = np.ceil(width / limit).astype(int)
    first = np.concatenate([[0], np.cumsum(m)[:-1]])  # fine index of each s_i, i < n-1
    cell = np.repeat(np.arange(width.size), m)
    k = np.arange(cell.size) - first[cell]
    fine = np.append(s[:-1][cell] - k * (width / m)[cell], s[-1])
    return fine, np.append(first, fine.size - 1)


def solve_one(case: Case, r: np.ndarray, phi_s: float):
    """One case in one pass: ``V^2``, the fabric ``A(r)`` and ``sigma(r)``.

    ``sigma(r) = phi_s/G(r) int_1^r G (m V^2 r'^(-2m-1) - 1) dr'``, in s with
    ``G = exp(m (J - J(L)))``, is integrated cell by cell with the 5-point Gauss-Lobatto
    rule, whose end points are the grid points themselves (see :func:`_fine_grid`).
    ``J`` at the panel nodes (for ``V^2``), the grid and the Lobatto nodes comes from
    one evaluation of the closed form.
    """
    L = case.L
    s_p, w_p, sb = _panels(case)
    grid = L - np.log(r)  # descending from L (arch) to 0 (top)
    width = grid[:-1] - grid[1:]
    s_f, idx = _fine_grid(grid, width, case.lam, case.rate)
    if idx is not None:
        width = s_f[:-1] - s_f[1:]
    inner = (s_f[1:] + _LOBATTO_X[:, None] * width).ravel()  # (3, cells): long axis last
    n_p, n_f = s_p.size, s_f.size
    nodes = np.concatenate([s_p, [L, sb], s_f, inner])
    # G r and G r^(-2m) at every node, the integrands of N, D and of sigma, with
    # ln G = m (J - J(L)) = m k_inf x + m (j - j(L)), j = J - k_inf s, x = s - L = -ln r
    m = case.m
    phi = case.phi(nodes)
    j2 = case.J_rest(phi)
    j2 *= m
    j2 -= j2[n_p]
    # (in place where a buffer is free: fewer fresh arrays keep the working set in cache)
    nodes -= L  # now x
    g_N = nodes * (m * case.k_inf - 1)
    g_N += j2
    np.exp(g_N, out=g_N)
    g_D = nodes
    g_D *= m * (case.k_inf + 2)
    g_D += j2
    np.exp(g_D, out=g_D)
    N, D = _flow_sums(
        case, w_p, sb, g_N[:n_p], g_D[:n_p], 0.0, float(j2[n_p + 1]) / m + case.k_inf * (sb - L)
    )
    V2 = N / D
    f = g_D[n_p + 2 :]  # the sigma integrand m V^2 G r^(-2m) - G r, over g_D
    f *= m * V2
    f -= g_N[n_p + 2 :]
    f_ends = f[:n_f]
    cells = (f_ends[:-1] + f_ends[1:]) * _LOBATTO_W[0]
    cells += _LOBATTO_W[1:] @ f[n_f:].reshape(3, -1)
    cells *= width
    # Accumulated from the arch up to the peak, where the integrand changes sign, and above
    # it from the top, as minus the sum of the cells above (the whole integral vanishes):
    # neither sum has any cancellation, however many decades G spans, and the top is 0.
    cum = np.empty(n_f)
    cum[0] = 0.0
    np.add.accumulate(cells, out=cum[1:])
    peak = int(cum.argmax())
    np.negative(np.add.accumulate(cells[:peak:-1])[::-1], out=cum[peak + 1 : -1])
    cum[-1] = 0.0
    g_grid = g_N[n_p + 2 : n_p + 2 + n_f]
    phi_grid = phi[n_p + 2 : n_p + 2 + n_f]
    if idx is not None:
        cum, g_grid, phi_grid = cum[idx], g_grid[idx], phi_grid[idx]
    if not np.minimum.reduce(g_grid) > 0:
        raise SolverError(
            f"the stress ratio reaches K = {case.rate / m - 1:.4g}: G = exp(-m int (K - 1) "
            "d ln r) underflows along the hopper, so sigma_rr is not representable; "
            "allowed: parameter sets with a smaller K at the outlet (b1, b2, a3) or a smaller r1"
        )
    # sigma = phi_s cum / G = phi_s r cum / (G r)
    return V2, case.A_of_phi(phi_grid), (phi_s * r) * cum / g_grid
