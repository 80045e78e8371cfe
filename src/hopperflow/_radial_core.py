"""Closed-form machinery behind :mod:`hopperflow.radial` (internal).

Along the flow, ``s = ln(r1/r)`` runs from the top (0) to the arch (``L = ln r1``).
The fabric obeys ``dA/ds = a A^2 + b A + c`` with ``a = 3 c3, b = sqrt3 c2, c = 2 c1``,
``A(0) = 0``; it relaxes to its stable root ``q`` at the rate ``lam = sqrt(b^2 - 4ac)``:

    A(s) = c phi / (1 - wa phi),   phi = (1 - exp(-lam s))/lam,   wa = -a q = (b + lam)/2.

With ``mu_b = m0 + m1 A`` the integral ``J(s)`` of ``K - 1`` is closed-form too (see
:class:`Case`).
``V^2`` is a ratio of two integrals of ``G = exp(2 (J - J(L)))`` (Gauss-Legendre panels
over the boundary layer plus an exact tail); ``sigma`` is the running integral of the
same integrand on the output grid (Gauss-Lobatto cells).

A :class:`Case` holds the per-case constants as Python floats (one case: the fast
path) or as arrays that broadcast together (many cases).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import hourglass
from .errors import InputError, SolverError
from .material import PARAMETER_NAMES, MaterialParameters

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
    (``A(0) = 0``, ``dA/ds(0) = c``, ``A -> q``). ``mu_b = m0 + m1 A`` makes
    ``K - 1 = mu_b / (1 - 2 mu_b/3) = N(phi) / P(phi)`` with ``P = Q0 - kappa phi``
    (``Q0 = 1 - 2 m0/3``), and as ``ds = dphi / (1 - lam phi)``, partial fractions give

        J(s) = int_0^s (K - 1) ds' = k_inf s + c_J log1p(-kappa phi / Q0),

    ``k_inf`` the value at the fixed point; as kappa -> 0 the log term tends to
    ``c_lin phi``. No constant here grows without bound when the fixed point ``q`` does
    (weak fabric relaxation, ``b -> 0`` with ``a = 0``).
    """

    def __init__(self, a, lam, wa, c, L, m0, m1, lam_positive: bool = True):
        self.a, self.lam, self.wa, self.c, self.L = a, lam, wa, c, L
        self.m0, self.m1 = m0, m1
        self.lam_positive = lam_positive
        self.has_stress = False

    def set_stress(self, rate) -> Case:
        """The constants of K and J, once ``mu_b`` is known to stay in (-3, 3/2).

        ``rate`` is the growth rate in s of the integrands G r and G r^-4,
        ``2 K_max + 2`` (at least 3), from the K at the two ends (K is monotone).
        """
        m0, m1, c, wa, lam = self.m0, self.m1, self.c, self.wa, self.lam
        self.rate = rate
        self.has_stress = True
        self.Q0 = 1 - 2 * m0 / 3  # = 1 - 2 mu_b/3 at the top, > 0
        self.kappa = self.Q0 * wa + 2 * m1 * c / 3
        # N = m0 + (m1 c - m0 wa) phi = k_inf P + beta_J (1 - lam phi)
        self.k_inf = (m1 * c + m0 * (lam - wa)) / (lam * self.Q0 - self.kappa)
        beta_J = m0 - self.k_inf * self.Q0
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
        fields = (self.a, self.lam, self.wa, self.c, self.L, self.m0, self.m1)
        case = Case(*(np.asarray(v)[..., None] for v in fields), lam_positive=self.lam_positive)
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
        mu_b = self.m0 + self.m1 * self.A(s)
        return (3 + mu_b) / (3 - 2 * mu_b)

    def J(self, s):
        return self.J_of_phi(s, self.phi(s))


