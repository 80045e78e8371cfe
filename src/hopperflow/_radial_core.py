"""Closed-form machinery behind :mod:`hopperflow.radial` (internal).

Along the flow, ``s = ln(r1/r)`` runs from the top (0) to the arch (``L = ln r1``).
The fabric obeys ``dA/ds = a A^2 + b A + c`` with ``a = 3 c3, b = sqrt3 c2, c = 2 c1``,
``A(0) = 0``; around its stable root ``q`` (rate ``lam = sqrt(b^2 - 4ac)``),

    A(s) = q + w0 E / (1 - w0 a phi),   E = exp(-lam s),  phi = (1 - E)/lam,  w0 = -q.

With ``mu_b = m0 + m1 A`` the stress ratio is ``K - 1 = k_inf + (nu/beta_inf) E/Q``
(``Q = (1 - 2 mu_b/3)(1 - w0 a phi)``), whose integral ``J(s)`` is closed-form too.

A :class:`Case` holds the per-case constants as Python floats (one case: the fast
path) or as arrays that broadcast together (many cases).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import hourglass
from .errors import InputError
from .material import PARAMETER_NAMES, MaterialParameters

SQRT3 = math.sqrt(3.0)

# Panel breaks in units of the fabric length 1/lam; past 40/lam, exp(-lam s) < 5e-18
# and the integrands are exact exponentials, integrated in closed form.
_BREAKS = np.array([0.5, 2.0, 6.0, 15.0, 40.0])
# 12 nodes per panel reach machine precision against a 20-digit mpmath solution.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
# Gauss-Legendre rule for each cell of a profile grid (cells are far finer than the
# fabric length, so 4 points integrate them to rounding).
_GL_CELL_X, _GL_CELL_W = np.polynomial.legendre.leggauss(4)
# Longest profile cell in s integrated as one; the integrand varies like exp(8 s) at most.
_MAX_CELL = 0.05
# Cases are evaluated in blocks: node arrays of a block stay in cache, and fresh
# allocations of large temporaries (page faults) would cost more than the arithmetic.
BLOCK = 1024

_NO_FIXED_POINT = (
    "fabric constants give c2^2 < 8 c1 c3: the fabric equation has no real "
    "fixed point; choose c1, c2, c3 with c2^2 >= 8 c1 c3"
)
_DIVERGES = (
    "fabric constants make A_rr diverge inside the hopper (the top value A_rr = 0 "
    "lies beyond the unstable fixed point); change c1, c2, c3"
)


def _roots_scalar(a: float, b: float, c: float):
    disc = b * b - 4 * a * c
    if disc < 0 or (a == 0 and b == 0 and c != 0):
        raise InputError(_NO_FIXED_POINT)
    root = math.sqrt(disc)
    if a == 0 and b == 0:
        q = 0.0
    elif b < 0:
        q = 2 * c / (root - b)  # cancellation-free form of (-b - root) / 2a
    else:
        q = (-b - root) / (2 * a) if a != 0 else -c / b
    return q, (root if a != 0 else -b)


def _roots_array(a, b, c):
    disc = b * b - 4 * a * c
    if (disc < 0).any() or ((a == 0) & (b == 0) & (c != 0)).any():
        raise InputError(_NO_FIXED_POINT)
    root = np.sqrt(disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        q_neg_b = 2 * c / (root - b)
        q_pos_b = np.where(a != 0, (-b - root) / (2 * a), -c / b)
    q = np.where((a == 0) & (b == 0), 0.0, np.where(b < 0, q_neg_b, q_pos_b))
    return q, np.where(a != 0, root, -b)


class Case:
    """Constants of one or many radial cases, and the profiles as functions of s."""

    def __init__(self, a, lam, q, L, m0, m1, lam_positive: bool = True):
        self.a, self.lam, self.q, self.L, self.m0, self.m1 = a, lam, q, L, m0, m1
        self.lam_positive = lam_positive
        self.w0 = -q
        self.wa = self.w0 * a
        self.mu_inf = m0 + m1 * q
        self.beta_inf = 1 - 2 * self.mu_inf / 3
        self.k_inf = self.mu_inf / self.beta_inf
        self.nu = m1 * self.w0
        self.Q0 = self.beta_inf - 2 * self.nu / 3  # = 1 - 2 mu_b/3 at the top, > 0
        self.kappa = self.beta_inf * self.wa - 2 * self.nu * lam / 3
        if isinstance(self.kappa, float):
            self.kappa_regular = abs(self.kappa) >= 1e-12
        else:
            self.kappa_regular = bool((np.abs(self.kappa) >= 1e-12).all())
        if self.kappa_regular:
            self.c_log = self.nu / (self.beta_inf * self.kappa)

    def expand(self) -> Case:
        """The same cases with a trailing axis, to evaluate at nodes ``(..., n)``."""
        if isinstance(self.L, float):
            return self
        f = (np.asarray(v)[..., None] for v in (self.a, self.lam, self.q, self.L, self.m0, self.m1))
        return Case(*f, lam_positive=self.lam_positive)

    def E_phi(self, s):
        """``E = exp(-lam s)`` and ``phi = (1 - E)/lam``, which tends to ``s`` as lam -> 0."""
        x = self.lam * s
        E = np.exp(-x)
        if self.lam_positive:
            return E, -np.expm1(-x) / self.lam
        lam_safe = np.where(self.lam == 0, 1.0, self.lam)
        return E, np.where(self.lam == 0, s, -np.expm1(-x) / lam_safe)

    def A(self, s):
        E, phi = self.E_phi(s)
        return self.q + self.w0 * E / (1 - self.wa * phi)

    def K(self, s):
        mu_b = self.m0 + self.m1 * self.A(s)
        return (1 + mu_b / 3) / (1 - 2 * mu_b / 3)

    def J(self, s):
        """``J(s) = int_0^s (K - 1) ds'`` in closed form.

        With ``Q = (1 - 2 mu_b/3)(1 - w0 a phi)``, ``Q(0) - Q(s) = kappa phi`` for a
        constant ``kappa``, so ``J = k_inf s + nu/(beta_inf kappa) ln(Q(0)/Q(s))``,
        whose ``kappa -> 0`` limit is ``k_inf s + nu phi / (beta_inf Q(0))``.
        """
        E, phi = self.E_phi(s)
        Q = self.beta_inf * (1 - self.wa * phi) - (2 * self.nu / 3) * E
        if self.kappa_regular:
            return self.k_inf * s + self.c_log * np.log(self.Q0 / Q)
        small = np.abs(self.kappa) < 1e-12
        kappa = np.where(small, 1.0, self.kappa)
        log_term = self.nu / (self.beta_inf * kappa) * np.log(self.Q0 / Q)
        return self.k_inf * s + np.where(small, self.nu * phi / (self.beta_inf * self.Q0), log_term)

    def A_and_J(self, s):
        """``A(s)`` and ``J(s)`` from one evaluation of the exponentials."""
        if not self.kappa_regular:
            return self.A(s), self.J(s)
        E, phi = self.E_phi(s)
        den = 1 - self.wa * phi
        Q = self.beta_inf * den - (2 * self.nu / 3) * E
        return self.q + self.w0 * E / den, self.k_inf * s + self.c_log * np.log(self.Q0 / Q)


def _is_scalar(*values) -> bool:
    return all(isinstance(v, float) for v in values)


def make_case(params: MaterialParameters, r1, nsd: bool, check_stress: bool = True) -> Case:
    """Build and check the constants; refuse parameter sets the solution cannot take."""
    c1, c2, c3 = params.c1, params.c2, params.c3
    b1, b2, a3 = params.b1, params.b2, params.a3 if nsd else 0.0
    if isinstance(r1, np.ndarray) and r1.ndim == 0:
        r1 = float(r1)
    if _is_scalar(c1, c2, c3, b1, b2, a3, r1):
        a, b, c = 3 * c3, SQRT3 * c2, 2 * c1
        q, lam = _roots_scalar(a, b, c)
        L = math.log(r1)
        phi_L = -math.expm1(-lam * L) / lam if lam != 0 else L
        if 1 + q * a * phi_L <= 0:
            raise InputError(_DIVERGES)
        m0, m1 = SQRT3 * b1, 3 * b2 - SQRT3 * a3
        case = Case(a, lam, q, L, m0, m1, lam_positive=lam > 0)
        E_L = math.exp(-lam * L)
        mb_ends = (m0, m0 + m1 * (q - q * E_L / (1 + q * a * phi_L)))
    else:
        arrs = np.broadcast_arrays(
            *(np.asarray(v, dtype=float) for v in (c1, c2, c3, b1, b2, a3, r1))
        )
        c1, c2, c3, b1, b2, a3, r1 = arrs
        a, b, c = 3 * c3, SQRT3 * c2, 2 * c1
        q, lam = _roots_array(a, b, c)
        case = Case(
            a,
            lam,
            q,
            np.log(r1),
            SQRT3 * b1,
            3 * b2 - SQRT3 * a3,
            lam_positive=bool((lam > 0).all()),
        )
        _, phi_L = case.E_phi(case.L)
        if (1 - case.wa * phi_L <= 0).any():
            raise InputError(_DIVERGES)
        mb_ends = (case.m0, case.m0 + case.m1 * case.A(case.L))
    if check_stress:
        # mu_b is linear in A and A is monotone in s: its extremes are at the two ends
        for where, mb in zip(("top", "outlet"), mb_ends, strict=True):
            if isinstance(mb, float) and -3 < mb < 1.5:
                continue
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
    return case


def _panels(case: Case):
    """Gauss-Legendre nodes and weights in s over the fabric boundary layer, and ``sb``,
    where the exact exponential tail starts. Nodes have shape ``case_shape + (P*n,)``."""
    lam, L = np.asarray(case.lam)[..., None], np.asarray(case.L)[..., None]
    if case.lam_positive:
        breaks = np.minimum(_BREAKS / lam, L)
    else:
        with np.errstate(divide="ignore"):
            scale = np.where(lam > 0, 1.0 / np.where(lam > 0, lam, 1.0), np.inf)
        breaks = np.minimum(_BREAKS * scale, L)
    edges = np.concatenate([np.zeros_like(breaks[..., :1]), breaks], axis=-1)
    lo, hi = edges[..., :-1, None], edges[..., 1:, None]
    half = 0.5 * (hi - lo)
    s = (lo + hi) / 2 + half * _GL_X
    w = half * _GL_W
    shape = (*s.shape[:-2], -1)
    return s.reshape(shape), w.reshape(shape), edges[..., -1]


def _flow_sums(case: Case, s, w, sb, J, JL, Jsb):
    """``N = int G dr`` and ``D = int 2 G r^-5 dr`` (up to a common factor) from ``J`` at
    the panel nodes, plus the exact tail; also ``1/r`` at the nodes."""
    L = case.L
    Ls = np.asarray(L)[..., None]
    eg = np.exp(2 * (J - np.asarray(JL)[..., None]))
    u = np.exp(s - Ls)  # 1/r at the nodes
    N = np.add.reduce(w * eg / u, axis=-1)
    D = 2 * np.add.reduce(w * eg * u**4, axis=-1)
    # Past sb the fabric sits at its fixed point: J = J(sb) + k_inf (s - sb) exactly.
    T = L - sb
    gb = 2 * (Jsb - JL)
    N = N + np.exp(gb + T) * hourglass.expm1_ratio(2 * case.k_inf - 1, T)
    D = D + 2 * np.exp(gb - 4 * T) * hourglass.expm1_ratio(2 * case.k_inf + 4, T)
    return N, D, u


def flow_integrals(case: Case, mean_K: bool = False):
    """``V^2`` and, with ``mean_K``, the mean of K over r in [1, r1]."""
    s, w, sb = _panels(case)
    at_nodes = case.expand()
    Ls = np.asarray(case.L)[..., None]
    J = at_nodes.J(np.concatenate([s, Ls, sb[..., None]], axis=-1))  # one pass: nodes, L, sb
    N, D, u = _flow_sums(case, s, w, sb, J[..., :-2], J[..., -2], J[..., -1])
    if not mean_K:
        return N / D, None
    T = case.L - sb
    Kint = np.add.reduce(w * at_nodes.K(s) / u, axis=-1) + (1 + case.k_inf) * np.expm1(T)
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


def _cells(s: np.ndarray):
    """4-point Gauss-Legendre nodes on the cells of a descending grid ``s``.

    Cells longer than ``_MAX_CELL`` (coarse grids, large r1) are split into equal
    sub-cells, so the accuracy does not depend on the output grid. Returns the nodes
    (flat), the half-widths of the (sub-)cells and the first sub-cell of each cell
    (None when nothing was split).
    """
    lo, hi = s[1:], s[:-1]  # cell i is [s_{i+1}, s_i]
    width = hi - lo
    split = None
    if width.max() > _MAX_CELL:
        m = np.ceil(width / _MAX_CELL).astype(int)
        split = np.concatenate([[0], np.cumsum(m)[:-1]])
        cell = np.repeat(np.arange(width.size), m)
        k = np.arange(cell.size) - split[cell]
        width = (width / m)[cell]
        lo = lo[cell] + k * width
    half = 0.5 * width
    return ((lo + half)[:, None] + half[:, None] * _GL_CELL_X).ravel(), half, split


def solve_one(case: Case, r: np.ndarray, phi: float):
    """One case in one pass: ``V^2``, the fabric ``A(r)`` and ``sigma(r)``.

    ``sigma(r) = phi/G(r) int_1^r G (2 V^2 r'^-5 - 1) dr'`` is integrated over the grid
    cells (see :func:`_cells`); ``A`` and ``J`` at the panel nodes, the cell nodes and
    the grid come from one evaluation of the exponentials.
    """
    L = case.L
    s_p, w_p, sb = _panels(case)
    s = L - np.log(r)  # descending from L (arch) to 0 (top)
    nodes, half, split = _cells(s)
    n_p, n_c = s_p.size, nodes.size
    A, J = case.A_and_J(np.concatenate([s_p, [L, float(sb)], nodes, s]))
    JL, Js = J[n_p], J[n_p + 2 + n_c :]
    N, D, _ = _flow_sums(case, s_p, w_p, sb, J[:n_p], JL, J[n_p + 1])
    V2 = float(N / D)
    u = np.exp(nodes - L).reshape(-1, _GL_CELL_X.size)
    Jn = J[n_p + 2 : n_p + 2 + n_c].reshape(u.shape)
    integrand = np.exp(2 * (Jn - JL)) * (2 * V2 * u**4 - 1 / u)
    cells = half * (integrand @ _GL_CELL_W)
    if split is not None:
        cells = np.add.reduceat(cells, split)
    # accumulated from the arch and, since the whole integral vanishes, from the top; each
    # point takes the sum with less magnitude behind it, so the top value is exact too
    cum = np.empty(s.size)
    cum[0] = 0.0
    np.cumsum(cells, out=cum[1:])
    total = cum[-1]
    mag = np.empty(s.size)
    mag[0] = 0.0
    np.cumsum(np.abs(cells), out=mag[1:])
    cum[mag > 0.5 * mag[-1]] -= total  # = -(sum of the cells above)
    return V2, A[n_p + 2 + n_c :], phi * np.exp(2 * (JL - Js)) * cum
