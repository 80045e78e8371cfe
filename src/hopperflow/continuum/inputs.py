"""The inputs of a continuum hopper solve, checked (no finite-element code here)."""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass, fields

from .. import _validate
from .._hopper import HopperShape
from .._names import name, source
from ..correlations import G_STANDARD
from ..errors import InputError
from ..materials.mu_i import JOP_2006_GLASS_BEADS

#: The outlet must be this many grains wide: below it a continuum is meaningless.
MIN_OUTLET_GRAINS = 5.0
#: Below this many grains a warning: the rate is dominated by the grain scale.
WARN_OUTLET_GRAINS = 10.0
#: At least this many elements across the outlet's half-width.
MIN_ELEMENTS_ACROSS = 4.0
#: The grains' density [kg/m^3] and solids fraction [-] where the material gives none.
DEFAULT_DENSITY = 2500.0
DEFAULT_PHI = 0.6
#: The eps stages of mu(I) (units of ``sqrt(g / R)``, on the shear rate ``|gamma| = 2|D|``).
EPS_MU_I = (1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001, 3e-4, 1e-4)
#: The nonlocal fluidity's eps stages: mu(I)'s and two more (its rigid zones' floor
#: ``eps / mu_s`` on the fluidity moves W by ~0.1 % a stage down to eps ~ 3e-4).
EPS_NONLOCAL = (*EPS_MU_I, 3e-5, 1e-5)
#: The viscosity floor the eps stages run at (then halved to ``eta_min``), and the
#: nonlocal fluidity's: there the fluidity spread from the fast core keeps the outlet's
#: rim fluid, and below a floor of ~0.01 the eps stages fail there at small outlets
#: (D_o = 5 d, glass beads: at 0.01 eps = 0.03 fails; from 0.04 every stage and halving
#: converges by Newton, 5 s in all).
ETA_MIN_START = 1e-2
ETA_MIN_START_NONLOCAL = 4e-2
#: Henann & Kamrin (2013)'s nonlocal amplitude for glass beads: ``--nonlocal``'s default.
A_GLASS_BEADS = 0.48
#: The nonlocal fluidity's condition on the outlet: its local value (the default) or no
#: flux (:mod:`hopperflow.continuum.nonlocal_solver`).
FLUIDITY_OUTLETS = ("local", "zero-flux")
#: The nonlocal fluidity's local law: Henann & Kamrin's linear mu = mu_s + b I (the
#: default, b = (mu_2 - mu_s) / I0), or Jop's mu(I) itself.
FLUIDITY_LAWS = ("linear", "jop")
#: The dilatancy's floor on the solids fraction, as a fraction of ``phi`` at rest: phi(I)
#: is linear in I only in dense flow; below half the packing at rest the outlet's jet is
#: not a dense flow (``phi_min``'s default, overridable).
PHI_MIN_FRACTION = 0.5
#: The eps stages of the microstructural model: halvings at the end, where a rate-
#: independent stress makes Newton's steps short (shear layers thin as eps falls).
EPS_FABRIC = (1.0, 0.3, 0.1, 0.03, 0.01, 0.005, 0.0025, 0.00125)
#: The eps continuation's tolerance on W's change from one stage to the next, by model.
#: The microstructural model's W moves by a few 0.1 % below eps = 0.01, not always in the
#: same direction (the near-rigid zones' edges moving across the mesh's cells), where
#: Newton needs pseudo-transient continuation and minutes a stage: 0.5 %, a fifth of its
#: mesh error at the default mesh. Every result reports the change it stopped at.
RTOL = {"mu-i": 1e-3, "nsd": 5e-3, "no-nsd": 5e-3}
#: The rheologies: mu(I), and the microstructural model with and without NSD.
MODELS = ("mu-i", "nsd", "no-nsd")
#: Elements across the outlet's half-width by default, by model.
DEFAULT_ELEMENTS_ACROSS = {"mu-i": 24, "nsd": 16, "no-nsd": 16}
#: The coarsening factors of the default mesh study (every model): three meshes at a
#: constant ratio 1.5 (h, 1.5 h, 2.25 h), for the observed order and Richardson's estimate;
#: by default a factor whose mesh would not resolve the outlet is left out.
DEFAULT_MESH_STUDY = (1.5, 2.25)


