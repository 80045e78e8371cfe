"""What is modelled, apart from the models: one :class:`Hopper` and one :class:`Material`.

Every theory of :mod:`hopperflow.theories`, the DEM inputs and the continuum inputs take
these two objects; the numerics (mesh size, particle count, protocol, time step) stay
with the solver that needs them. Both are immutable and checked once, on construction,
with one-line :class:`~hopperflow.errors.InputError` messages that name the input the
way it was given (argument, command-line option or case-file key). They carry no
physics: a field that is not given is ``None``, and a theory that needs it says so
(:func:`hopperflow.theories.Theory.applies`).

Fields given in two forms are stored in both, the second computed from the first:

- ``r1`` and ``fill_height``: the flat top of the material meets the **wall** at the
  radius ``r1 r0`` from the virtual apex (spherical radius in a cone, cylindrical in a
  wedge), ``r0 = outlet / (2 sin alpha)`` the radius of the outlet's rim, so the fill
  height above the outlet is ``H = (r1 - 1) r0 cos alpha``. On the axis the same top lies
  at ``r1 cos alpha`` (:attr:`Hopper.r1_axis`). The radial theories take ``r1`` as the
  radius of their (spherical) top surface.
- ``wall_friction`` (``tan phi_w``) and ``wall_friction_angle_deg`` (``phi_w``).
- ``particle_density``, ``solids_fraction`` and ``bulk_density``: any two give the third
  (``rho_b = phi rho_p``).

A silo is a hopper with a bin above it (``bin`` and ``bin_height``): a cylinder of
diameter ``D_b`` over a cone, a rectangular bin of width ``B_b`` over a wedge (per unit
slot length, like the wedge's rates). The hopper section ends where its wall reaches the
bin's, at the height ``(D_b - D_o) / (2 tan alpha)`` above the outlet
(:attr:`Hopper.transition_height`); :mod:`hopperflow.silo` has its volumes and masses.

Both forms may be given if they agree (to 1e-9 relative); otherwise the input is refused.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from . import _validate, plausibility
from ._names import name, source
from .correlations import BEVERLOO_K, G_STANDARD
from .errors import InputError
from .geometry import BEVERLOO_C, DEFAULT, GEOMETRIES, Cone, Wedge, _Geometry
from .materials.mu_i import JOP_2006_GLASS_BEADS, MuIParameters
from .radial._common import R1_MAX

#: Two forms of one quantity agree if they differ by less than this, relatively.
AGREE = 1e-9


def _number(key, value) -> float:
    """One finite number (not a bool, not an array)."""
    if isinstance(value, bool):
        raise InputError(f"{name(key)} must be a number; got {value!r}")
    arr = _validate.as_finite(name(key), value)
    if arr.ndim:
        raise InputError(f"{name(key)} must be one number; got {_validate._show(value)}")
    return float(arr)


def _positive(key, value, unit="") -> float:
    x = _number(key, value)
    if x <= 0:
        raise InputError(f"{name(key)} must be > 0{unit}; got {x:g}")
    return x


def _in_range(key, value, lo, hi, unit="", lo_closed=False) -> float:
    x = _number(key, value)
    if (x < lo if lo_closed else x <= lo) or x >= hi:
        bracket = "[" if lo_closed else "("
        raise InputError(f"{name(key)} must lie in {bracket}{lo:g}, {hi:g}){unit}; got {x:g}")
    return x


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= AGREE * max(abs(a), abs(b))


def _pair(obj, first, second, derive, inverse, why) -> None:
    """Fill the missing one of two forms of a quantity; refuse two that disagree."""
    a, b = getattr(obj, first), getattr(obj, second)
    if a is not None and b is not None:
        if not _agree(derive(a), b):
            raise InputError(
                f"{name(first)} = {a:g} and {name(second)} = {b:g} disagree ({why}: "
                f"{a:g} means {derive(a):.6g}); give one of them"
            )
    elif a is not None:
        object.__setattr__(obj, second, derive(a))
    elif b is not None:
        object.__setattr__(obj, first, inverse(b))


@dataclass(frozen=True)
class Hopper:
    """A hopper: its geometry, outlet, fill, wall friction and gravity.

    Parameters
    ----------
    geometry : Cone or Wedge, or 'cone' / 'wedge'
        The shape with its half-angle ``alpha`` [deg] (a name alone: 30 deg).
    outlet : float, optional
        The outlet size [m]: a cone's diameter ``D_o``, a wedge's slot width ``B``.
    slot_length : float, optional
        A wedge's slot length ``L`` [m] (``W`` in kg/s is for it; without it rates are per
        metre). Given in the Wedge (``Wedge(30, length=L)``) or here, not differently.
    r1 : float, optional
        Where the flat top of the material meets the wall, over ``r0`` [-], in (1, 1e6].
    fill_height : float, optional
        Height of that top above the outlet [m]; ``(r1 - 1) r0 cos alpha``.
    wall_friction : float, optional
        Wall friction coefficient ``tan phi_w`` [-] between this wall and the material,
        >= 0 (for the DEM, the particle-wall contact friction).
    wall_friction_angle_deg : float, optional
        The same as the angle ``phi_w`` [deg], in [0, 90).
    g : float
        Gravitational acceleration [m/s^2], default 9.80665.
    bin : float, optional
        The bin above the hopper [m]: a cone's cylinder diameter ``D_b``, a wedge's bin
        width ``B_b`` (``Hopper.cone(..., bin_diameter=...)``, ``Hopper.wedge(...,
        bin_width=...)``); wider than the outlet. Needs ``bin_height``.
    bin_height : float, optional
        The height of the bin's wall above the hopper section [m], > 0. Needs ``bin``.

    Examples
    --------
    >>> h = Hopper.cone(30.0, outlet_diameter=0.032, r1=10.0)
    >>> round(h.r0, 4), round(h.fill_height, 5), round(h.r1_axis, 4)
    (0.032, 0.24942, 8.6603)
    >>> Hopper.wedge(30.0, outlet_width=0.1, slot_length=1.0).geometry
    Wedge(half_angle_deg=30.0, length=1.0)
    >>> s = Hopper.cone(30.0, outlet_diameter=0.032, bin_diameter=0.2, bin_height=0.3)
    >>> round(s.transition_height, 5), round(s.silo_height, 5)
    (0.14549, 0.44549)
    """

    geometry: _Geometry = DEFAULT
    outlet: float | None = None
    slot_length: float | None = None
    r1: float | None = None
    fill_height: float | None = None
    wall_friction: float | None = None
    wall_friction_angle_deg: float | None = None
    g: float = G_STANDARD
    bin: float | None = None
    bin_height: float | None = None

    def __post_init__(self):
        fill_given = self.fill_height is not None
        self._set_geometry()
        if self.outlet is not None:
            object.__setattr__(self, "outlet", _positive(self.geometry.outlet_option,
                                                          self.outlet, " m"))  # fmt: skip
        self._set_fill()
        self._set_bin()
        self._set_wall()
        object.__setattr__(self, "g", _positive("g", self.g, " m/s^2"))
        # possible but unusual values: warned about once every refusal has had its say
        plausibility.check(self.geometry.outlet_option, self.outlet, "outlet")
        plausibility.check("slot_length", self.slot_length)
        plausibility.check("fill_height", self.fill_height if fill_given else None)
        bin_key = "bin_" + self.geometry.outlet_option.removeprefix("outlet_")
        plausibility.check(bin_key, self.bin, "bin")
        plausibility.check("bin_height", self.bin_height)

    def _set_geometry(self) -> None:
        geo = self.geometry
        if isinstance(geo, str):
            if geo not in GEOMETRIES:
                raise InputError(
                    f"unknown geometry {geo!r} ({source('geometry')}); allowed: cone, wedge"
                )
            geo = GEOMETRIES[geo]()
        elif not isinstance(geo, _Geometry):
            raise InputError(
                f"{name('geometry')} must be a Cone, a Wedge, 'cone' or 'wedge'; "
                f"got {type(geo).__name__}"
            )
        length = self.slot_length
        if length is not None:
            length = _positive("slot_length", length, " m")
            if not geo.per_length:
                raise InputError(f"{name('slot_length')} is a wedge's; a cone has none")
            if geo.length is not None and not _agree(geo.length, length):
                raise InputError(
                    f"{name('slot_length')} = {length:g} m disagrees with the wedge's length "
                    f"{geo.length:g} m; give it once"
                )
        elif geo.per_length:
            length = geo.length
        if geo.per_length and geo.length != length:
            geo = Wedge(geo.half_angle_deg, length=length)
        object.__setattr__(self, "geometry", geo)
        object.__setattr__(self, "slot_length", length)

    def _set_fill(self) -> None:
        if self.r1 is not None:
            r1 = _number("r1", self.r1)
            if not 1 < r1 <= R1_MAX:
                raise InputError(f"{name('r1')} must lie in (1, {R1_MAX:g}]; got {r1:g}")
            object.__setattr__(self, "r1", r1)
        if self.fill_height is not None:
            object.__setattr__(self, "fill_height",
                               _positive("fill_height", self.fill_height, " m"))  # fmt: skip
        if self.outlet is None:
            return
        r0, cos, apex = self.r0, math.cos(self.alpha), self.apex_depth
        _pair(
            self, "r1", "fill_height",
            lambda r1: r1 * r0 * cos - apex, lambda h: (h + apex) / (r0 * cos),
            f"the top meets the wall at r1 r0 from the apex, r0 = {r0:.6g} m",
        )  # fmt: skip
        if self.fill_height is not None and not 1 < self.r1 <= R1_MAX:
            raise InputError(
                f"{name('fill_height')} = {self.fill_height:g} m puts the top at r1 = "
                f"{self.r1:.6g}; allowed: r1 in (1, {R1_MAX:g}], fill heights up to "
                f"{R1_MAX * r0 * cos - apex:.4g} m"
            )

    def _set_bin(self) -> None:
        """The bin: both its size and its height, a bin wider than the hopper's outlet
        (the hopper's top meets the bin's wall), and a fill it holds."""
        key = "bin_" + self.geometry.outlet_option.removeprefix("outlet_")
        if self.bin is not None:
            object.__setattr__(self, "bin", _positive(key, self.bin, " m"))
        if self.bin_height is not None:
            object.__setattr__(self, "bin_height", _positive("bin_height", self.bin_height,
                                                              " m"))  # fmt: skip
        if (self.bin is None) != (self.bin_height is None):
            given, missing = (key, "bin_height") if self.bin is not None else ("bin_height", key)
            raise InputError(f"{name(given)} needs {source(missing)} too: a bin has a "
                             f"{'height' if missing == 'bin_height' else 'size'}")  # fmt: skip
        if self.bin is None or self.outlet is None:
            return
        if self.bin <= self.outlet:
            raise InputError(
                f"{name(key)} = {self.bin:g} m is not wider than the hopper's outlet "
                f"({self.outlet:g} m): the hopper's top meets the bin's wall, so the bin must "
                "be wider than the outlet"
            )
        top = self.silo_height
        r1_top = (self.transition_height + self.apex_depth) / (self.r0 * math.cos(self.alpha))
        if r1_top > R1_MAX:
            raise InputError(
                f"{name(key)} = {self.bin:g} m puts the hopper's top at r1 = {r1_top:.4g}; "
                f"allowed: r1 up to {R1_MAX:g} (a bin up to {self.outlet * R1_MAX:.4g} m wide)"
            )
        if not math.isfinite(top):
            raise InputError(f"{name('bin_height')} = {self.bin_height:g} m is too tall")
        if self.fill_height is not None and self.fill_height > top * (1 + AGREE):
            from .silo import beyond

            shown, limit = beyond(self.fill_height, top)
            raise InputError(
                f"{name('fill_height')} = {shown} m is more than the silo holds: "
                f"its top is {limit} m above the outlet (hopper and bin)"
            )

    def _set_wall(self) -> None:
        if self.wall_friction is not None:
            tan = _number("wall_friction", self.wall_friction)
            if tan < 0:
                raise InputError(f"{name('wall_friction')} must be >= 0; got {tan:g}")
            object.__setattr__(self, "wall_friction", tan)
        if self.wall_friction_angle_deg is not None:
            angle = _in_range("wall_friction_angle_deg", self.wall_friction_angle_deg,
                              0.0, 90.0, " deg", lo_closed=True)  # fmt: skip
            object.__setattr__(self, "wall_friction_angle_deg", angle)
        _pair(
            self, "wall_friction", "wall_friction_angle_deg",
            lambda t: math.degrees(math.atan(t)), lambda a: math.tan(math.radians(a)),
            "tan phi_w and phi_w",
        )  # fmt: skip

    # --- constructors and changes ----------------------------------------------------
    @classmethod
    def cone(cls, half_angle_deg: float, outlet_diameter: float | None = None,
             bin_diameter: float | None = None, **fields):  # fmt: skip
        """A conical hopper of half-angle ``half_angle_deg`` [deg] and outlet diameter [m],
        with a cylindrical bin of diameter ``bin_diameter`` [m] (and ``bin_height``) above
        it if given."""
        return cls(Cone(half_angle_deg), outlet_diameter, bin=bin_diameter, **fields)

    @classmethod
    def wedge(cls, half_angle_deg, outlet_width=None, slot_length=None, bin_width=None,
              **fields):  # fmt: skip
        """A wedge hopper: half-angle [deg], slot width [m] and slot length [m], with a
        rectangular bin of width ``bin_width`` [m] (and ``bin_height``) above it if given."""
        return cls(Wedge(half_angle_deg), outlet_width, slot_length, bin=bin_width, **fields)

    def replace(self, **changes) -> Hopper:
        """A copy with ``changes``. A changed form of a pair (``r1`` / ``fill_height``,
        ``wall_friction`` / ``wall_friction_angle_deg``) replaces the other form; a changed
        geometry or outlet keeps ``r1`` and recomputes the fill height."""
        pairs = (("r1", "fill_height"), ("wall_friction", "wall_friction_angle_deg"))
        for a, b in (*pairs, *((b, a) for a, b in pairs)):
            if a in changes and b not in changes:
                changes[b] = None
        moved = "geometry" in changes or "outlet" in changes
        if moved and "r1" not in changes and "fill_height" not in changes and self.r1:
            changes["fill_height"] = None  # keep r1; the fill height follows
        if "geometry" in changes and "slot_length" not in changes:
            geo = changes["geometry"]
            keep = geo == "wedge" or (isinstance(geo, Wedge) and geo.length is None)
            changes["slot_length"] = self.slot_length if keep else None
        return _replace(self, changes)

    # --- derived quantities ----------------------------------------------------------
    @property
    def name(self) -> str:
        """``'cone'`` or ``'wedge'``."""
        return self.geometry.name

    @property
    def half_angle_deg(self) -> float:
        """The geometry's half-angle ``alpha`` [deg]."""
        return self.geometry.half_angle_deg

    @property
    def alpha(self) -> float:
        """Half-angle [rad]."""
        return self.geometry.alpha

    @property
    def outlet_diameter(self) -> float | None:
        """A cone's outlet diameter [m] (None for a wedge)."""
        return self.outlet if self.geometry.axisymmetric else None

    @property
    def outlet_width(self) -> float | None:
        """A wedge's slot width [m] (None for a cone)."""
        return None if self.geometry.axisymmetric else self.outlet

    @property
    def r0(self) -> float | None:
        """Radius of the outlet's rim from the virtual apex, ``outlet / (2 sin alpha)`` [m]:
        the arch radius of the radial theories."""
        return None if self.outlet is None else float(self.geometry.arch_radius(self.outlet))

    @property
    def apex_depth(self) -> float | None:
        """Depth of the virtual apex below the outlet plane, ``r0 cos alpha`` [m]."""
        return None if self.outlet is None else self.outlet / 2 / math.tan(self.alpha)

    @property
    def r1_axis(self) -> float | None:
        """Where the flat top crosses the axis, over ``r0``: ``r1 cos alpha`` [-]."""
        return None if self.r1 is None else self.r1 * math.cos(self.alpha)

    @property
    def bin_diameter(self) -> float | None:
        """A cone's bin (cylinder) diameter [m] (None for a wedge or without a bin)."""
        return self.bin if self.geometry.axisymmetric else None

    @property
    def bin_width(self) -> float | None:
        """A wedge's bin width [m] (None for a cone or without a bin)."""
        return None if self.geometry.axisymmetric else self.bin

    @property
    def transition_height(self) -> float | None:
        """Height of the hopper's top, where its wall meets the bin's, above the outlet:
        ``(D_b - D_o) / (2 tan alpha)`` [m] (None without a bin)."""
        if self.bin is None or self.outlet is None:
            return None
        return (self.bin - self.outlet) / (2 * math.tan(self.alpha))

    @property
    def silo_height(self) -> float | None:
        """Height of the bin's top above the outlet [m] (None without a bin)."""
        top = self.transition_height
        return None if top is None else top + self.bin_height

    def describe(self) -> str:
        """E.g. ``30-degree cone, outlet diameter 0.032 m``."""
        parts = [self.geometry.describe()]
        if self.outlet is not None:
            parts.append(f"{self.geometry.outlet_name} {self.outlet:g} m")
        if self.slot_length is not None:
            parts.append(f"slot length {self.slot_length:g} m")
        if self.bin is not None:
            kind = "cylinder" if self.geometry.axisymmetric else "bin width"
            parts.append(f"{kind} {self.bin:g} m x {self.bin_height:g} m high")
        return ", ".join(parts)