def make_case(params: MaterialParameters, r1, nsd: bool, check_stress: bool = True) -> Case:
    """Build and check the constants; refuse parameter sets the solution cannot take.

    With ``check_stress=False`` only the fabric is set up (K and J need mu_b checked)."""
    c1, c2, c3 = params.c1, params.c2, params.c3
    b1, b2, a3 = params.b1, params.b2, params.a3 if nsd else 0.0
    if isinstance(r1, np.ndarray) and r1.ndim == 0:
        r1 = float(r1)
    if params.is_scalar and isinstance(r1, float):
        a, b, c = 3 * c3, SQRT3 * c2, 2 * c1
        lam, wa = _roots_scalar(a, b, c)
        L = math.log(r1)
        phi_L = -math.expm1(-lam * L) / lam if abs(lam) >= _LAM_TINY else L
        if 1 - wa * phi_L <= 0:
            raise InputError(_DIVERGES)
        m0, m1 = SQRT3 * b1, 3 * b2 - SQRT3 * a3
        mb_ends = (m0, m0 + m1 * c * phi_L / (1 - wa * phi_L))
        case = Case(a, lam, wa, c, L, m0, m1, lam_positive=lam >= _LAM_TINY)
        if check_stress and -3 < min(mb_ends) and max(mb_ends) < 1.5:  # the usual case
            mb = max(mb_ends)
            return case.set_stress(max(2 * (3 + mb) / (3 - 2 * mb) + 2, 3.0))
    else:
        arrs = np.broadcast_arrays(
            *(np.asarray(v, dtype=float) for v in (c1, c2, c3, b1, b2, a3, r1))
        )
        c1, c2, c3, b1, b2, a3, r1 = arrs
        a, b, c = 3 * c3, SQRT3 * c2, 2 * c1
        lam, wa = _roots_array(a, b, c)
        L = np.log(r1)
        lam_positive = bool((lam >= _LAM_TINY).all())
        with np.errstate(divide="ignore", invalid="ignore"):
            phi_L = np.where(np.abs(lam) >= _LAM_TINY, -np.expm1(-lam * L) / lam, L)
        if (1 - wa * phi_L <= 0).any():
            raise InputError(_DIVERGES)
        m0, m1 = SQRT3 * b1, 3 * b2 - SQRT3 * a3
        mb_ends = (m0, m0 + m1 * c * phi_L / (1 - wa * phi_L))
        case = Case(a, lam, wa, c, L, m0, m1, lam_positive=lam_positive)
    if check_stress:
        # mu_b is linear in A and A is monotone in s: its extremes are at the two ends
        for where, mb in zip(("top", "outlet"), mb_ends, strict=True):
            if np.max(mb) >= 1.5:
                raise InputError(
                    f"the parameter set gives bulk friction mu_b = "
                    f"{float(np.max(mb)):.4g} >= 3/2 at the {where}, where K "
                    "diverges; allowed: mu_b < 3/2"
                )
            if np.min(mb) <= -3:
                raise InputError(
                    f"the parameter set gives bulk friction mu_b = "
                    f"{float(np.min(mb)):.4g} <= -3 at the {where}, where "
                    "K <= 0; allowed: mu_b > -3"
                )
        mb = np.maximum(*mb_ends)
        case.set_stress(np.maximum(2 * (3 + mb) / (3 - 2 * mb) + 2, 3.0))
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
    """``N = int G dr`` and ``D = int 2 G r^-5 dr`` (up to a common factor) from
    ``g_N = G r`` and ``g_D = G r^-4`` at the panel nodes, plus the exact tail."""
    if g_N.ndim == 1:  # one case
        N, D = float(w @ g_N), 2 * float(w @ g_D)
    else:
        N = np.add.reduce(w * g_N, axis=-1)
        D = 2 * np.add.reduce(w * g_D, axis=-1)
    # Past sb the fabric sits at its fixed point: J = J(sb) + k_inf (s - sb) exactly.
    T = case.L - sb
    gb = 2 * (Jsb - JL)
    exp = math.exp if isinstance(gb, float) else np.exp
    N = N + exp(gb + T) * hourglass.expm1_ratio(2 * case.k_inf - 1, T)
    D = D + 2 * exp(gb - 4 * T) * hourglass.expm1_ratio(2 * case.k_inf + 4, T)
    return N, D


def flow_integrals(case: Case, mean_K: bool = False):
    """``V^2`` and, with ``mean_K``, the mean of K over r in [1, r1]."""
    s, w, sb = _panels(case)
    at_nodes = case.expand()
    Ls = np.asarray(case.L)[..., None]
    sbs = np.asarray(sb)[..., None]
    J = at_nodes.J(np.concatenate([s, Ls, sbs], axis=-1))  # one pass: nodes, L, sb
    JL = J[..., -2:-1]
    t = 2 * (J[..., :-2] - JL)
    x = s - Ls  # = -ln r
    N, D = _flow_sums(case, w, sb, np.exp(t - x), np.exp(t + 4 * x), JL[..., 0], J[..., -1])
    if not mean_K:
        return N / D, None
    T = case.L - sb
    Kint = np.add.reduce(w * at_nodes.K(s) * np.exp(-x), axis=-1) + (1 + case.k_inf) * np.expm1(T)
    return N / D, Kint / np.expm1(case.L)


def by_blocks(func, params: MaterialParameters, r1):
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

    ``sigma(r) = phi_s/G(r) int_1^r G (2 V^2 r'^-5 - 1) dr'``, in s with
    ``G = exp(2 (J - J(L)))``, is integrated cell by cell with the 5-point Gauss-Lobatto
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
    # G r and G r^-4 at every node, the integrands of N, D and of sigma, with
    # ln G = 2 (J - J(L)) = 2 k_inf x + 2 (j - j(L)), j = J - k_inf s, x = s - L = -ln r
    phi = case.phi(nodes)
    j2 = case.J_rest(phi)
    j2 *= 2
    j2 -= j2[n_p]
    # (in place where a buffer is free: fewer fresh arrays keep the working set in cache)
    nodes -= L  # now x
    g_N = nodes * (2 * case.k_inf - 1)
    g_N += j2
    np.exp(g_N, out=g_N)
    g_D = nodes
    g_D *= 2 * case.k_inf + 4
    g_D += j2
    np.exp(g_D, out=g_D)
    N, D = _flow_sums(
        case, w_p, sb, g_N[:n_p], g_D[:n_p], 0.0, float(j2[n_p + 1]) / 2 + case.k_inf * (sb - L)
    )
    V2 = N / D
    f = g_D[n_p + 2 :]  # the sigma integrand 2 V^2 G r^-4 - G r, over g_D
    f *= 2 * V2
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
            f"the stress ratio reaches K = {(case.rate - 2) / 2:.4g}: G = exp(-2 int (K - 1) "
            "d ln r) underflows along the hopper, so sigma_rr is not representable; "
            "allowed: parameter sets with a smaller K at the outlet (b1, b2, a3) or a smaller r1"
        )
    # sigma = phi_s cum / G = phi_s r cum / (G r)
    return V2, case.A_of_phi(phi_grid), (phi_s * r) * cum / g_grid