def _pos(name, value, unit=""):
    return float(_validate.positive(name, value, unit))


@dataclass(frozen=True)
class ContinuumInputs(HopperShape):
    """One hopper for the steady continuum solver.

    ``outlet`` is the outlet diameter of a cone or the slot width of a wedge [m];
    ``height`` the fill height: the walls' and the flat top's height above the outlet [m]
    (the top meets the walls at ``r1 = 1 + height / (r0 cos alpha)`` times the arch radius
    ``r0``, and crosses the axis at ``(height + apex depth) / r0``); ``phi`` the (uniform) solids
    fraction, ``rho_b = phi * density``. ``wall`` is ``'no-slip'`` or ``'coulomb'`` (with
    ``wall_friction``); ``surcharge`` the normal stress on the top [Pa]. ``mesh_size``
    is the element size at the outlet [m] (default 1/24 of the outlet's half-width),
    growing to ``mesh_growth`` times that away from it. ``eta_min`` is the viscosity floor
    reached at the end (in units of ``rho_b sqrt(g R) R``, ``R`` the outlet half-width),
    starting the continuation at ``eta_min_start`` (default :data:`ETA_MIN_START`, or
    :data:`ETA_MIN_START_NONLOCAL` with the nonlocal fluidity); ``eps`` the regularisation stages of
    the strain rate (in units of ``sqrt(g / R)``), stopped once ``W`` changes by less
    than ``rtol`` over each of two stages (default :data:`EPS_MU_I`, or
    :data:`EPS_FABRIC` for the microstructural model; ``rtol`` by default
    :data:`RTOL` of the model). ``half_domain=False`` solves a wedge
    on its whole cross-section, without the symmetry line (a check of the symmetry).

    ``model`` is the rheology: ``'mu-i'`` (Jop et al. 2006, constants ``mu_s``, ``mu_2``,
    ``I0``, from the set named ``mu_i_name``, reported with them: default the glass
    beads; with ``nonlocal_amplitude`` the nonlocal granular fluidity of Kamrin & Koval
    2012 and Henann & Kamrin 2013, its amplitude ``A``, its cooperativity length capped at
    ``xi_max`` [m], default the hopper's width at the top, the fluidity on the outlet
    ``fluidity_outlet`` (``'local'``, the default, or ``'zero-flux'``), its local law
    ``fluidity_law`` (``'linear'``, the default, or ``'jop'``):
    :mod:`hopperflow.continuum.nonlocal_solver`), or the microstructural model of Sun &
    Sundaresan (2011) with (``'nsd'``) or without (``'no-nsd'``) its normal-stress
    differences, at the particle friction ``mu``
    (the cited fits; :func:`~hopperflow.sun_sundaresan_parameters` warns outside [0, 1])
    with ``params`` overrides (a mapping of constant names to values); with
    ``rate_dependence`` its friction gains mu(I)'s rate-dependent part
    ``(mu_2 - mu_s) I / (I0 + I)``, at the mu(I) constants given (default the glass
    beads; :mod:`hopperflow.continuum.fabric_solver`). ``mesh_study``
    lists coarsening factors of the mesh at which the solve is repeated to report W's mesh
    dependence (default :data:`DEFAULT_MESH_STUDY`, every model: the observed order and
    Richardson's estimate, :mod:`hopperflow.continuum.uncertainty`).
    ``predictor`` and ``pseudo_transient`` switch the continuation's secant predictor and
    its pseudo-transient fallback (:mod:`hopperflow.continuum.robust`) on or off;
    ``top_layer`` the microstructural model's finer mesh in the top's layer, where the
    fabric grows from its isotropic inflow.
    :meth:`from_domain` builds the inputs from a :class:`~hopperflow.domain.Hopper` and a
    :class:`~hopperflow.domain.Material`; :attr:`hopper` and :attr:`material` give them back.
    """

    alpha_deg: float
    outlet: float
    height: float
    particle_diameter: float
    geometry: str = "cone"
    density: float = DEFAULT_DENSITY
    phi: float = DEFAULT_PHI
    wall: str = "no-slip"
    wall_friction: float | None = None
    surcharge: float = 0.0
    mesh_size: float | None = None
    mesh_growth: float = 6.0
    mu_s: float = JOP_2006_GLASS_BEADS.mu_s
    mu_2: float = JOP_2006_GLASS_BEADS.mu_2
    I0: float = JOP_2006_GLASS_BEADS.I0
    mu_i_name: str = ""
    nonlocal_amplitude: float | None = None
    xi_max: float | None = None
    fluidity_outlet: str | None = None
    fluidity_law: str | None = None
    delta_phi: float | None = None
    phi_min: float | None = None
    eps: tuple | None = None
    rtol: float | None = None
    eta_min_start: float | None = None
    eta_min: float = 1.25e-3
    g: float = G_STANDARD
    half_domain: bool = True
    model: str = "mu-i"
    mu: float | None = None
    params: dict | None = None
    rate_dependence: bool = False
    mesh_study: tuple | None = None
    predictor: bool = True
    pseudo_transient: bool = True
    top_layer: bool = True

    def __post_init__(self):
        self._geometry_name()  # a Cone or Wedge: its name, the same angle
        self._check_hopper()
        self._check_material()
        self._check_wall()
        self._check_outlet_and_height()
        self._check_mesh()
        self._check_regularisation()
        self._check_model()
        self._check_nonlocal()
        self._check_dilatancy()

    def _check_hopper(self) -> None:
        if self.geometry not in ("cone", "wedge"):
            raise InputError(f"unknown geometry {self.geometry!r}; allowed: cone, wedge")
        a = float(_validate.as_finite(name("half_angle_deg"), self.alpha_deg))
        if not 0 < a < 90:
            raise InputError(f"{name('half_angle_deg')} must lie in (0, 90) deg; got {a:g}")
        _pos(name(f"outlet_{'diameter' if self.geometry == 'cone' else 'width'}"), self.outlet,
             " m")  # fmt: skip
        _pos(name("fill_height"), self.height, " m")
        _pos(name("g"), self.g, " m/s^2")
        if not self.half_domain and self.geometry == "cone":
            raise InputError("a cone is axisymmetric: it is solved on its half domain only")

    def _check_material(self) -> None:
        _pos(name("particle_diameter"), self.particle_diameter, " m")
        _pos(name("particle_density"), self.density, " kg/m^3")
        phi = float(_validate.as_finite(name("solids_fraction"), self.phi))
        if not 0 < phi < 1:
            raise InputError(f"{name('solids_fraction')} must lie in (0, 1); got {phi:g}")
        for key in ("mu_s", "mu_2", "I0"):
            _pos(key, getattr(self, key))
        if self.mu_2 < self.mu_s:
            raise InputError(f"mu_2 ({self.mu_2:g}) must not be below mu_s ({self.mu_s:g})")

    def _check_wall(self) -> None:
        if self.wall not in ("no-slip", "coulomb"):
            raise InputError(f"unknown wall condition {self.wall!r}; allowed: no-slip, coulomb")
        if self.wall == "coulomb":
            if self.wall_friction is None:
                raise InputError(f"a Coulomb wall needs its friction ({source('wall_friction')})")
            mw = float(_validate.as_finite(name("wall_friction"), self.wall_friction))
            if mw < 0:
                raise InputError(f"{name('wall_friction')} must be >= 0; got {mw:g}")
        elif self.wall_friction is not None:
            raise InputError(
                f"{source('wall_friction')} applies to a Coulomb wall (--wall coulomb)"
            )
        s = float(_validate.as_finite(name("surcharge"), self.surcharge))
        if s < 0:
            raise InputError(f"{name('surcharge')} must be >= 0 Pa; got {s:g}")

    def _check_outlet_and_height(self) -> None:
        grains = self.outlet / self.particle_diameter
        if grains < MIN_OUTLET_GRAINS:
            raise InputError(
                f"the outlet is {grains:.3g} grains wide; a continuum model needs many grains "
                f"across it (allowed: >= {MIN_OUTLET_GRAINS:g}; below ~10 the rate is set by "
                "the grains, arching and jamming, which mu(I) does not contain)"
            )
        if grains < WARN_OUTLET_GRAINS and self.nonlocal_amplitude is not None:
            warnings.warn(
                f"the outlet is only {grains:.3g} grains wide: the nonlocal fluidity's "
                "length is the solve's one grain scale; a free-fall's dilation and "
                "Beverloo's empty annulus are otherwise not in it",
                stacklevel=4,
            )
        elif grains < WARN_OUTLET_GRAINS:
            warnings.warn(
                f"the outlet is only {grains:.3g} grains wide: the continuum rate ignores the "
                "grain-scale effects (Beverloo's empty annulus) that matter there",
                stacklevel=4,
            )
        if self.height < self.outlet / 2:
            raise InputError(
                f"{name('fill_height')} {self.height:g} m is under half the outlet; allowed: "
                f">= {self.outlet / 2:g} m"
            )
        if self.height > 200 * self.outlet:
            raise InputError(
                f"{name('fill_height')} over 200 outlet sizes: the mesh would be enormous "
                f"(allowed: up to {200 * self.outlet:g} m)"
            )

    def _check_mesh(self) -> None:
        h = self.h_outlet
        if h > self.half / MIN_ELEMENTS_ACROSS:
            raise InputError(
                f"{name('mesh_size')} = {h:g} m is too coarse to resolve the outlet: allowed <= "
                f"{self.half / MIN_ELEMENTS_ACROSS:.3g} m ({MIN_ELEMENTS_ACROSS:g} elements "
                "across its half-width)"
            )
        if h < self.half / 400:
            raise InputError(
                f"{name('mesh_size')} = {h:g} m is below a 400th of the outlet's half-width; "
                f"allowed >= {self.half / 400:.3g} m"
            )
        if not 1 <= self.mesh_growth <= 50:
            raise InputError(f"mesh growth must lie in [1, 50]; got {self.mesh_growth:g}")

    def _check_regularisation(self) -> None:
        eps = tuple(float(e) for e in (default_eps(self) if self.eps is None else self.eps))
        if not eps or any(not (math.isfinite(e) and e > 0) for e in eps):
            raise InputError("eps stages must be positive numbers")
        if any(b >= a for a, b in itertools.pairwise(eps)):
            raise InputError("eps stages must decrease")
        object.__setattr__(self, "eps", eps)
        if self.rtol is None:
            object.__setattr__(self, "rtol", RTOL.get(self.model, RTOL["mu-i"]))
        object.__setattr__(self, "rtol", float(_validate.as_finite("rtol", self.rtol)))
        if not 0 < self.rtol < 0.1:
            raise InputError(f"rtol must lie in (0, 0.1); got {self.rtol:g}")
        if self.eta_min_start is None:
            start = ETA_MIN_START_NONLOCAL if self.nonlocal_amplitude else ETA_MIN_START
            object.__setattr__(self, "eta_min_start", start)
        e0, e1 = _pos("eta_min_start", self.eta_min_start), _pos("eta_min", self.eta_min)
        if e1 > e0:
            raise InputError("eta_min must not exceed eta_min_start")
        for key in ("predictor", "pseudo_transient", "top_layer"):
            if not isinstance(getattr(self, key), bool):
                raise InputError(f"{key} must be true or false; got {getattr(self, key)!r}")

    def _check_model(self) -> None:
        """The rheology: ``model`` and its own inputs (``mu``, ``params`` for the
        microstructural model; ``mu_s``, ``mu_2``, ``I0`` for mu(I)), and the mesh study."""
        if self.model not in MODELS:
            raise InputError(f"unknown model {self.model!r}; allowed: " + ", ".join(MODELS))
        defaults = {f.name: f.default for f in fields(self)}
        if self.model == "mu-i":
            if not isinstance(self.mu_i_name, str):
                raise InputError(f"mu_i_name must be a string; got {self.mu_i_name!r}")
            object.__setattr__(self, "mu_i_name", self.mu_i.name)  # where they came from
            for key in ("mu", "params"):
                if getattr(self, key) is not None:
                    raise InputError(
                        f"{key} is an input of the microstructural model (--model nsd or "
                        "no-nsd); mu(I) takes its own constants (mu_s, mu_2, I0)"
                    )
            if self.rate_dependence is not False:
                raise InputError(
                    "rate_dependence is the microstructural model's (--model nsd or no-nsd): "
                    "mu(I) is rate-dependent already"
                )
        else:
            if type(self.rate_dependence).__name__ not in ("bool", "bool_"):  # numpy's too
                raise InputError(
                    f"rate_dependence must be true or false; got {self.rate_dependence!r}"
                )
            object.__setattr__(self, "rate_dependence", bool(self.rate_dependence))
            changed = [n for n in ("mu_s", "mu_2", "I0", "mu_i_name")
                       if getattr(self, n) != defaults[n]]  # fmt: skip
            if self.rate_dependence:  # mu(I)'s constants set its rate-dependent part
                if not isinstance(self.mu_i_name, str):
                    raise InputError(f"mu_i_name must be a string; got {self.mu_i_name!r}")
                object.__setattr__(self, "mu_i_name", self.mu_i.name)
                changed = []
            if changed:
                raise InputError(
                    f"{changed[0]} is a mu(I) constant; the {self.model} model takes mu (and "
                    "params overrides) instead, or mu(I)'s constants for its rate dependence "
                    "(rate_dependence)"
                )
            if self.mu is None:
                raise InputError(f"the {self.model} model needs mu (--mu), the particle friction")
            object.__setattr__(self, "mu", float(self.mu))
            params = self.fabric_parameters()  # warns outside [0, 1], refuses bad overrides
            object.__setattr__(self, "params", _overrides_of(self.params, params))
        self._check_mesh_study()

    def _check_mesh_study(self) -> None:
        """The mesh study's coarsening factors (default those of
        :data:`DEFAULT_MESH_STUDY` that still resolve the outlet)."""
        study = self.mesh_study
        if study is None:
            most = self.half / MIN_ELEMENTS_ACROSS / self.h_outlet
            study = tuple(f for f in DEFAULT_MESH_STUDY if f <= most)
        if isinstance(study, (str, bytes)):
            raise InputError("mesh_study must be a list of coarsening factors (> 1), not a string")
        try:
            study = tuple(float(f) for f in study)
        except (TypeError, ValueError):
            raise InputError("mesh_study must be a list of coarsening factors (> 1)") from None
        bad = any(not (math.isfinite(f) and 1 < f <= 8) for f in study)
        if bad or len(set(study)) < len(study):
            raise InputError("mesh_study factors must be distinct numbers in (1, 8]")
        for f in study:
            if self.h_outlet * f > self.half / MIN_ELEMENTS_ACROSS:
                raise InputError(
                    f"the mesh study's coarsest mesh (h = {self.h_outlet * f:.3g} m, {f:g}x the "
                    f"mesh size) would not resolve the outlet: allowed factors <= "
                    f"{self.half / MIN_ELEMENTS_ACROSS / self.h_outlet:.3g}"
                )
        object.__setattr__(self, "mesh_study", study)

    def _check_nonlocal(self) -> None:
        """The nonlocal fluidity's amplitude ``A`` (> 0) and its length's cap (> 0 m):
        mu(I)'s inputs only; a warning where ``A d``, the length at ``|mu - mu_s| = 1``
        (about the shortest it gets), exceeds the hopper's width at the top."""
        A, cap, out = self.nonlocal_amplitude, self.xi_max, self.fluidity_outlet
        law = self.fluidity_law
        if A is None:
            if cap is not None or out is not None or law is not None:
                what = next(k for k, v in (("xi_max", cap), ("fluidity_outlet", out),
                                           ("fluidity_law", law)) if v is not None)  # fmt: skip
                raise InputError(f"{source(what)} is an input of the nonlocal fluidity: it "
                                 f"needs {source('nonlocal_amplitude')}")  # fmt: skip
            return
        if out is None:
            object.__setattr__(self, "fluidity_outlet", out := FLUIDITY_OUTLETS[0])
        if out not in FLUIDITY_OUTLETS:
            raise InputError(f"{source('fluidity_outlet')}: unknown fluidity outlet condition "
                             f"{out!r}; allowed: " + ", ".join(FLUIDITY_OUTLETS))  # fmt: skip
        if law is None:
            object.__setattr__(self, "fluidity_law", law := FLUIDITY_LAWS[0])
        if law not in FLUIDITY_LAWS:
            raise InputError(f"{source('fluidity_law')}: unknown local law of the fluidity "
                             f"{law!r}; allowed: " + ", ".join(FLUIDITY_LAWS))  # fmt: skip
        if self.model != "mu-i":
            raise InputError(
                f"the nonlocal fluidity is a mu(I) model's (--model mu-i); the {self.model} "
                "model has no local fluidity to make nonlocal"
            )
        what = f"{source('nonlocal_amplitude')} (the nonlocal amplitude A)"
        A = float(_validate.as_finite(what, A))
        if A <= 0:
            raise InputError(f"{what} must be > 0 (order one); got {A:g}")
        object.__setattr__(self, "nonlocal_amplitude", A)
        if cap is not None:
            cap = _pos(f"{source('xi_max')} (the cap on the nonlocal length)", cap, " m")
            object.__setattr__(self, "xi_max", cap)
        width = 2 * (self.half + self.height * math.tan(self.alpha))
        if A * self.particle_diameter > width:
            warnings.warn(
                f"the nonlocal length A d = {A * self.particle_diameter:.3g} m is larger "
                f"than the hopper ({width:.3g} m wide at the top): the fluidity is "
                "spread evenly over it",
                stacklevel=4,
            )

    def _check_dilatancy(self) -> None:
        """The dilatancy ``phi(I) = phi - delta_phi I`` (``delta_phi >= 0``), kept above
        ``phi_min`` (in (0, phi); default :data:`PHI_MIN_FRACTION` of ``phi``): mu(I)'s
        inputs, not with the nonlocal fluidity (one grain-scale mechanism at a time)."""
        dphi, floor = self.delta_phi, self.phi_min
        if dphi is None:
            if floor is not None:
                raise InputError(f"{source('phi_min')} is an input of the dilatancy: it needs "
                                 f"{source('delta_phi')}")  # fmt: skip
            return
        if self.model != "mu-i":
            raise InputError(
                f"the dilatancy phi(I) is a mu(I) model's (--model mu-i); the {self.model} "
                "model's solids fraction is its own state variable"
            )
        if self.nonlocal_amplitude is not None:
            raise InputError(
                f"{source('delta_phi')} and {source('nonlocal_amplitude')} are two grain-scale "
                "mechanisms: solve them one at a time (each one's share of the rate is reported "
                "against the local mu(I))"
            )
        what = f"{source('delta_phi')} (phi(I)'s slope delta_phi)"
        dphi = float(_validate.as_finite(what, dphi))
        if not 0 <= dphi < 1:
            raise InputError(f"{what} must lie in [0, 1); got {dphi:g}")
        object.__setattr__(self, "delta_phi", dphi)
        if floor is None:
            floor = PHI_MIN_FRACTION * self.phi
        what = f"{source('phi_min')} (the floor on phi(I))"
        floor = float(_validate.as_finite(what, floor))
        if not 0 < floor < self.phi:
            raise InputError(
                f"{what} must lie in (0, {self.phi:g}), below the solids fraction at rest; "
                f"got {floor:g}"
            )
        object.__setattr__(self, "phi_min", floor)

    @property
    def I_max(self) -> float | None:
        """The inertial number at which phi(I) reaches ``phi_min`` (None: no dilatancy or
        ``delta_phi = 0``)."""
        if not self.delta_phi:
            return None
        return (self.phi - self.phi_min) / self.delta_phi

    @property
    def xi_cap(self) -> float | None:
        """The cooperativity length's cap [m] (``xi_max``, default the top's width)."""
        if self.nonlocal_amplitude is None:
            return None
        if self.xi_max is not None:
            return self.xi_max
        return 2 * (self.half + self.height * math.tan(self.alpha))

    def fabric_parameters(self):
        """The constants of the microstructural model at ``mu`` with the ``params``
        overrides (:class:`~hopperflow.materials.sun_sundaresan.SunSundaresanParameters`);
        None for mu(I)."""
        if self.model == "mu-i":
            return None
        from ..materials.sun_sundaresan import resolve_parameters

        return resolve_parameters(self.mu, self.params)

    @property
    def nsd(self) -> bool:
        return self.model == "nsd"

    # --- the domain objects ------------------------------------------------------------
    @classmethod
    def from_domain(cls, hopper, material, **numerics) -> ContinuumInputs:
        """The inputs for a :class:`~hopperflow.domain.Hopper` (its outlet and fill height
        needed; Coulomb walls with its wall friction, no-slip walls without, unless
        ``wall`` says otherwise: no-slip walls then take no friction) and a
        :class:`~hopperflow.domain.Material` (its particle diameter needed; density 2500
        kg/m^3 and solids fraction 0.6 where not given; its mu(I) set for ``model='mu-i'``,
        its particle friction as ``mu`` for the microstructural model unless ``mu`` is
        given), with the solver's ``numerics`` (``model``, ``mu``, ``params``, ``mesh_size``,
        ``surcharge``, ``eps``, ``eta_min``, ...)."""
        for value, what in ((hopper.outlet, "the outlet"), (hopper.fill_height, "the fill "
                            f"({source('fill_height')} or {source('r1')})"),
                            (material.particle_diameter, "the particle diameter")):  # fmt: skip
            if value is None:
                raise InputError(f"the continuum solve needs {what}")
        wall = numerics.pop("wall", None)
        if wall is None:
            wall = "no-slip" if hopper.wall_friction is None else "coulomb"
        if numerics.get("model", "mu-i") == "mu-i":
            mi = material.mu_i
            rheology = {"mu_s": mi.mu_s, "mu_2": mi.mu_2, "I0": mi.I0, "mu_i_name": mi.name}
        else:
            rheology = {"mu": numerics.pop("mu", None)}
            if rheology["mu"] is None:
                rheology["mu"] = material.particle_friction
            if numerics.get("rate_dependence"):  # its rate-dependent part: the set's mu(I)
                mi = material.mu_i
                rheology.update(mu_s=mi.mu_s, mu_2=mi.mu_2, I0=mi.I0, mu_i_name=mi.name)
        return cls(
            alpha_deg=hopper.half_angle_deg, outlet=hopper.outlet, height=hopper.fill_height,
            particle_diameter=material.particle_diameter, geometry=hopper.name,
            density=DEFAULT_DENSITY if material.particle_density is None
            else material.particle_density,
            phi=DEFAULT_PHI if material.solids_fraction is None else material.solids_fraction,
            wall=wall, wall_friction=hopper.wall_friction if wall == "coulomb" else None,
            g=hopper.g, **rheology, **numerics,
        )  # fmt: skip

    @property
    def hopper(self):
        """This solve's :class:`~hopperflow.domain.Hopper`."""
        from ..domain import Hopper
        from ..geometry import GEOMETRIES

        friction = self.wall_friction if self.wall == "coulomb" else None
        geometry = GEOMETRIES[self.geometry](self.alpha_deg)
        return Hopper(geometry, self.outlet, fill_height=self.height, wall_friction=friction,
                      g=self.g)  # fmt: skip

    @property
    def material(self):
        """This solve's :class:`~hopperflow.domain.Material` (its mu(I) set; its particle
        friction ``mu`` for the microstructural model)."""
        from ..domain import Material

        return Material(particle_diameter=self.particle_diameter, particle_density=self.density,
                        solids_fraction=self.phi, mu_i=self.mu_i,
                        particle_friction=self.mu)  # fmt: skip

    @property
    def mu_i(self):
        """This solve's mu(I) constants as a :class:`~hopperflow.materials.mu_i.MuIParameters`
        (the default glass beads where they are those)."""
        from ..materials.mu_i import MuIParameters

        jop = JOP_2006_GLASS_BEADS
        same = (self.mu_s, self.mu_2, self.I0) == (jop.mu_s, jop.mu_2, jop.I0)
        if same and self.mu_i_name in ("", jop.name):
            return jop
        return MuIParameters(self.mu_s, self.mu_2, self.I0, self.mu_i_name or "continuum inputs")

    @property
    def h_outlet(self) -> float:
        """The element size at the outlet [m] (the default: the outlet's half-width over
        24 for mu(I), over 16 for the microstructural model, whose fabric triples the
        unknowns)."""
        if self.mesh_size is None:
            return self.half / DEFAULT_ELEMENTS_ACROSS.get(self.model, 24)
        return _pos(name("mesh_size"), self.mesh_size, " m")

    @property
    def rho_b(self) -> float:
        return self.phi * self.density

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["eps"] = list(self.eps)
        d["mesh_size"] = self.h_outlet
        d["mesh_study"] = list(self.mesh_study)
        if self.model != "mu-i" and not self.rate_dependence:  # not this model's inputs
            for key in ("mu_s", "mu_2", "I0", "mu_i_name"):
                del d[key]
        if not self.rate_dependence:  # the quasi-static model: its dict as before
            del d["rate_dependence"]
        if self.nonlocal_amplitude is None:  # local mu(I): its dict as before they came
            for key in ("nonlocal_amplitude", "xi_max", "fluidity_outlet", "fluidity_law"):
                del d[key]
        if self.delta_phi is None:  # incompressible: its dict as before
            for key in ("delta_phi", "phi_min"):
                del d[key]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ContinuumInputs:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise InputError("unknown continuum inputs: " + ", ".join(sorted(unknown)))
        d = dict(d)
        for key in ("eps", "mesh_study"):
            if isinstance(d.get(key), list):
                d[key] = tuple(d[key])
        with warnings.catch_warnings():  # a stored solve's inputs: warned when it was solved
            warnings.simplefilter("ignore")
            return cls(**d)