@dataclass(frozen=True)
class Material:
    """A granular material: its particles, its packing and its bulk friction.

    Parameters
    ----------
    particle_diameter : float, optional
        ``d`` [m], > 0.
    particle_density : float, optional
        ``rho_p`` [kg/m^3], the grains' material, > 0.
    solids_fraction : float, optional
        ``phi`` [-], in (0, 1). Where a theory needs it and it is not given, the theory
        says what it uses (the Sun & Sundaresan ``phi_c(mu)`` in :func:`~hopperflow.compare`).
    bulk_density : float, optional
        ``rho_b = phi rho_p`` [kg/m^3] of the packed material, > 0.
    particle_friction : float, optional
        ``mu`` [-], the particle-particle friction coefficient, >= 0.
    internal_friction_angle_deg : float, optional
        ``delta`` [deg], the effective angle of internal friction, in (0, 90).
    stagnant_zone_angle_deg : float, optional
        ``beta_d`` [deg] of Rose & Tanaka (1956), in (0, 90); 45 where it is not known.
    beverloo_c, beverloo_k : float
        Beverloo's discharge coefficient (0.58) and empty-annulus coefficient (1.5, for
        spheres; Beverloo, Leniger & van de Velde 1961) [-].
    flow_function : hopperflow.stress_field.jenike.FlowFunction, optional
        Unconfined yield strength against consolidation stress (Jenike's outlet design).
    mu_i : MuIParameters
        The mu(I) parameter set; default the glass beads of Jop, Forterre & Pouliquen
        (2006), ``materials.mu_i.JOP_2006_GLASS_BEADS``.
    solids_fraction_source : str, optional
        Where the solids fraction came from when it was not given itself (e.g. the
        ``phi_max`` of a material set, :mod:`hopperflow.materials.sets`); outputs say it.
    phi_i : PhiI, optional
        The dilatancy law ``phi(I)`` of a material set that measured one
        (:class:`hopperflow.materials.sets.PhiI`): the 2-D continuum's dilatant row in
        :func:`~hopperflow.compare` takes it.

    Examples
    --------
    >>> m = Material(particle_density=2500.0, solids_fraction=0.6, particle_friction=0.3)
    >>> m.bulk_density, m.mu
    (1500.0, 0.3)
    """

    particle_diameter: float | None = None
    particle_density: float | None = None
    solids_fraction: float | None = None
    bulk_density: float | None = None
    particle_friction: float | None = None
    internal_friction_angle_deg: float | None = None
    stagnant_zone_angle_deg: float | None = None
    beverloo_c: float = BEVERLOO_C
    beverloo_k: float = BEVERLOO_K
    flow_function: object | None = None
    mu_i: MuIParameters = JOP_2006_GLASS_BEADS
    solids_fraction_source: str | None = None
    phi_i: object | None = None

    def __post_init__(self):
        given = {f: getattr(self, f) for f in ("particle_diameter", "particle_density",
                                               "bulk_density")}  # fmt: skip
        self._check_numbers()
        self._set_densities()
        if self.flow_function is not None:
            from .stress_field.jenike import FlowFunction

            if not isinstance(self.flow_function, FlowFunction):
                raise InputError(f"{name('flow_function')} must be a jenike.FlowFunction")
        if not isinstance(self.mu_i, MuIParameters):
            raise InputError(f"{name('mu_i')} must be a materials.mu_i.MuIParameters")
        if self.phi_i is not None:
            from .materials.sets import PhiI

            if not isinstance(self.phi_i, PhiI):
                raise InputError(f"{name('phi_i')} must be a materials.sets.PhiI")
        for key, value in given.items():  # possible but unusual values: warned about
            plausibility.check(key, None if value is None else getattr(self, key))

    def _check_numbers(self) -> None:
        checks = {
            "particle_diameter": lambda k, v: _positive(k, v, " m"),
            "particle_density": lambda k, v: _positive(k, v, " kg/m^3"),
            "bulk_density": lambda k, v: _positive(k, v, " kg/m^3"),
            "solids_fraction": lambda k, v: _in_range(k, v, 0.0, 1.0),
            "particle_friction": _nonnegative,
            "internal_friction_angle_deg": lambda k, v: _in_range(k, v, 0.0, 90.0, " deg"),
            "stagnant_zone_angle_deg": lambda k, v: _in_range(k, v, 0.0, 90.0, " deg"),
            "beverloo_c": lambda k, v: _positive(k, v),
            "beverloo_k": lambda k, v: _in_range(k, v, 0.0, 5.0, lo_closed=True),
        }
        for key, check in checks.items():
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, check(key, value))

    def _set_densities(self) -> None:
        rho_p, phi, rho_b = self.particle_density, self.solids_fraction, self.bulk_density
        if rho_p is not None and phi is not None:
            derived = rho_p * phi
            if rho_b is not None and not _agree(derived, rho_b):
                raise InputError(
                    f"{name('bulk_density')} = {rho_b:g} kg/m^3 disagrees with "
                    f"{name('solids_fraction')} times {name('particle_density')} = "
                    f"{derived:.6g} kg/m^3; give two of the three"
                )
            object.__setattr__(self, "bulk_density", derived if rho_b is None else rho_b)
        elif rho_b is not None and rho_p is not None:
            if not rho_b < rho_p:
                raise InputError(
                    f"{name('bulk_density')} = {rho_b:g} kg/m^3 is not below "
                    f"{name('particle_density')} = {rho_p:g} kg/m^3 (their ratio is the solids "
                    "fraction, in (0, 1))"
                )
            if not rho_b / rho_p > 0:
                raise InputError(
                    f"{name('bulk_density')} = {rho_b:g} kg/m^3 over "
                    f"{name('particle_density')} = {rho_p:g} kg/m^3 gives a solids fraction "
                    "that underflows to 0; allowed: their ratio in (0, 1)"
                )
            object.__setattr__(self, "solids_fraction", rho_b / rho_p)
        elif rho_b is not None and phi is not None:
            if not math.isfinite(rho_b / phi):
                raise InputError(
                    f"{name('bulk_density')} = {rho_b:g} kg/m^3 over {name('solids_fraction')}"
                    f" = {phi:g} gives a particle density beyond the largest number; give a "
                    "larger solids fraction"
                )
            object.__setattr__(self, "particle_density", rho_b / phi)

    def replace(self, **changes) -> Material:
        """A copy with ``changes``; a changed particle density or solids fraction replaces
        the bulk density, a changed bulk density the solids fraction (unless given too)."""
        rho_p = changes.get("particle_density", self.particle_density)
        phi = changes.get("solids_fraction", self.solids_fraction)
        changed = "particle_density" in changes or "solids_fraction" in changes
        if changed and "bulk_density" not in changes and rho_p is not None and phi is not None:
            changes["bulk_density"] = None
        if "solids_fraction" in changes and "solids_fraction_source" not in changes:
            changes["solids_fraction_source"] = None  # a new phi: not the set's any more
        if "bulk_density" in changes and "solids_fraction" not in changes:
            if "particle_density" in changes or self.particle_density is not None:
                changes["solids_fraction"] = None
        return _replace(self, changes)

    @property
    def mu(self) -> float | None:
        """The particle friction coefficient (``particle_friction``)."""
        return self.particle_friction

    @property
    def delta_deg(self) -> float | None:
        """The effective angle of internal friction [deg]."""
        return self.internal_friction_angle_deg


def _replace(obj, changes: dict):
    """``dataclasses.replace``, without warning again about the fields it keeps."""
    kept = {f.name for f in dataclasses.fields(obj)} - {k for k, v in changes.items()
                                                         if v is not None}  # fmt: skip
    with plausibility.quiet(kept):
        return dataclasses.replace(obj, **changes)


def _nonnegative(key, value) -> float:
    x = _number(key, value)
    if x < 0:
        raise InputError(f"{name(key)} must be >= 0; got {x:g}")
    return x


__all__ = ["Hopper", "Material"]
