"""Smooth-walled radial hopper flow, cone or wedge: every model, one dispatcher.

Each model is one module with its own parameters and one entry of :data:`MODELS`
(the table that the command line, the plots, the sweep and the reproduction read).
:func:`solve`, :func:`flow_rate` and :func:`end_values` look the model up and pass
it the resolved material constants, the top radius, the geometry and the model's own
keyword options (for HGT: ``hgt_K`` or ``hgt_delta``); an option a model does not
take is refused.

Adding a model: write a module with ``flow_rate(params, r1, geometry, **options)``
(vectorised), ``profiles(params, r1, geometry, phi, r, **options)`` (a dict of
:class:`RadialSolution` fields) and ``end_values(params, r1, geometry, **options)``,
and add one :class:`RadialModel` to :data:`MODELS`.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .. import _validate
from .._names import Label
from ..errors import InputError, UnboundedFlowWarning
from ..geometry import DEFAULT as _DEFAULT_GEOMETRY
from ..geometry import resolve as _resolve_geometry
from ..materials.sun_sundaresan import SunSundaresanParameters, resolve_parameters
from . import hourglass, microstructure
from ._common import R1_DEFAULT, R1_MAX, check_r1
from .hourglass import K_from_friction_angle, hgt_flow_rate, hgt_stress
from .microstructure import fabric_profile, radial_stress, stress_ratio

SQRT3 = microstructure.SQRT3


@dataclass(frozen=True)
class RadialModel:
    """One entry of the model table: what a model is called, how it is drawn, and its
    three functions (see the module docstring).

    Attributes
    ----------
    name : str
        The model's key in :data:`MODELS`.
    label : str
        Its name in figure legends.
    color, linestyle : str
        How its curve is drawn.
    flow_rate : callable
        The dimensionless flow rate ``V_hat`` of the model.
    profiles : callable
        Its radial profiles (the :class:`RadialSolution`).
    end_values : callable
        Its values at the outlet and the top.
    options : tuple of str
        The keyword options the model takes beyond the common ones.
    references : tuple of str
        Citation keys (:mod:`hopperflow.citations`).
    description : str
        One line on what the model is.
    """

    name: str
    label: str
    color: str
    linestyle: str
    flow_rate: Callable = field(repr=False)
    profiles: Callable = field(repr=False)
    end_values: Callable = field(repr=False)
    options: tuple[str, ...] = ()
    references: tuple[str, ...] = ()
    description: str = ""

    @property
    def style(self) -> dict:
        """The matplotlib keywords of its curve (colour, line style, label)."""
        return {"color": self.color, "linestyle": self.linestyle, "label": self.label}


def _microstructure(nsd: bool):
    return {
        "flow_rate": functools.partial(microstructure.flow_rate, nsd=nsd),
        "profiles": functools.partial(microstructure.profiles, nsd=nsd),
        "end_values": functools.partial(microstructure.end_values, nsd=nsd),
        "options": ("top_fabric",),
        "references": ("sun_sundaresan_2011", "sun_sundaresan_2012"),
    }


#: The radial models, by name (Okabe-Ito colours; one colour and line style each).
MODELS = MappingProxyType(
    {
        "nsd": RadialModel(
            "nsd",
            "with NSD",
            "#0072B2",
            "-",
            **_microstructure(True),
            description="microstructural model with normal-stress differences",
        ),
        "no-nsd": RadialModel(
            "no-nsd",
            "without NSD",
            "#D55E00",
            "--",
            **_microstructure(False),
            description="microstructural model without normal-stress differences (a3 = a4 = 0)",
        ),
        "hgt": RadialModel(
            "hgt",
            "HGT",
            "#009E73",
            ":",
            flow_rate=hourglass.flow_rate,
            profiles=hourglass.profiles,
            end_values=hourglass.end_values,
            options=("hgt_K", "hgt_delta"),
            references=("savage_1965", "davidson_nedderman_1973", "sun_sundaresan_2012"),
            description="hour-glass theory (constant K)",
        ),
    }
)


def _model(name) -> RadialModel:
    entry = MODELS.get(name) if isinstance(name, str) else None
    if entry is None:
        _validate.choice("model", name, tuple(MODELS))
    return entry


def model_options(models, options: dict, label=str) -> dict:
    """The options given (None meaning "not given"); refuse any that none of ``models`` takes.

    ``label`` names an option in the message (the CLI passes its flag names).
    """
    given = {k: v for k, v in options.items() if v is not None}
    for key in given:
        if not any(key in MODELS[m].options for m in models):
            owners = [m for m in MODELS if key in MODELS[m].options]
            where = (
                "model " + ", ".join(repr(o) for o in owners) + " only" if owners else "no model"
            )
            raise InputError(
                f"{label(key)} applies to {where}, not {', '.join(repr(m) for m in models)}"
            )
    return given


def _options(model: RadialModel, options: dict) -> dict:
    return model_options([model.name], options) if options else options


def _warn_unbounded(K, geometry, r1, model=None) -> None:
    """Below K = (1 + m)/m the smooth walls cannot carry the weight: V_hat grows without
    bound with r1 (Savage 1965; the K = 3/2 cone, K = 2 wedge limit of HGT)."""
    limit = (1 + geometry.m) / geometry.m
    K = np.asarray(K)
    low = K < limit
    if not low.any():
        return
    if K.size == 1:
        where = f"K = {float(K.min()):.4g} < {limit:g}"
        case = f"here r1 = {float(np.max(r1)):g}"
    else:
        where = f"K down to {float(K.min()):.4g} < {limit:g}"
        case = f"{int(low.sum())} of {K.size} cases"
    which = "" if model is None else f" ({getattr(model, 'name', model)})"
    warnings.warn(
        f"{where} at the outlet of the smooth {geometry.name}{which}: the walls cannot carry the "
        f"weight, so V_hat grows without bound with r1 ({case})",
        UnboundedFlowWarning,
        stacklevel=4,  # the caller of solve or end_values, past their decorator
    )


@_validate.public
@_validate.underflow_to_zero
def flow_rate(mu, model: str = "nsd", r1=R1_DEFAULT, params=None, geometry=None, **options):
    """Dimensionless discharge rate ``V_hat = V / sqrt(g r0**(2m+1))`` of the radial flow.

    Vectorised: ``mu``, ``r1`` (and array-valued ``params`` fields) broadcast
    together, with no Python loop over cases.

    Parameters
    ----------
    mu : float or array_like
        Particle friction coefficient [-], ``>= 0`` (fits valid on [0, 1]).
    model : str
        A key of :data:`MODELS`: ``'nsd'``, ``'no-nsd'`` (microstructural model with or
        without normal-stress differences) or ``'hgt'`` (hour-glass theory).
    r1 : float or array_like
        Top-surface radius over the arch radius [-], ``> 1``. Default
        :data:`R1_DEFAULT`.
    params : SunSundaresanParameters or mapping, optional
        Constants to use, or overrides of those at ``mu``.
    geometry : Cone or Wedge, optional
        Default the 30-degree cone (``V_hat`` does not depend on the angle).
    **options
        The model's own options: ``hgt_K`` (constant K) or ``hgt_delta`` (internal
        friction angle [deg]) for ``'hgt'``, whose default K is the arithmetic mean over
        ``r`` of the NSD profile; ``top_fabric`` for the microstructural models.

    Returns
    -------
    V_hat : float or ndarray

    Notes
    -----
    The relative error against a 20-digit mpmath solution is at rounding level
    (below 1e-14) for ``mu`` in [0, 1] and ``r1`` in [1.5, 100], and stays there
    up to ``r1 = 1e6`` (checked), because the part of the domain where the fabric
    has relaxed is integrated exactly. The quadrature panels follow the fabric
    length ``1/lam`` and the growth rate ``m (K + 1)`` of the integrands, so parameter
    overrides keep the accuracy too (a property test checks random c2, c3, b1, b2
    against DOP853 shooting at 1e-9). Where K is so large that ``exp`` over- or
    underflows along the hopper, a SolverError says so.

    Examples
    --------
    >>> round(flow_rate(0.3, "no-nsd"), 4), round(flow_rate(0.3, "nsd"), 4)
    (1.5494, 1.8678)
    """
    entry = _model(model)
    geometry = _DEFAULT_GEOMETRY if geometry is None else _resolve_geometry(geometry)
    opts = _options(entry, options)
    r1 = check_r1(r1)
    params = resolve_parameters(mu, params)
    V = entry.flow_rate(params, r1, geometry, **opts)
    _validate.finite_result("V_hat", V)
    return _validate.maybe_scalar(V)


@_validate.public
@_validate.underflow_to_zero
def mean_K(mu, r1=R1_DEFAULT, params=None, model: str = "nsd", geometry=None):
    """Arithmetic mean over ``r_hat`` in [1, r1] of the K profile (the paper's HGT K)."""
    _validate.choice("model", model, ("nsd", "no-nsd"))
    geometry = _DEFAULT_GEOMETRY if geometry is None else _resolve_geometry(geometry)
    r1 = check_r1(r1)
    params = resolve_parameters(mu, params)
    return _validate.maybe_scalar(
        microstructure.mean_K_profile(params, r1, geometry, model == "nsd")
    )


@_validate.public
def internal_friction(K):
    """Internal friction of 2-D hopper DEM, ``f = (K - 1) / (2 sqrt(K))`` [-], ``K > 0``."""
    K = _validate.positive("K (stress ratio)", K)
    return _validate.maybe_scalar(_friction_of_K(K))


def _friction_of_K(K: np.ndarray) -> np.ndarray:
    return (K - 1) / (2 * np.sqrt(K))


# ------------------------------------------------------------------------ profiles
def _freeze(arr):
    """Make a freshly computed float array read-only (no copy); None stays None."""
    if arr is not None:
        arr.flags.writeable = False
    return arr


@dataclass(frozen=True, repr=False)
class RadialSolution:
    """Profiles of one radial solution, ordered by increasing ``r`` (outlet first).

    Attributes
    ----------
    model : str
        A key of :data:`MODELS`.
    mu, r1, phi : float
        Friction coefficient, top radius ``r1/r0``, volume fraction used.
    V_hat : float
        Dimensionless flow rate ``V / sqrt(g r0**(2m+1))``.
    r : ndarray
        ``r / r0`` from 1 (arch) to ``r1`` (top).
    A_rr, eta : ndarray or None
        Fabric and model friction coefficient (None for HGT, which has no fabric).
    K : ndarray
        Stress ratio ``sigma_thth/sigma_rr``.
    mu_b, f : ndarray (properties, from K)
        Bulk friction (:meth:`~hopperflow.Cone.bulk_friction`) and the internal friction
        of 2-D hopper DEM, ``f = (K - 1) / (2 sqrt K)``.
    Kz : ndarray or None
        Out-of-plane ratio ``sigma_33/sigma_rr`` (``sigma_phph`` in the cone, equal to K
        there; ``sigma_zz`` in the wedge; None for HGT in a wedge, which cannot say).
    sigma_rr : ndarray
        Radial stress over ``rho g r0``.
    geometry : Cone or Wedge
        The hopper's shape.
    params : SunSundaresanParameters
        The material constants of the solution.
    hgt_K : float or None
        The constant K of HGT, with ``hgt_K_source`` saying how it was chosen.
    hgt_K_source : str or None
        How HGT's K was chosen (None for the other models).
    A_33 : ndarray or None
        The out-of-plane fabric component (None where the model has no fabric).
    """

    model: str
    mu: float
    r1: float
    phi: float
    V_hat: float
    r: np.ndarray
    A_rr: np.ndarray | None
    eta: np.ndarray | None
    K: np.ndarray
    sigma_rr: np.ndarray
    params: SunSundaresanParameters
    Kz: np.ndarray | None = None
    geometry: object = _DEFAULT_GEOMETRY
    hgt_K: float | None = None
    hgt_K_source: str | None = None
    A_33: np.ndarray | None = None

    def __repr__(self) -> str:
        return (
            f"RadialSolution(model={self.model!r}, geometry={self.geometry.describe()!r}, "
            f"mu={self.mu:g}, r1={self.r1:g}, phi={self.phi:.4g}, V_hat={self.V_hat:.6g}, "
            f"K_bottom={self.K_bottom:.4g}, n={self.r.size})"
        )

    @property
    def mu_b(self) -> np.ndarray:
        """Bulk friction from K (the geometry's relation) [-]."""
        return _freeze(np.asarray(self.geometry.bulk_friction(self.K)))

    @property
    def f(self) -> np.ndarray:
        """Internal friction ``f(K)`` [-]."""
        return _freeze(_friction_of_K(self.K))

    @property
    def K_top(self) -> float:
        """K at the top, ``r = r1`` [-]."""
        return float(self.K[-1])

    @property
    def K_bottom(self) -> float:
        """K at the outlet, ``r = 1`` [-]."""
        return float(self.K[0])

    @property
    def Kz_top(self) -> float | None:
        """The out-of-plane ratio at the top (None where there is none) [-]."""
        return None if self.Kz is None else float(self.Kz[-1])

    @property
    def Kz_bottom(self) -> float | None:
        """The out-of-plane ratio at the outlet (None where there is none) [-]."""
        return None if self.Kz is None else float(self.Kz[0])

    @property
    def f_top(self) -> float:
        """The internal friction ``f(K)`` at the top [-]."""
        return float(internal_friction(self.K[-1]))

    @property
    def f_bottom(self) -> float:
        """The internal friction ``f(K)`` at the outlet [-]."""
        return float(internal_friction(self.K[0]))

    @property
    def A_rr_bottom(self) -> float | None:
        """``A_rr`` at the outlet (None without a fabric) [-]."""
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
        """The largest radial stress over ``rho g r0`` [-] (parabolic peak)."""
        return self._peak()[1]

    @property
    def r_at_sigma_max(self) -> float:
        """Where it lies, over ``r0`` [-]."""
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
            "Kz_top": self.Kz_top,
            "Kz_bottom": self.Kz_bottom,
        }
        if self.hgt_K is not None:
            out["K"] = self.hgt_K
            out["K_source"] = self.hgt_K_source
        return out