def other_grains(mu_i_name: str, mu: float) -> str | None:
    """Where the material set ``mu_i_name``'s mu(I) was measured on grains of another
    particle friction than the microstructural model's ``mu``, the sentence that says so
    (the rate-dependent model then mixes two materials); None where they agree, or where
    the set does not say (or there is no set)."""
    if not mu_i_name:
        return None
    from ..materials import sets

    measured, name = None, mu_i_name
    # a material's mu(I) is named "<set> (<how it was measured>)"; the command line's
    # --material is the set itself
    for name in dict.fromkeys((mu_i_name, mu_i_name.split(" (")[0])):
        try:
            measured = sets.load(name).grains.get("particle_friction")
            break
        except InputError:  # not a stored set (a literature fit, a description)
            continue
    if measured is None or math.isclose(measured, mu, rel_tol=1e-9):
        return None
    return (
        f"the rate dependence is the mu(I) of {name}, measured on grains of particle "
        f"friction {measured:g}, while the model is at mu = {mu:g}: two materials"
    )


def default_eps(inputs) -> tuple:
    """The eps stages of the inputs' model (``eps=None``)."""
    if getattr(inputs, "model", "mu-i") != "mu-i":
        return EPS_FABRIC
    return EPS_NONLOCAL if getattr(inputs, "nonlocal_amplitude", None) else EPS_MU_I


def _overrides_of(given, params) -> dict | None:
    """The overrides as a plain dict of floats (None for none), for to_dict/from_dict."""
    if given is None:
        return None
    from ..materials.sun_sundaresan import SunSundaresanParameters

    if isinstance(given, SunSundaresanParameters):
        return {k: float(v) for k, v in given.as_dict().items() if k != "mu"}
    return {k: float(getattr(params, k)) for k in dict(given)}
