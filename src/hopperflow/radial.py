"""Radial (one-dimensional) flow in a conical hopper with the microstructural model.

Spec §2 (Sun & Sundaresan, arXiv:1207.1751). Along the flow, measured by
``s = ln(r1 / r)`` from the stress-free top ``s = 0`` down to the arch
``s = L = ln r1``, the fabric obeys the Riccati equation

.. math::  \\frac{dA_{rr}}{ds} = a A_{rr}^2 + b A_{rr} + c,
           \\quad a = 3c_3,\\ b = \\sqrt3 c_2,\\ c = 2c_1,\\quad A_{rr}(0) = 0,

solved in closed form around its stable root ``q``:
``A = q + w0 E / (1 - w0 a (1 - E)/lam)``, ``E = exp(-lam s)``,
``lam = sqrt(b^2 - 4ac)``, ``w0 = -q``. The stress ratio follows as
``mu_b = sqrt3 (eta - a3 A)`` (``a3 = 0`` without NSD),
``K = (1 + mu_b/3) / (1 - 2 mu_b/3)``, and ``K - 1`` integrates in closed form
too. The linear momentum equation with ``sigma(1) = sigma(r1) = 0`` then gives,
with the integrating factor ``G = exp(-2 int (K - 1) d ln r)``,

.. math::  \\hat V^2 = \\int_1^{r_1} G\\,d\\hat r \\Big/ \\int_1^{r_1} 2 G \\hat r^{-5} d\\hat r,

which :func:`flow_rate` evaluates by Gauss-Legendre panels laid on the fabric's
boundary layer plus an exact exponential tail, vectorised over cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _radial_core as _core
from . import _validate, hourglass
from .errors import InputError
from .material import MaterialParameters, resolve_parameters

#: Default top-surface radius ``r1 / r0``. The paper does not state it; it is
#: inferred from the published mu = 0.3 flow rates (see
#: :func:`hopperflow.reproduce.infer_r1`): V_hat = 1.550 without NSD alone gives
#: r1 = 10.09, V_hat = 1.867 with NSD alone gives r1 = 9.96; both are met within
#: their printed precision (+-0.002) for r1 in [9.85, 10.06], and 10 is the
#: round value inside.
R1_DEFAULT = 10.0

#: Model names accepted by :func:`solve` and :func:`flow_rate`.
MODELS = ("nsd", "no-nsd", "hgt")

SQRT3 = _core.SQRT3


@_validate.underflow_to_zero
def fabric_profile(r, r1=R1_DEFAULT, params: MaterialParameters | None = None, mu=None):
    """Closed-form fabric ``A_rr(r_hat)`` of the radial flow.

    Parameters
    ----------
    r : float or array_like
        Radius over the arch radius, ``1 <= r <= r1`` [-].
    r1 : float
        Top-surface radius over the arch radius [-], ``> 1``.
    params : MaterialParameters, optional
        Model constants; only ``c1, c2, c3`` matter. Defaults to those at ``mu``.
    mu : float, optional
        Friction coefficient, used when ``params`` is not given (the fabric
        constants do not depend on it).

    Examples
    --------
    >>> round(fabric_profile(1.0), 5)   # close to the stable root at the outlet
    -0.05135
    """
    r1 = hourglass._check_r1(r1)
    params = resolve_parameters(0.3 if mu is None else mu, params)
    r = _validate.positive("r", r)
    if (r > r1 * (1 + 1e-12)).any() or (r < 1 - 1e-12).any():
        raise InputError(f"r must lie in [1, r1] = [1, {float(np.max(r1)):g}]")
    case = _core.make_case(params, r1, nsd=True, check_stress=False)
    return _validate.maybe_scalar(case.A(np.log(r1 / r)))


def stress_ratio(A_rr, params: MaterialParameters, nsd: bool = True):
    """Bulk friction, stress ratio from the fabric of the radial flow.

    .. math::  \\eta = b_1 + \\sqrt3 b_2 A_{rr},\\quad
               \\mu_b = \\sqrt3(\\eta - a_3 A_{rr}),\\quad
               K = \\frac{1 + \\mu_b/3}{1 - 2\\mu_b/3}

    Returns
    -------
    eta, mu_b, K : ndarray
        Friction coefficient of the model, bulk friction, ``sigma_thth/sigma_rr``.
    """
    A = np.asarray(A_rr, dtype=float)
    eta = params.b1 + SQRT3 * params.b2 * A
    mu_b = SQRT3 * params.b1 + (3 * params.b2 - (SQRT3 * params.a3 if nsd else 0.0)) * A
    K = (3 + mu_b) / (3 - 2 * mu_b)
    return eta, mu_b, K


def internal_friction(K):
    """Internal friction of 2-D hopper DEM, ``f = (K - 1) / (2 sqrt(K))`` [-]."""
    return _validate.maybe_scalar(_friction_of_K(np.asarray(K, dtype=float)))


def _friction_of_K(K: np.ndarray) -> np.ndarray:
    return (K - 1) / (2 * np.sqrt(K))


def _hgt_K(params, r1, hgt_K, hgt_delta):
    """Constant K of the hour-glass theory and where it came from."""
    if hgt_K is not None and hgt_delta is not None:
        raise InputError("give at most one of hgt_K and hgt_delta")
    if hgt_K is not None:
        return hourglass.check_K(hgt_K), "given K"
    if hgt_delta is not None:
        return np.asarray(hourglass.K_from_friction_angle(hgt_delta)), "friction angle delta"
    return _mean_K(params, r1, True), "arithmetic mean over r of the NSD K profile"


def _check_model(model):
    return _validate.choice("model", model, MODELS)


@_validate.underflow_to_zero
def flow_rate(mu, model: str = "nsd", r1=R1_DEFAULT, params=None, hgt_K=None, hgt_delta=None):
    """Dimensionless discharge rate ``V_hat = V / sqrt(g r0**5)`` of the radial flow.

    Vectorised: ``mu``, ``r1`` (and array-valued ``params`` fields) broadcast
    together, with no Python loop over cases.

    Parameters
    ----------
    mu : float or array_like
        Particle friction coefficient [-], ``>= 0`` (fits valid on [0, 1]).
    model : {'nsd', 'no-nsd', 'hgt'}
        With normal-stress differences, without them, or the hour-glass theory.
    r1 : float or array_like
        Top-surface radius over the arch radius [-], ``> 1``. Default
        :data:`R1_DEFAULT`.
    params : MaterialParameters or mapping, optional
        Constants to use, or overrides of those at ``mu``.
    hgt_K, hgt_delta : float, optional
        For ``model='hgt'``: constant K, or internal friction angle [deg]. By
        default K is the arithmetic mean over ``r`` of the NSD profile.

    Returns
    -------
    V_hat : float or ndarray

    Notes
    -----
    The relative error against a 20-digit mpmath solution is at rounding level
    (below 1e-14) for ``mu`` in [0, 1] and ``r1`` in [1.5, 100], and stays there
    up to ``r1 = 1e6`` (checked), because the part of the domain where the fabric
    has relaxed is integrated exactly. The quadrature panels follow the fabric
    length ``1/lam`` and the growth rate ``2 K + 2`` of the integrands, so parameter
    overrides keep the accuracy too (a property test checks random c2, c3, b1, b2
    against DOP853 shooting at 1e-9). Where K is so large that ``exp`` over- or
    underflows along the hopper, a SolverError says so.

    Examples
    --------
    >>> round(flow_rate(0.3, "no-nsd"), 4), round(flow_rate(0.3, "nsd"), 4)
    (1.5494, 1.8678)
    """
    _check_model(model)
    r1 = hourglass._check_r1(r1)
    params = resolve_parameters(mu, params)
    if model == "hgt":
        K, _ = _hgt_K(params, r1, hgt_K, hgt_delta)
        return hourglass.hgt_flow_rate(K, r1)
    nsd = model == "nsd"
    V = np.sqrt(
        _core.by_blocks(
            lambda p, x: _core.flow_integrals(_core.make_case(p, x, nsd))[0], params, r1
        )
    )
    _validate.finite_result("V_hat", V)
    return _validate.maybe_scalar(V)


def _mean_K(params, r1, nsd: bool):
    return _core.by_blocks(
        lambda p, x: _core.flow_integrals(_core.make_case(p, x, nsd), True)[1],
        params,
        np.asarray(r1, dtype=float),
    )


@_validate.underflow_to_zero
def mean_K(mu, r1=R1_DEFAULT, params=None, model: str = "nsd"):
    """Arithmetic mean over ``r_hat`` in [1, r1] of the K profile (the paper's HGT K)."""
    _validate.choice("model", model, ("nsd", "no-nsd"))
    r1 = hourglass._check_r1(r1)
    params = resolve_parameters(mu, params)
    return _validate.maybe_scalar(_mean_K(params, r1, model == "nsd"))


# ------------------------------------------------------------------------ profiles
def _freeze(arr: np.ndarray) -> np.ndarray:
    """Make a freshly computed float array read-only (no copy)."""
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class RadialSolution:
    """Profiles of one radial solution, ordered by increasing ``r`` (outlet first).

    Attributes
    ----------
    model : str
        ``'nsd'``, ``'no-nsd'`` or ``'hgt'``.
    mu, r1, phi : float
        Friction coefficient, top radius ``r1/r0``, volume fraction used.
    V_hat : float
        Dimensionless flow rate ``V / sqrt(g r0**5)``.
    r : ndarray
        ``r / r0`` from 1 (arch) to ``r1`` (top).
    A_rr, eta : ndarray or None
        Fabric and model friction coefficient (None for HGT, which has no fabric).
    mu_b, K, f : ndarray
        Bulk friction, stress ratio ``sigma_thth/sigma_rr`` and 2-D internal friction.
    sigma_rr : ndarray
        Radial stress over ``rho g r0``.
    hgt_K : float or None
        The constant K of HGT, with ``hgt_K_source`` saying how it was chosen.
    """

    model: str
    mu: float
    r1: float
    phi: float
    V_hat: float
    r: np.ndarray
    A_rr: np.ndarray | None
    eta: np.ndarray | None
    mu_b: np.ndarray
    K: np.ndarray
    f: np.ndarray
    sigma_rr: np.ndarray
    params: MaterialParameters = field(repr=False)
    hgt_K: float | None = None
    hgt_K_source: str | None = None

    @property
    def K_top(self) -> float:
        return float(self.K[-1])

    @property
    def K_bottom(self) -> float:
        return float(self.K[0])

    @property
    def f_top(self) -> float:
        return float(self.f[-1])

    @property
    def f_bottom(self) -> float:
        return float(self.f[0])

    @property
    def A_rr_bottom(self) -> float | None:
        return None if self.A_rr is None else float(self.A_rr[0])

    def _peak(self):
        i = int(np.argmax(self.sigma_rr))
        if 0 < i < len(self.r) - 1:  # vertex of the parabola through the three points
            x, y = self.r[i - 1 : i + 2], self.sigma_rr[i - 1 : i + 2]
            c2, c1, c0 = np.polyfit(x - x[1], y, 2)
            if c2 < 0:
                dx = -c1 / (2 * c2)
                return float(x[1] + dx), float(c0 - c1 * c1 / (4 * c2))
        return float(self.r[i]), float(self.sigma_rr[i])

    @property
    def sigma_max(self) -> float:
        return self._peak()[1]

    @property
    def r_at_sigma_max(self) -> float:
        return self._peak()[0]

    def summary(self) -> dict:
        """Scalar results, as in ``hopperflow solve --json``."""
        out = {
            "V_hat": self.V_hat,
            "K_top": self.K_top,
            "K_bottom": self.K_bottom,
            "f_top": self.f_top,
            "f_bottom": self.f_bottom,
            "A_rr_bottom": self.A_rr_bottom,
            "sigma_max": self.sigma_max,
            "r_at_sigma_max": self.r_at_sigma_max,
        }
        if self.model == "hgt":
            out["K"] = self.hgt_K
            out["K_source"] = self.hgt_K_source
        return out


def _grid(r1: float, n: int) -> np.ndarray:
    if not isinstance(n, (int, np.integer)) or n < 3:
        raise InputError(f"n (profile points) must be an integer >= 3; got {n!r}")
    r = 1.0 + (r1 - 1.0) / (n - 1) * np.arange(n)  # linspace, without its overhead
    r[-1] = r1
    return r


@_validate.underflow_to_zero
def solve(
    mu,
    model: str = "nsd",
    r1=R1_DEFAULT,
    phi=None,
    params=None,
    hgt_K=None,
    hgt_delta=None,
    n: int = 401,
) -> RadialSolution:
    """Solve the radial conical-hopper flow for one case.

    Parameters
    ----------
    mu : float
        Particle friction coefficient [-], ``>= 0`` (fits valid on [0, 1]).
    model : {'nsd', 'no-nsd', 'hgt'}
        Microstructural model with or without normal-stress differences, or
        the hour-glass theory with constant K.
    r1 : float
        Top-surface radius over the arch radius [-], ``> 1``; default
        :data:`R1_DEFAULT` (inferred from the paper, see its note).
    phi : float, optional
        Solids volume fraction [-] in (0, 1); default ``phi_c(mu)``. It only
        scales ``sigma_rr``.
    params : MaterialParameters or mapping, optional
        Constants, or overrides of those at ``mu``.
    hgt_K, hgt_delta : float, optional
        HGT's constant K, or internal friction angle [deg] giving
        ``K = (1 + sin d)/(1 - sin d)``. Default: mean over ``r`` of the NSD K.
    n : int
        Number of profile points, uniform in ``r`` from 1 to ``r1``.

    Returns
    -------
    RadialSolution

    Examples
    --------
    >>> sol = solve(0.3, "nsd")
    >>> round(sol.V_hat, 3), round(sol.K_bottom, 1), round(sol.f_bottom, 3)
    (1.868, 1.8, 0.299)
    """
    _check_model(model)
    if (type(mu) is not float and np.ndim(mu)) or (type(r1) is not float and np.ndim(r1)):
        raise InputError(
            "solve takes one case: mu and r1 must be scalars (use flow_rate for arrays)"
        )
    r1v = float(hourglass._check_r1(r1))
    params = resolve_parameters(mu, params)
    if phi is None:
        phi = params.phi_c
    if not (type(phi) is float and 0 < phi < 1):  # else: the one-line error, or a float
        phi = float(_validate.in_open_interval("phi (solids volume fraction)", phi, 0, 1))
    r = _grid(r1v, n)
    common = {"mu": float(params.mu), "r1": r1v, "phi": phi, "r": _freeze(r), "params": params}
    if model == "hgt":
        K, source = _hgt_K(params, r1v, hgt_K, hgt_delta)
        K = float(K)
        V = float(hourglass.hgt_flow_rate(K, r1v))
        sig = hourglass.hgt_stress(r, K, r1v, phi, V)
        Ks = np.full_like(r, K)
        sol = RadialSolution(
            model=model,
            V_hat=V,
            A_rr=None,
            eta=None,
            mu_b=_freeze(np.full_like(r, 3 * (K - 1) / (2 * K + 1))),
            K=_freeze(Ks),
            f=_freeze(_friction_of_K(Ks)),
            sigma_rr=_freeze(sig),
            hgt_K=K,
            hgt_K_source=source,
            **common,
        )
    else:
        if hgt_K is not None or hgt_delta is not None:
            raise InputError(f"hgt_K and hgt_delta apply to model 'hgt' only, not {model!r}")
        nsd = model == "nsd"
        case = _core.make_case(params, r1v, nsd)
        V2, A, sigma = _core.solve_one(case, r, phi)
        eta, mu_b, K = stress_ratio(A, params, nsd)
        sol = RadialSolution(
            model=model,
            V_hat=math.sqrt(V2),
            A_rr=_freeze(A),
            eta=_freeze(eta),
            mu_b=_freeze(mu_b),
            K=_freeze(K),
            f=_freeze(_friction_of_K(K)),
            sigma_rr=_freeze(sigma),
            **common,
        )
    # f and mu_b follow from K by bounded formulas: checking V_hat, K and sigma suffices
    # (a NaN or inf anywhere makes the sum NaN or inf)
    _validate.finite_float(
        "V_hat, K or sigma_rr", sol.V_hat + np.add.reduce(sol.K) + np.add.reduce(sol.sigma_rr)
    )
    return sol


@_validate.underflow_to_zero
def end_values(mu, model: str = "nsd", r1=R1_DEFAULT, params=None, hgt_K=None, hgt_delta=None):
    """``V_hat`` and the stress ratio at the top and at the outlet, vectorised.

    The scalar results of :func:`solve` that a parameter sweep reports, for
    arrays of ``mu`` and ``r1`` (broadcast together) without profiles.

    Returns
    -------
    dict
        ``V_hat``, ``K_top``, ``K_bottom``, ``f_top``, ``f_bottom`` (arrays or floats).

    Examples
    --------
    >>> ends = end_values([0.1, 0.3], "no-nsd")
    >>> [round(float(k), 3) for k in ends["K_bottom"]]
    [1.616, 2.108]
    """
    _check_model(model)
    r1 = hourglass._check_r1(r1)
    params = resolve_parameters(mu, params)
    if model == "hgt":
        K, _ = _hgt_K(params, r1, hgt_K, hgt_delta)
        V = np.asarray(hourglass.hgt_flow_rate(K, r1))
        K_top = K_bottom = np.broadcast_to(K, V.shape)
    else:
        if hgt_K is not None or hgt_delta is not None:
            raise InputError(f"hgt_K and hgt_delta apply to model 'hgt' only, not {model!r}")
        nsd = model == "nsd"
        V = np.asarray(flow_rate(mu, model, r1=r1, params=params))
        case = _core.make_case(params, r1, nsd)
        K_top = np.broadcast_to(case.K(np.zeros_like(case.L)), V.shape)
        K_bottom = np.broadcast_to(case.K(case.L), V.shape)
    out = {
        "V_hat": V,
        "K_top": K_top,
        "K_bottom": K_bottom,
        "f_top": internal_friction(K_top),
        "f_bottom": internal_friction(K_bottom),
    }
    for name, value in out.items():
        _validate.finite_result(name, value)
    return {k: _validate.maybe_scalar(np.array(v)) for k, v in out.items()}