def _grid(r1: float, n: int) -> np.ndarray:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise InputError(f"n (profile points) must be an integer >= 3; got {n!r}")
    if n > 10**7:
        raise InputError(f"n (profile points) must be at most 1e7; got {n!r}")
    r = 1.0 + (r1 - 1.0) / (n - 1) * np.arange(n)  # linspace, without its overhead
    r[-1] = r1
    return r


@_validate.public
@_validate.underflow_to_zero
def solve(
    mu,
    model: str = "nsd",
    r1=R1_DEFAULT,
    phi=None,
    params=None,
    n: int = 401,
    geometry=None,
    **options,
) -> RadialSolution:
    """Solve the smooth-walled radial hopper flow for one case.

    Parameters
    ----------
    mu : float
        Particle friction coefficient [-], ``>= 0`` (fits valid on [0, 1]).
    model : str
        A key of :data:`MODELS` (``'nsd'``, ``'no-nsd'``, ``'hgt'``).
    r1 : float
        Top-surface radius over the arch radius [-], ``> 1``; default
        :data:`R1_DEFAULT` (inferred from the paper, see its note).
    phi : float, optional
        Solids volume fraction [-] in (0, 1); default ``phi_c(mu)``. It only
        scales ``sigma_rr``.
    params : SunSundaresanParameters or mapping, optional
        Constants, or overrides of those at ``mu``.
    n : int
        Number of profile points, uniform in ``r`` from 1 to ``r1``.
    geometry : Cone or Wedge, optional
        Default the 30-degree cone.
    **options
        The model's own options (see :func:`flow_rate`): ``hgt_K``, ``hgt_delta`` for
        HGT; ``top_fabric = (A_rr, A_thth, A_33)`` at the top surface for the
        microstructural models (default isotropic; anything else is integrated
        numerically from the general tensor law).

    Returns
    -------
    RadialSolution

    Examples
    --------
    >>> sol = solve(0.3, "nsd")
    >>> round(sol.V_hat, 3), round(sol.K_bottom, 1), round(sol.f_bottom, 3)
    (1.868, 1.8, 0.299)
    """
    entry = _model(model)
    geometry = _DEFAULT_GEOMETRY if geometry is None else _resolve_geometry(geometry)
    opts = _options(entry, options)
    if (type(mu) is not float and np.ndim(mu)) or (type(r1) is not float and np.ndim(r1)):
        raise InputError(
            "solve takes one case: mu and r1 must be scalars (use flow_rate for arrays)"
        )
    r1v = float(check_r1(r1))
    params = resolve_parameters(mu, params)
    if phi is None:
        phi = params.phi_c
    if not (type(phi) is float and 0 < phi < 1):  # else: the one-line error, or a float
        phi = float(_validate.in_open_interval(Label("solids_fraction"), phi, 0, 1))
    r = _grid(r1v, n)
    fields = entry.profiles(params, r1v, geometry, phi, r, **opts)
    for value in fields.values():
        if type(value) is np.ndarray:
            value.flags.writeable = False
    sol = RadialSolution(
        model=model,
        mu=float(params.mu),
        r1=r1v,
        phi=phi,
        r=_freeze(r),
        params=params,
        geometry=geometry,
        **fields,
    )
    # f and mu_b follow from K by bounded formulas: checking V_hat, K and sigma suffices
    # (a NaN or inf anywhere makes the sum NaN or inf)
    _validate.finite_float(
        "V_hat, K or sigma_rr", sol.V_hat + np.add.reduce(sol.K) + np.add.reduce(sol.sigma_rr)
    )
    if sol.K_bottom < (1 + geometry.m) / geometry.m:
        _warn_unbounded(sol.K_bottom, geometry, r1v, model)
    return sol


