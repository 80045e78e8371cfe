"""Jenike's radial stress field: mass-flow limits, wall stresses, flow factors and outlets.

A cohesionless Mohr-Coulomb material (effective angle of internal friction ``delta``,
``k = sin delta``) flowing in a converging hopper (wall friction angle ``phi_w``,
half-angle ``alpha``) carries the radial stress field ``sigma_ij = rho_b g r s_ij(theta)``,
theta measured from the upward axis, compressive stress positive, with

.. math::  s_{rr} = s(1 + k\\cos2\\psi),\\quad s_{\\theta\\theta} = s(1 - k\\cos2\\psi),
           \\quad s_{r\\theta} = s k \\sin2\\psi

(``psi`` the angle from ``e_r`` to the major principal stress) and, in a cone, the
hoop stress the major one, ``s_phph = s (1 + k)`` (Haar-von Karman, passive). The
equilibrium equations (``n = 0`` wedge, ``n = 1`` cone)

.. math::  s_{r\\theta}' = -\\cos\\theta - (2+n)s_{rr} + s_{\\theta\\theta}
                          + n(s_{\\phi\\phi} - s_{r\\theta}\\cot\\theta)

           s_{\\theta\\theta}' = \\sin\\theta - (3+n)s_{r\\theta}
                                 - n(s_{\\theta\\theta} - s_{\\phi\\phi})\\cot\\theta

become a linear 2x2 system for ``(s', psi')``, singular only on a stress
characteristic (``cos 2 psi = k``). At the axis ``psi = 90 deg`` and ``s' = 0``; in the
cone the start is the regular series ``psi = 90 deg + a theta``, ``s = s0 + b theta^2``
with ``a = (1 + s0 - 5 k s0)/(4 k s0)`` and ``b = (1 + 8 a k s0 + 6 a^2 k s0)/(2 (1 + k))``.
At the wall, ``psi(alpha) = 90 deg + (phi_w + omega)/2`` with ``sin omega = sin phi_w /
sin delta`` (the passive root: the wall's shear on the material points up the wall,
``tau_w / sigma_w = tan phi_w``). ``s0 = s(0)`` follows by shooting.

In a cone the field exists up to a largest half-angle, the mass-flow limit. The
widely used closed form (Jenike 1961; as quoted by Nedderman 1992, ch. 7)

.. math::  \\theta_c = 90^\\circ - \\tfrac12\\arccos\\frac{1 - \\sin\\delta}{2\\sin\\delta}
           - \\tfrac12\\left[\\phi_w + \\arcsin\\frac{\\sin\\phi_w}{\\sin\\delta}\\right]

is the angle at which a branch with ``s0 -> 0`` appears (``psi(alpha; s0 -> 0) =
psi_w + theta_c - alpha``). ``psi(alpha; s0)`` is not monotone in ``s0``, so fields
exist a little beyond it, up to a fold of the root in ``s0`` (:func:`mass_flow_limit`);
between the two, two roots exist: :func:`field` returns the branch continuous from small
``alpha`` (the larger ``s0``) and reports the other. In a wedge the field exists for
every ``alpha`` tested, and this field gives no plane-flow limit.

References
----------
Jenike, A. W. (1961). Gravity flow of bulk solids. Bull. 108, Utah Engineering
Experiment Station, University of Utah.

Jenike, A. W. (1964). Storage and flow of solids. Bull. 123, Utah Engineering
Experiment Station, University of Utah.

Nedderman, R. M. (1992). Statics and Kinematics of Granular Materials, chs. 7 and 9.
Cambridge University Press. doi:10.1017/CBO9780511600043

Rhodes, M. (2008). Introduction to Particle Technology, 2nd ed., ch. 10. Wiley.
doi:10.1002/9780470727102
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from pathlib import Path

import numpy as np

from .. import _validate
from .._names import name
from ..errors import InputError, SolverError
from ..geometry import resolve as resolve_geometry
from . import _shooting

#: Start of the cone's integration off the axis [rad]: the series is exact to ~1e-18 there.
THETA0 = 1e-6
#: Shooting parameters s0 = s(0) scanned for the roots (log-spaced), in stacks of
#: _CHUNK. Below 1e-3, psi turns so fast off the axis that the members cost more than
#: all the others together; there F(alpha, s0) tends to theta_c - alpha anyway.
S0_SCAN = np.geomspace(1e-3, 30.0, 48)
_CHUNK = 12
#: Stacks up to this size are evaluated in floats, member by member.
_SCALAR_STACK = 4
#: The coarser scan that finds the maximum of psi(theta_c; s0) for the fold search.
FOLD_SCAN = np.geomspace(1e-5, 3.0, 24)
#: A member closer than this to a stress characteristic (|k - cos 2 psi|; at a wall it is
#: above 0.07 for phi_w up to delta - 0.1 deg) or with a mean stress below _S_FLOOR stops.
_FROZEN = 1e-3
_S_FLOOR = 1e-12
#: The narrowest hopper [deg] whose field is computed: below it s0 (~ alpha) falls under
#: the scan of the root search and the field overflows.
MIN_ALPHA_DEG = 0.1


def _angle(label: str, value, lo: float, hi: float, lo_open: bool = True) -> float:
    x = _validate.as_finite(label, value)
    if x.ndim:
        raise InputError(f"{label} must be one number; got {_validate._show(value)}")
    x = float(x)
    if (x <= lo if lo_open else x < lo) or x >= hi:
        bracket = "(" if lo_open else "["
        raise InputError(f"{label} must lie in {bracket}{lo:g}, {hi:g}) deg; got {value!r}")
    return x


def _check_inputs(delta_deg, phi_w_deg):
    delta = _angle(name("internal_friction_angle_deg"), delta_deg, 0.0, 90.0)
    phi_w = _validate.as_finite(name("wall_friction_angle_deg"), phi_w_deg)
    if phi_w.ndim or not 0.0 <= float(phi_w) < delta:
        raise InputError(
            f"{name('wall_friction_angle_deg')} must lie in [0, delta) = [0, {delta:g}) deg; "
            f"got {_validate._show(phi_w_deg)}"
        )
    return delta, float(phi_w)


@_validate.public
def closed_form_limit(delta_deg, phi_w_deg) -> float:
    """The closed-form cone mass-flow limit ``theta_c`` [deg] (see the module docstring).

    Examples
    --------
    >>> round(closed_form_limit(30.0, 19.0), 4)
    30.1863
    """
    delta, phi_w = _check_inputs(delta_deg, phi_w_deg)
    k = math.sin(math.radians(delta))
    omega = math.degrees(math.asin(math.sin(math.radians(phi_w)) / k))
    ratio = (1 - k) / (2 * k)
    if ratio > 1:  # delta < 19.47 deg: the arccos has no real value
        raise InputError(
            f"the closed-form limit needs (1 - sin delta)/(2 sin delta) <= 1, i.e. delta >= "
            f"19.47 deg; got delta = {delta:g} deg"
        )
    return 90.0 - 0.5 * math.degrees(math.acos(ratio)) - 0.5 * (phi_w + omega)


class _Problem:
    """The field equations for one (delta, phi_w, geometry)."""

    def __init__(self, delta: float, phi_w: float, geometry):
        self.delta, self.phi_w = delta, phi_w
        self.k = math.sin(math.radians(delta))
        self.n = 1 if geometry.m == 2 else 0
        omega = math.asin(math.sin(math.radians(phi_w)) / self.k)
        self.psi_w = math.pi / 2 + 0.5 * (math.radians(phi_w) + omega)

    def stresses(self, s, psi):
        k = self.k
        c2 = np.cos(2 * psi)
        return s * (1 + k * c2), s * (1 - k * c2), s * k * np.sin(2 * psi), s * (1 + k)

    def rhs(self, theta, y):
        if y.shape[1] <= _SCALAR_STACK:
            return self._rhs_floats(theta, y)
        k, n = self.k, self.n
        s, psi = y
        c2, s2 = np.cos(2 * psi), np.sin(2 * psi)
        srr, stt, srt = s * (1 + k * c2), s * (1 - k * c2), s * k * s2
        R1 = -math.cos(theta) - (2 + n) * srr + stt
        R2 = math.sin(theta) - (3 + n) * srt
        if n:
            cot = math.cos(theta) / math.sin(theta)
            # s_phph - s_thth = 2 s k cos^2 psi, written without the cancellation
            R1 = R1 + s * (1 + k) - srt * cot
            R2 = R2 + 2 * s * k * np.cos(psi) ** 2 * cot
        den = k - c2
        # a member that reaches a stress characteristic (den -> 0) or loses its mean
        # stress stops where it is, so that it cannot stall the members stacked with it;
        # :meth:`F` reports it as NaN
        ok = (den > _FROZEN) & (s > _S_FLOOR)  # den starts at k + 1 on the axis
        den = np.where(ok, den, 1.0)
        s_safe = np.where(ok, s, 1.0)
        ds = np.where(ok, (R1 * s2 - R2 * c2) / den, 0.0)
        dpsi = np.where(ok, (k * s2 * R2 - (1 - k * c2) * R1) / (2 * k * s_safe * den), 0.0)
        return np.array([ds, dpsi])

    def _rhs_floats(self, theta, y):
        """:meth:`rhs` member by member in floats: cheaper than numpy for a small stack."""
        k, n = self.k, self.n
        cos, sin = math.cos, math.sin
        ct, st = cos(theta), sin(theta)
        cot = ct / st if n else 0.0
        out = np.empty_like(y)
        for j in range(y.shape[1]):
            s, psi = y[0, j], y[1, j]
            c2, s2 = cos(2 * psi), sin(2 * psi)
            srr, stt, srt = s * (1 + k * c2), s * (1 - k * c2), s * k * s2
            R1 = -ct - (2 + n) * srr + stt
            R2 = st - (3 + n) * srt
            if n:
                cp = cos(psi)
                R1 += s * (1 + k) - srt * cot
                R2 += 2 * s * k * cp * cp * cot
            den = k - c2
            if den > _FROZEN and s > _S_FLOOR:
                out[0, j] = (R1 * s2 - R2 * c2) / den
                out[1, j] = (k * s2 * R2 - (1 - k * c2) * R1) / (2 * k * s * den)
            else:
                out[0, j] = out[1, j] = 0.0
        return out

    def start(self, s0):
        if not self.n:
            return 0.0, np.array([s0, np.full_like(s0, math.pi / 2)])
        k, t = self.k, THETA0
        a = (1 + s0 - 5 * k * s0) / (4 * k * s0)
        b = (1 + 8 * a * k * s0 + 6 * k * s0 * a * a) / (2 * (1 + k))
        return t, np.array([s0 + b * t * t, math.pi / 2 + a * t])

    # -------------------------------------------------------------- shooting
    def F(self, alpha: float, s0, rtol: float | None = None) -> np.ndarray:
        """``psi(alpha; s0) - psi_w`` for an array of s0 (NaN where no field reaches alpha)."""
        s0 = np.atleast_1d(np.asarray(s0, dtype=float))
        if s0.size > _CHUNK:
            parts = [self.F(alpha, s0[i : i + _CHUNK], rtol) for i in range(0, s0.size, _CHUNK)]
            return np.concatenate(parts)
        try:
            shot = _shooting.shoot(self.rhs, self.start, s0, alpha, rtol=rtol)
        except SolverError:
            if s0.size <= 3:  # members that run into a characteristic: no field
                return np.full(s0.size, np.nan)
            return np.concatenate([self.F(alpha, x, rtol) for x in np.array_split(s0, 2)])
        s, psi = shot.y
        reached = (self.k - np.cos(2 * psi) > 10 * _FROZEN) & (s > 2 * _S_FLOOR)
        return np.where(reached, psi - self.psi_w, np.nan)

    def roots(self, alpha: float):
        """Brackets ``(lo, hi)`` in s0 of the roots of F(alpha, .), largest s0 first (from a
        scan at a loose tolerance: signs only; :meth:`solve_root` works at the full one)."""
        F = self.F(alpha, S0_SCAN, rtol=1e-7)
        out = []
        for i in range(S0_SCAN.size - 1, 0, -1):
            a, b = F[i - 1], F[i]
            if np.isfinite(a) and np.isfinite(b) and np.sign(a) != np.sign(b):
                out.append((S0_SCAN[i - 1], S0_SCAN[i]))
        return out

    def solve_root(self, alpha: float, lo: float, hi: float) -> float:
        """Newton in s0 (derivatives from a central-difference stack), kept in [lo, hi]."""
        f_lo = self.F(alpha, lo)[0]
        s0 = math.sqrt(lo * hi)
        for _ in range(60):
            f, f1 = self._values(alpha, s0)
            if not np.isfinite(f):
                raise SolverError(f"the stress field failed at s0 = {s0:.6g}")
            if np.sign(f) == np.sign(f_lo):
                lo, f_lo = s0, f
            else:
                hi = s0
            step = -f / f1 if f1 != 0 else 0.0
            new = s0 + step
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            if abs(new - s0) <= 1e-13 * s0:
                return new
            s0 = new
        raise SolverError(f"the shooting on s0 did not converge at alpha = {math.degrees(alpha):g}")

    def _values(self, alpha: float, s0: float):
        vals = self.F(alpha, _shooting.stencil(s0))
        d1, _ = _shooting.differences(vals, s0)
        return vals[1], d1

    def s_wall(self, alpha: float, s0: float) -> float:
        return float(_shooting.shoot(self.rhs, self.start, np.array([s0]), alpha).y[0, 0])

    def _maximum(self, alpha: float, s0: float, lo: float, hi: float):
        """The largest ``F(alpha, s0)`` over s0 in [lo, hi] (Newton on dF/ds0, bisection on
        its sign as the safeguard): ``(s0, F, dF/dalpha)`` at the maximum."""
        for _ in range(60):
            # a loose tolerance while far off: the fold's Newton refines at the full one
            shot = _shooting.shoot(self.rhs, self.start, _shooting.stencil(s0), alpha, rtol=1e-8)
            vals = shot.y[1] - self.psi_w
            F_s, F_ss = _shooting.differences(vals, s0)
            if F_s > 0:
                lo = s0
            else:
                hi = s0
            new = s0 - F_s / F_ss if F_ss < 0 else 0.5 * (lo + hi)
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            # the maximum's value is quadratic in the error of s0: 1e-5 gives F to ~1e-10,
            # a start the fold's Newton converges from in two or three steps
            if abs(new - s0) <= 1e-5 * s0:
                return s0, float(vals[1]), float(shot.dy[1][1])
            s0 = new
        raise SolverError("the search for the largest psi(alpha) over s0 did not converge")

    def fold(self, guess=None):
        """The cone's existence limit: the largest alpha at which F(alpha, .) still has a
        root, where its maximum over s0 falls to 0 (F = dF/ds0 = 0). Start (unless a
        ``guess`` (alpha, s0) is given, e.g. the fold of a neighbouring phi_w): the
        maximum over s0 at the closed-form angle (where F > 0); then Newton on
        (alpha, s0) for F = F_s = 0, one central-difference stack per step."""
        if guess is None:
            guess = self._fold_start()
        x = np.array(guess, dtype=float)
        rtol = 1e-8  # until the steps are small; then the full tolerance
        for _ in range(30):
            alpha, s0 = x
            shot = _shooting.shoot(self.rhs, self.start, _shooting.stencil(s0), alpha, rtol=rtol)
            vals = shot.y[1] - self.psi_w
            if not np.isfinite(vals).all():
                raise SolverError("the stress field failed on the way to the mass-flow limit")
            F_s, F_ss = _shooting.differences(vals, s0)
            dpsi = shot.dy[1]
            F_sa, _ = _shooting.differences(dpsi, s0)
            J = np.array([[dpsi[1], F_s], [F_sa, F_ss]])
            try:
                step = np.linalg.solve(J, -np.array([vals[1], F_s]))
            except np.linalg.LinAlgError:  # a flat fold: phi_w close to delta
                raise SolverError(
                    "the search for the mass-flow limit met a singular step (phi_w close to delta)"
                ) from None
            if abs(step[1]) > 0.2 * s0:  # keep s0 near the maximum it started from
                step *= 0.2 * s0 / abs(step[1])
            x = x + step
            # alpha converges quadratically; s0 lies along the fold's flat direction, and
            # 1e-6 of it moves alpha by ~1e-12 rad
            converged = abs(step[0]) < 1e-11 and abs(step[1]) < 1e-6 * s0
            if converged and rtol is None:
                return float(x[0]), float(x[1])
            if abs(step[0]) < 1e-6:
                rtol = None
        raise SolverError("the search for the mass-flow limit (the fold in s0) did not converge")

    def _fold_start(self):
        alpha = math.radians(closed_form_limit(self.delta, self.phi_w))
        if alpha <= 0:
            raise InputError(
                f"phi_w = {self.phi_w:g} deg is too rough for mass flow in any cone with "
                f"delta = {self.delta:g} deg (the closed-form limit is {math.degrees(alpha):.3g} "
                "deg)"
            )
        grid = FOLD_SCAN[::-1]  # from large s0 down: the small ones are stiff, and costly
        F = np.full(grid.size, np.nan)
        for start in range(0, grid.size, _CHUNK // 2):
            part = slice(start, start + _CHUNK // 2)
            F[part] = self.F(alpha, grid[part], rtol=1e-6)  # only where the maximum lies
            i = int(np.nanargmax(F)) if np.isfinite(F).any() else -1
            filled = min(start + _CHUNK // 2, grid.size)
            if 0 <= i < filled - 1 and F[i] > 0 and F[i + 1] < F[i]:
                break  # a positive maximum with a lower value at the next smaller s0
        if i < 0 or not F[i] > 0:
            raise SolverError("no bump of psi(alpha; s0) found beyond the closed-form limit")
        lo, hi = grid[min(i + 1, grid.size - 1)], grid[max(i - 1, 0)]
        s0, G, G_a = self._maximum(alpha, grid[i], lo, hi)
        return alpha - G / G_a, s0

    def root_near(self, alpha: float, s0: float, s_min: float = 0.0) -> float:
        """Newton in s0 from ``s0`` (continuation from a neighbouring alpha), staying above
        ``s_min`` (the fold's s0, below which lies the other branch)."""
        for _ in range(30):
            f, f1 = self._values(alpha, s0)
            if not (np.isfinite(f) and np.isfinite(f1)) or f1 == 0:
                raise SolverError(f"continuation lost the field at alpha = {math.degrees(alpha):g}")
            new = s0 - f / f1
            if new <= s_min:
                new = 0.5 * (s0 + s_min)
            if abs(new - s0) <= 1e-12 * s0:
                return new
            s0 = new
        raise SolverError(f"the continuation did not converge at alpha = {math.degrees(alpha):g}")


# ------------------------------------------------------------------ results
@dataclass(frozen=True, repr=False)
class MassFlowLimit:
    """The cone's mass-flow limits [deg]: the existence limit of the field and the
    closed form ``theta_c``, with ``s0`` at the fold.

    Attributes
    ----------
    delta_deg, phi_w_deg : float
        Effective angle of internal friction and wall friction angle [deg].
    exact_deg : float
        The largest half-angle with a radial field (the fold of its root in ``s0``) [deg].
    closed_form_deg : float
        Jenike's closed form ``theta_c`` [deg].
    s_axis_at_limit : float
        ``s0 = s(0)`` at the fold, over ``rho_b g r`` [-].
    """

    delta_deg: float
    phi_w_deg: float
    exact_deg: float
    closed_form_deg: float
    s_axis_at_limit: float

    def __repr__(self) -> str:
        return (
            f"MassFlowLimit(delta={self.delta_deg:g}, phi_w={self.phi_w_deg:g}, "
            f"exact={self.exact_deg:.6f} deg, closed_form={self.closed_form_deg:.6f} deg)"
        )


@dataclass(frozen=True, repr=False)
class JenikeField:
    """Jenike's radial stress field for one hopper; stresses in units of ``rho_b g r``.

    Attributes
    ----------
    delta_deg, phi_w_deg, alpha_deg : float
        Effective angle of internal friction, wall friction angle and half-angle [deg].
    geometry : Cone or Wedge
        The hopper's shape.
    theta : ndarray
        Angle from the axis [rad], 0 to alpha.
    s, psi : ndarray
        Mean stress ``s`` and the angle of the major principal stress from ``e_r`` [rad].
    s_rr, s_thth, s_rth, s_phph : ndarray
        Stress components (``s_phph`` None for a wedge: plane strain leaves it open).
    s_axis, s_wall : float
        ``s(0)`` (found by shooting) and ``s(alpha)``.
    wall_normal_stress, wall_shear_stress : float
        ``s_thth(alpha)`` and the shear the wall carries, ``tan(phi_w)`` times it.
    other_s_axis : float or None
        ``s0`` of the second field between the closed form and the exact limit (cone).
    """

    delta_deg: float
    phi_w_deg: float
    alpha_deg: float
    geometry: object
    theta: np.ndarray
    s: np.ndarray
    psi: np.ndarray
    s_rr: np.ndarray
    s_thth: np.ndarray
    s_rth: np.ndarray
    s_phph: np.ndarray | None
    s_axis: float
    other_s_axis: float | None = None
    _sol: object = dataclass_field(default=None, compare=False)

    def __repr__(self) -> str:
        return (
            f"JenikeField({self.geometry.describe()}, delta={self.delta_deg:g}, "
            f"phi_w={self.phi_w_deg:g}, s_axis={self.s_axis:.6g}, s_wall={self.s_wall:.6g})"
        )

    @property
    def s_wall(self) -> float:
        """``s(alpha)``, the mean stress at the wall [-]."""
        return float(self.s[-1])

    @property
    def wall_normal_stress(self) -> float:
        """``s_thth(alpha)``, the wall's normal stress over ``rho_b g r`` [-]."""
        return float(self.s_thth[-1])

    @property
    def wall_shear_stress(self) -> float:
        """The shear the wall carries, ``tan(phi_w)`` times its normal stress [-]."""
        return float(-self.s_rth[-1])

    def at(self, theta):
        """``(s_rr, s_thth, s_rth, s_phph)`` at angles ``theta`` [rad] in [0, alpha]."""
        theta = np.asarray(theta, dtype=float)
        if self._sol is None:
            raise InputError("this field keeps no dense solution")
        y = self._sol(np.clip(theta, self._sol.t_min, self._sol.t_max))
        k = math.sin(math.radians(self.delta_deg))
        s, psi = y
        c2 = np.cos(2 * psi)
        sphph = s * (1 + k) if self.s_phph is not None else None
        return s * (1 + k * c2), s * (1 - k * c2), s * k * np.sin(2 * psi), sphph


@dataclass(frozen=True)
class FlowPattern:
    """Jenike's answer to "will this hopper discharge in mass flow?".

    Attributes
    ----------
    pattern : {'mass', 'funnel'} or None
        ``'mass'`` below the cone's exact mass-flow limit, ``'funnel'`` at or beyond it;
        None for a wedge (no plane-flow criterion is cited here).
    alpha_deg : float
        The hopper's half-angle from the vertical [deg].
    exact_deg : float or None
        The existence limit of the radial field [deg] (:func:`mass_flow_limit`); None for
        a wedge, and for a wall so rough that no cone gives mass flow.
    closed_form_deg : float or None
        Jenike's closed form ``theta_c`` [deg] (:func:`closed_form_limit`); None for a
        wedge.
    """

    pattern: str | None
    alpha_deg: float
    exact_deg: float | None
    closed_form_deg: float | None

    @property
    def beyond_limit_deg(self) -> float | None:
        """``alpha - exact`` [deg]: positive beyond the limit (funnel flow)."""
        return None if self.exact_deg is None else self.alpha_deg - self.exact_deg

    @property
    def beyond_closed_form_deg(self) -> float | None:
        """``alpha - theta_c`` [deg]: positive beyond the closed-form limit."""
        return None if self.closed_form_deg is None else self.alpha_deg - self.closed_form_deg

    @property
    def summary(self) -> str:
        """The verdict in one sentence, with the limits and the distance from them."""
        a, c = self.alpha_deg, self.closed_form_deg
        if self.pattern is None:
            return (
                "wedge: the radial stress field exists for every half-angle tested, so it "
                "gives no plane-flow mass-flow limit; none is reported (no criterion is cited "
                "here)"
            )
        if self.exact_deg is None:
            return (
                f"funnel flow: no cone gives mass flow with this wall (the closed-form limit "
                f"is {c:.4g} deg)"
            )
        side = "below" if self.pattern == "mass" else "beyond"
        text = (
            f"{self.pattern} flow: alpha = {a:g} deg is {abs(self.beyond_limit_deg):.4g} deg "
            f"{side} the mass-flow limit {self.exact_deg:.4g} deg (closed form {c:.4g} deg"
        )
        if self.pattern == "mass" and a >= c:
            text += f"; alpha is {a - c:.3g} deg beyond it: no design margin"
        return text + ")"


@_validate.public
def flow_pattern(delta_deg, phi_w_deg, alpha_deg, geometry="cone") -> FlowPattern:
    """Mass or funnel flow: the hopper's half-angle against the cone's mass-flow limit.

    A cone of half-angle ``alpha`` discharges in mass flow where Jenike's radial stress
    field exists, ``alpha`` below the exact limit of :func:`mass_flow_limit`; at or
    beyond it, in funnel flow (Jenike 1961, 1964). A wall so rough that the closed form
    ``theta_c`` is not positive gives funnel flow in every cone. A wedge's field exists at
    every half-angle tested, so it carries no plane-flow criterion: ``pattern`` is None.

    Parameters
    ----------
    delta_deg, phi_w_deg : float
        Effective angle of internal friction, in (0, 90), and wall friction angle, in
        [0, delta) [deg].
    alpha_deg : float
        Hopper half-angle from the vertical [deg], in (0, 90).
    geometry : 'cone', 'wedge', Cone or Wedge

    Returns
    -------
    FlowPattern

    Examples
    --------
    >>> v = flow_pattern(38.0, 19.3, 40.0)
    >>> v.pattern, round(v.exact_deg, 2), round(v.beyond_limit_deg, 2)
    ('funnel', 28.44, 11.56)
    """
    prob = _problem(delta_deg, phi_w_deg, geometry)
    alpha = _angle(name("half_angle_deg"), alpha_deg, 0.0, 90.0)
    if not prob.n:
        return FlowPattern(None, alpha, None, None)
    closed = closed_form_limit(prob.delta, prob.phi_w)
    if closed <= 0:
        return FlowPattern("funnel", alpha, None, closed)
    exact = mass_flow_limit(prob.delta, prob.phi_w).exact_deg
    return FlowPattern("mass" if alpha < exact else "funnel", alpha, exact, closed)


def _problem(delta_deg, phi_w_deg, geometry):
    delta, phi_w = _check_inputs(delta_deg, phi_w_deg)
    return _Problem(delta, phi_w, resolve_geometry(geometry))


@_validate.public
def mass_flow_limit(delta_deg, phi_w_deg) -> MassFlowLimit:
    """The steepest cone half-angle that still carries a radial (mass-flow) stress field.

    Returns both the existence limit of the field (the fold of its root in ``s0``,
    by Newton on ``F = dF/ds0 = 0``; converged to 1e-9 deg) and the closed form
    ``theta_c`` of Jenike (1961).

    Examples
    --------
    >>> lim = mass_flow_limit(30.0, 19.0)
    >>> round(lim.closed_form_deg, 3), round(lim.exact_deg, 3)
    (30.186, 31.307)
    """
    prob = _problem(delta_deg, phi_w_deg, "cone")
    alpha, s0 = prob.fold()
    theta_c = closed_form_limit(prob.delta, prob.phi_w)
    return MassFlowLimit(prob.delta, prob.phi_w, math.degrees(alpha), theta_c, s0)


@_validate.public
def field(delta_deg, phi_w_deg, alpha_deg, geometry="cone", n: int = 201) -> JenikeField:
    """Jenike's radial stress field for a cone or a wedge.

    Parameters
    ----------
    delta_deg : float
        Effective angle of internal friction [deg], in (0, 90).
    phi_w_deg : float
        Wall friction angle [deg], in [0, delta).
    alpha_deg : float
        Hopper half-angle from the vertical [deg], in (0, 90); for a cone, at most the
        mass-flow limit.
    geometry : 'cone', 'wedge', Cone or Wedge
    n : int
        Points of the profiles in theta.

    Returns
    -------
    JenikeField
    """
    prob = _problem(delta_deg, phi_w_deg, geometry)
    alpha_deg = _angle(name("half_angle_deg"), alpha_deg, 0.0, 90.0)
    if alpha_deg < MIN_ALPHA_DEG:
        raise InputError(
            f"{name('half_angle_deg')} must be at least {MIN_ALPHA_DEG:g} deg for Jenike's field "
            f"(its shooting from the axis resolves no narrower hopper); got {alpha_deg:g}"
        )
    geometry = resolve_geometry(resolve_geometry(geometry).name, alpha_deg)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 3 <= n <= 10**6:
        raise InputError(f"n (profile points) must be an integer in [3, 1e6]; got {n!r}")
    alpha = math.radians(alpha_deg)
    brackets = prob.roots(alpha)
    if prob.n and alpha > math.radians(closed_form_limit(prob.delta, prob.phi_w)):
        # the two-root window: the roots straddle the fold's s0, and close to the fold
        # they lie closer together than the scan's spacing
        brackets = _window_brackets(prob, alpha, geometry, alpha_deg)
    if not brackets:
        raise InputError(_no_field_message(prob, geometry, alpha_deg))
    s0 = prob.solve_root(alpha, *brackets[0])
    other = prob.solve_root(alpha, *brackets[1]) if len(brackets) > 1 else None
    shot = _shooting.shoot(prob.rhs, prob.start, np.array([s0]), alpha, dense=True)
    theta = np.linspace(0.0, alpha, n)
    y = shot.sol.sol(np.maximum(theta, shot.sol.t[0]))
    s, psi = y
    if prob.n:  # the axis values themselves (the integration starts at THETA0)
        s[0], psi[0] = s0, math.pi / 2
    srr, stt, srt, spp = prob.stresses(s, psi)
    return JenikeField(
        prob.delta,
        prob.phi_w,
        alpha_deg,
        geometry,
        theta,
        s,
        psi,
        srr,
        stt,
        srt,
        spp if prob.n else None,
        s0,
        other,
        _sol=shot.sol.sol,
    )


def _window_brackets(prob, alpha: float, geometry, alpha_deg):
    """Brackets of the default root (above the fold's s0) and of the other (below)."""
    try:
        alpha_f, s_f = prob.fold()
    except SolverError:
        return prob.roots(alpha)
    if alpha > alpha_f:
        return []
    F_f = prob.F(alpha, s_f)[0]
    if not F_f > 0:  # at the fold itself, to the integration error
        return [(s_f * (1 - 1e-9), s_f * (1 + 1e-9))]
    above = S0_SCAN[S0_SCAN > s_f]
    below = S0_SCAN[S0_SCAN < s_f][::-1]
    out = []
    for side, key in ((above, "hi"), (below, "lo")):
        for x in side:
            if prob.F(alpha, x)[0] < 0:
                out.append((s_f, x) if key == "hi" else (x, s_f))
                break
    return out


def _no_field_message(prob, geometry, alpha_deg) -> str:
    if prob.n:
        try:
            fold = math.degrees(prob.fold()[0])
            limit = f"{fold:.4f} deg"
        except SolverError:
            fold, limit = None, "unknown"
        if fold is not None and alpha_deg < fold:
            return (
                f"no radial stress field found at alpha = {alpha_deg:g} deg, below the "
                f"mass-flow limit ({limit}) for delta = {prob.delta:g} deg, phi_w = "
                f"{prob.phi_w:g} deg: the shooting found no root at this half-angle"
            )
        return (
            f"alpha = {alpha_deg:g} deg lies beyond the mass-flow limit ({limit}) for "
            f"delta = {prob.delta:g} deg, phi_w = {prob.phi_w:g} deg: no mass-flow radial "
            "stress field exists there"
        )
    return (
        f"no radial stress field found for the wedge at alpha = {alpha_deg:g} deg "
        f"(delta = {prob.delta:g} deg, phi_w = {prob.phi_w:g} deg)"
    )


# ---------------------------------------------------------------- charts
def mass_flow_limits(delta_deg, phi_w_deg):
    """Exact and closed-form cone limits [deg] over an array of wall friction angles
    (ascending), by continuation of the fold from one phi_w to the next. Entries where
    no cone gives mass flow are NaN."""
    phi_w = np.atleast_1d(np.asarray(phi_w_deg, dtype=float))
    exact = np.full(phi_w.size, np.nan)
    closed = np.full(phi_w.size, np.nan)
    guess = None
    for i, w in enumerate(phi_w):
        prob = _problem(delta_deg, w, "cone")
        closed[i] = closed_form_limit(prob.delta, prob.phi_w)
        if closed[i] <= 0:
            continue
        try:
            guess = prob.fold(guess)
        except SolverError:
            try:
                guess = prob.fold()
            except SolverError:  # left as NaN: a chart shows the gap
                guess = None
                continue
        exact[i] = math.degrees(guess[0])
    return exact, closed


def flow_factor_table(delta_deg, alpha_deg, phi_w_deg, H=None):
    """Jenike's flow factor of a cone over a grid: ``ff[i, j]`` at ``phi_w_deg[i]`` and
    ``alpha_deg[j]`` (ascending), NaN beyond the mass-flow limit; also the limits.

    Each phi_w row follows the default branch in alpha by Newton continuation from the
    previous alpha (one full scan in s0 at the first), above the fold's s0 inside the
    two-root window."""
    alpha = np.atleast_1d(np.asarray(alpha_deg, dtype=float))
    phi_w = np.atleast_1d(np.asarray(phi_w_deg, dtype=float))
    if (np.diff(alpha) <= 0).any():
        raise InputError("alpha values of a flow-factor table must increase")
    exact, closed = mass_flow_limits(delta_deg, phi_w)
    ff = np.full((phi_w.size, alpha.size), np.nan)
    for i, w in enumerate(phi_w):
        if not np.isfinite(exact[i]):
            continue
        prob = _problem(delta_deg, w, "cone")
        s0 = None
        for j, a_deg in enumerate(alpha):
            if a_deg >= exact[i]:
                break
            a = math.radians(a_deg)
            if s0 is None:
                brackets = prob.roots(a)
                if not brackets:
                    continue
                s0 = prob.solve_root(a, *brackets[0])
            else:
                s0 = prob.root_near(a, s0)
            Hj = H_cone(a_deg) if H is None else H
            k = prob.k
            ff[i, j] = (1 + k) * prob.s_wall(a, s0) * Hj / (2 * math.sin(a))
    return ff, exact, closed


# ---------------------------------------------------------------- design
def H_cone(alpha_deg) -> float:
    """Jenike's arching function for conical hoppers, approximated as ``H = 2 + alpha/60``
    (alpha in degrees; Jenike 1964, as used by Rhodes 2008, ch. 10)."""
    return 2.0 + float(alpha_deg) / 60.0


@_validate.public
def flow_factor(fld: JenikeField, H=None) -> float | None:
    """Jenike's flow factor ``ff = sigma_1(wall) / sigma_1'(arch)``,

    .. math::  ff = \\frac{(1 + \\sin\\delta)\\, s(\\alpha)\\, H(\\alpha)}{2\\sin\\alpha},

    with ``H`` from :func:`H_cone` for a cone; a wedge needs ``H`` given (Jenike's
    plane-flow H is a chart this library does not carry), else None.
    """
    if H is None:
        if not fld.geometry.axisymmetric:
            return None
        H = H_cone(fld.alpha_deg)
    H = float(_validate.positive("H (arching function)", H))
    k = math.sin(math.radians(fld.delta_deg))
    return (1 + k) * fld.s_wall * H / (2 * math.sin(math.radians(fld.alpha_deg)))


@dataclass(frozen=True)
class FlowFunction:
    """A flow function: unconfined yield strength ``sigma_c`` against the major
    consolidation stress ``sigma_1`` [Pa], a table (linear between points, extended
    along the end segments) or a line ``sigma_c = a sigma_1 + b``.

    Attributes
    ----------
    sigma1 : tuple of float
        Major consolidation stresses [Pa], increasing.
    sigma_c : tuple of float
        Unconfined yield strengths there [Pa].
    source : str
        A label of where it came from (``'table'``, or the line's equation).
    """

    sigma1: tuple[float, ...]
    sigma_c: tuple[float, ...]
    source: str = dataclass_field(default="table", compare=False)  # a label, not the data

    @classmethod
    def line(cls, a: float, b: float) -> FlowFunction:
        a = float(_validate.as_finite("flow function slope a", a))
        b = float(_validate.as_finite("flow function intercept b", b))
        if a < 0:
            raise InputError(f"flow function slope a must be >= 0; got {a:g}")
        if b < 0:  # a yield strength below zero, as a table's is refused
            raise InputError(
                f"flow function intercept b must be >= 0 Pa (the yield strength at no "
                f"consolidation); got {b:g}"
            )
        return cls((0.0, 1.0), (b, a + b), source=f"line sigma_c = {a:g} sigma_1 + {b:g}")

    @classmethod
    def table(cls, sigma1, sigma_c) -> FlowFunction:
        s1 = _validate.as_finite("flow function sigma1", sigma1)
        sc = _validate.as_finite("flow function sigma_c", sigma_c)
        if s1.ndim != 1 or s1.shape != sc.shape or s1.size < 2:
            raise InputError(
                "a flow function table needs sigma1 and sigma_c of equal length, at least 2"
            )
        if (s1 < 0).any() or (sc < 0).any():
            raise InputError("flow function stresses must be >= 0 Pa")
        if (np.diff(s1) <= 0).any():
            raise InputError("flow function sigma1 must increase strictly")
        if (np.diff(sc) < 0).any():
            raise InputError(
                "flow function sigma_c must not decrease with sigma1 (a non-monotone table)"
            )
        return cls(tuple(s1.tolist()), tuple(sc.tolist()))

    @classmethod
    def from_toml(cls, path) -> FlowFunction:
        """Read ``sigma1 = [...]`` and ``sigma_c = [...]`` [Pa], ``points = [[sigma1, sigma_c],
        ...]``, or ``a = ...`` and ``b = ...``."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"flow function file {str(p)!r} does not exist") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(
                f"flow function file {str(p)!r} cannot be read ({exc.__class__.__name__})"
            ) from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"flow function file {str(p)!r} is not valid TOML: {exc}") from None
        keys = set(data)
        if keys == {"sigma1", "sigma_c"}:
            return cls.table(data["sigma1"], data["sigma_c"])
        if keys == {"points"}:  # [[sigma1, sigma_c], ...]
            pts = data["points"]
            if not isinstance(pts, list) or not all(
                isinstance(q, list) and len(q) == 2 for q in pts
            ):
                raise InputError(
                    f"flow function file {str(p)!r}: points must be [[sigma1, sigma_c], ...]"
                )
            return cls.table([q[0] for q in pts], [q[1] for q in pts])
        if keys == {"a", "b"}:
            return cls.line(data["a"], data["b"])
        raise InputError(
            f"flow function file {str(p)!r} must hold sigma1 = [...] and sigma_c = [...], "
            "points = [[sigma1, sigma_c], ...], or a = ... and b = ... (sigma_c = a sigma1 + b); "
            f"got keys {sorted(keys)}"
        )

    def __call__(self, sigma1):
        x, y = np.array(self.sigma1), np.array(self.sigma_c)
        s = np.asarray(sigma1, dtype=float)
        out = np.interp(s, x, y)
        lo = (y[1] - y[0]) / (x[1] - x[0])
        hi = (y[-1] - y[-2]) / (x[-1] - x[-2])
        out = np.where(s < x[0], y[0] + lo * (s - x[0]), out)
        return np.where(s > x[-1], y[-1] + hi * (s - x[-1]), out)


@dataclass(frozen=True)
class Outlet:
    """The critical outlet of Jenike's arching criterion.

    Attributes
    ----------
    arches : bool
        Whether the material can arch at all.
    critical_stress : float or None
        ``sigma_c`` where it meets ``sigma_1 / ff`` [Pa] (None where it never does).
    B_min : float or None
        The smallest outlet (a cone's diameter) that does not arch [m]; 0 for a free-flowing
        material, None for one that arches over any outlet.
    note : str
        What the criterion found, in one sentence.
    """

    arches: bool
    critical_stress: float | None
    B_min: float | None
    note: str


@_validate.public
def critical_outlet(
    flow_function: FlowFunction, ff: float, density: float, H: float, g: float = 9.80665
) -> Outlet:
    """The minimum outlet against arching: where ``sigma_c(sigma_1) = sigma_1 / ff``,
    ``B_min = H sigma_crit / (rho_b g)`` (Jenike 1964)."""
    ff = float(_validate.positive("flow factor", ff))
    rho = float(_validate.positive("density (bulk density)", density, " kg/m^3"))
    H = float(_validate.positive("H (arching function)", H))
    g = float(_validate.positive("g", g, " m/s^2"))
    x = np.array(flow_function.sigma1)
    y = np.array(flow_function.sigma_c)
    # h(s1) = sigma_c(s1) - s1/ff is piecewise linear: check each piece, and the two
    # extensions beyond the ends
    knots = np.concatenate([[0.0], x[x > 0]])
    h = flow_function(knots) - knots / ff
    slope_end = (y[-1] - y[-2]) / (x[-1] - x[-2]) - 1 / ff
    if h[0] <= 0 and (h <= 0).all() and slope_end <= 0:
        return Outlet(
            False,
            None,
            0.0,
            "the material does not arch: its strength stays below "
            "the stress an arch needs at every consolidation (free flowing)",
        )
    for i in range(knots.size - 1):
        if h[i] > 0 >= h[i + 1]:
            s1 = knots[i] + (knots[i + 1] - knots[i]) * h[i] / (h[i] - h[i + 1])
            break
    else:
        if slope_end >= 0:
            return Outlet(
                True,
                None,
                None,
                "the flow function stays above sigma_1/ff at "
                "every consolidation: the material arches over any outlet",
            )
        s1 = knots[-1] + h[-1] / -slope_end
    crit = float(flow_function(s1))
    return Outlet(True, crit, H * crit / (rho * g), "critical point where sigma_c = sigma_1/ff")