@_validate.public
@_validate.underflow_to_zero
def end_values(mu, model: str = "nsd", r1=R1_DEFAULT, params=None, geometry=None, **options):
    """``V_hat`` and the stress ratios at the top and at the outlet, vectorised.

    The scalar results of :func:`solve` that a parameter sweep reports, for
    arrays of ``mu`` and ``r1`` (broadcast together) without profiles.

    Returns
    -------
    dict
        ``V_hat``, ``K_top``, ``K_bottom``, ``f_top``, ``f_bottom`` (arrays or floats),
        and for the microstructural models ``Kz_top``, ``Kz_bottom``.

    Examples
    --------
    >>> ends = end_values([0.1, 0.3], "no-nsd")
    >>> [round(float(k), 3) for k in ends["K_bottom"]]
    [1.616, 2.108]
    """
    entry = _model(model)
    geometry = _DEFAULT_GEOMETRY if geometry is None else _resolve_geometry(geometry)
    opts = _options(entry, options)
    r1 = check_r1(r1)
    params = resolve_parameters(mu, params)
    out = dict(entry.end_values(params, r1, geometry, **opts))
    out["f_top"] = _friction_of_K(np.asarray(out["K_top"]))
    out["f_bottom"] = _friction_of_K(np.asarray(out["K_bottom"]))
    order = ("V_hat", "K_top", "K_bottom", "f_top", "f_bottom", "Kz_top", "Kz_bottom")
    out = {k: out[k] for k in order if k in out}
    for name, value in out.items():
        _validate.finite_result(name, value)
    _warn_unbounded(out["K_bottom"], geometry, r1, model)
    return {k: _validate.maybe_scalar(np.array(v)) for k, v in out.items()}


__all__ = [
    "MODELS",
    "R1_DEFAULT",
    "R1_MAX",
    "K_from_friction_angle",
    "RadialModel",
    "RadialSolution",
    "end_values",
    "fabric_profile",
    "flow_rate",
    "hgt_flow_rate",
    "hgt_stress",
    "internal_friction",
    "mean_K",
    "model_options",
    "radial_stress",
    "solve",
    "stress_ratio",
]
