"""The inputs of a DEM hopper run, checked, with the defaults of published hopper DEM."""

from __future__ import annotations

import math
import warnings
from dataclasses import MISSING, dataclass, field, fields

from .. import _validate
from .._hopper import HopperShape
from .._names import name, source
from ..correlations import BEVERLOO_K, G_STANDARD
from ..errors import InputError

PROTOCOLS = {
    "rain": "discharged particles are put back at rest at free positions in a band above "
    "the free surface (steady discharge; the default)",
    "periodic": "discharged particles re-enter at the top with their velocity and their "
    "position across the outlet, as through a periodic boundary (lands the jet on the "
    "axis; raises W at low friction)",
    "drain": "discharged particles are removed: the hopper (or silo) drains until it is "
    "empty, or until no particle has left for clog_time (clogged)",
}

#: The clog time where none is given [s]: a run that has discharged nothing this long
#: while particles remain above the outlet ends as clogged.
CLOG_TIME = 1.0

#: Contacts resolved in fewer steps than this are refused (the explicit integration of a
#: Hertz contact loses its energy balance below it).
MIN_STEPS_PER_CONTACT = 5.0
#: The default time step resolves a contact in this many steps.
DEFAULT_STEPS_PER_CONTACT = 15.0
#: Outlets narrower than this many (largest) particle diameters are refused: they jam.
MIN_OUTLET_GRAINS = 3.0
#: Below this many diameters a warning: the outlet may jam intermittently.
WARN_OUTLET_GRAINS = 4.0
#: How the hopper is filled (:attr:`DEMInputs.fill`).
FILLS = {
    "random": "LAMMPS places the particles at random (create_atoms random) at a solids "
    "fraction of 0.3 over the hopper, in rounds with 50 ms of falling between them "
    "(the original fill; its cost grows as the square of the count)",
    "pack": "hopperflow places all particles at once, at random and free of overlaps "
    "(random sequential addition), at a solids fraction of 0.3 from the floor up to the "
    "height that holds them",
}
#: The smallest fill (:meth:`DEMInputs.min_particles`): a bed this many particle diameters
#: deep over the outlet, at this solids fraction (a poured bed's; the reference runs
#: measure 0.58-0.59).
MIN_BED_DEPTH = 3.0
MIN_BED_FRACTION = 0.6
#: ``fill='auto'`` is ``'random'`` up to this many particles (the runs it fills in a few
#: seconds, which stay reproducible as before) and ``'pack'`` above.
AUTO_RANDOM_FILL_MAX = 4000
#: Particle density [kg/m^3] where the material gives none (published hopper DEM).
DEFAULT_DENSITY = 2500.0


def tangential_damping_ratio(nu: float) -> float:
    """``sqrt(4 G*/E*)`` for like particles: ``sqrt(2 (1 - nu)/(2 - nu))`` (0.9075 at 0.3).

    >>> round(tangential_damping_ratio(0.3), 4)
    0.9075
    """
    return math.sqrt(2 * (1 - nu) / (2 - nu))


def hertz_contact_time(diameter, density, youngs_modulus, poisson_ratio, speed):
    """Duration of a head-on Hertz collision of two like spheres at relative ``speed``:
    ``2.868 (m*^2 / (R* E*^2 v))^(1/5)`` with ``m* = m/2``, ``R* = R/2`` and
    ``E* = E / (2 (1 - nu^2))`` (Johnson, Contact Mechanics, 1985, section 11.4).

    >>> round(hertz_contact_time(0.004, 2500.0, 5e6, 0.3, 1.0), 6)
    0.000538
    """
    m = density * math.pi / 6 * diameter**3
    E_star = youngs_modulus / (2 * (1 - poisson_ratio**2))
    return 2.868 * ((m / 2) ** 2 / (diameter / 4 * E_star**2 * speed)) ** 0.2


class _Checks:
    @staticmethod
    def positive(name, value, unit="") -> float:
        return float(_validate.positive(name, value, unit))

    @staticmethod
    def nonnegative(name, value) -> float:
        x = float(_validate.as_finite(name, value))
        if x < 0:
            raise InputError(f"{name} must be >= 0; got {x:g}")
        return x


@dataclass(frozen=True)
class DEMInputs(HopperShape):
    """One DEM hopper: geometry, particles, contact model, protocol and numerics.

    Lengths in m, times in s, SI throughout. ``outlet`` is the outlet diameter of a cone
    or the slot width of a wedge; a wedge is periodic along its slot over
    ``periodic_depth`` (numerics, default 8 particle diameters; not the hopper's physical
    slot length, to which :func:`hopperflow.theories` and ``dem run`` convert the rate per
    unit length). ``wall_friction`` defaults to the
    particle friction ``mu``; ``timestep`` to the Hertz contact time at the free-fall
    speed over the hopper's height divided by 15; ``height`` (outlet to the top of the
    walls) to what holds the particles at a loose solids fraction of 0.3.
    ``time`` is the simulated discharge time after the outlet opens.

    Attributes
    ----------
    mu : float
        Particle-particle friction coefficient [-].
    alpha_deg : float
        Hopper half-angle [deg].
    outlet : float
        A cone's outlet diameter or a wedge's slot width [m].
    particle_diameter : float
        Mean particle diameter ``d`` [m].
    geometry : str
        ``'cone'`` or ``'wedge'``.
    particles : int
        Number of particles.
    time : float
        Simulated discharge time after the outlet opens [s].
    protocol : str
        What happens to discharged particles: ``'rain'``, ``'periodic'`` or ``'drain'``.
    seed : int
        Random seed.
    size_spread : float
        Diameters uniform in ``d (1 +- size_spread)`` [-].
    density : float
        Particle density [kg/m^3].
    youngs_modulus : float
        Young's modulus ``E`` of the Hertz contact [Pa].
    poisson_ratio : float
        Poisson ratio [-].
    restitution : float
        Coefficient of restitution [-].
    wall_friction : float or None
        Particle-wall friction coefficient [-] (None: ``mu``).
    timestep : float or None
        Time step [s] (None: the Hertz contact time over 15).
    height : float or None
        Height of the simulated walls above the outlet [m] (None: from the count).
    periodic_depth : float or None
        A wedge's periodic depth along its slot [m] (None: 8 particle diameters).
    recycle_interval : float
        Simulated time between recyclings of the discharged particles [s].
    sample_interval : float
        Simulated time between samples of the radial profiles [s].
    bin_width : float
        Width of the radial bins of the profiles, in particle diameters.
    sector_fraction : float
        The profiles' bins span theta up to this fraction of the half-angle [-].
    beverloo_k : float
        Beverloo's empty annulus ``k`` of the run's C [-].
    g : float
        Gravitational acceleration [m/s^2].
    fill : str
        How the hopper is filled: ``'auto'``, ``'random'`` or ``'pack'``.
    checkpoint_interval : float or None
        Simulated time between checkpoints [s] (None: a quarter of ``time``).
    bin : float or None
        A silo: the diameter of the cylindrical bin above a cone, or the width of the
        rectangular bin above a wedge [m] (None: a hopper). Needs ``bin_height`` and the
        ``'drain'`` protocol; the fill is packed.
    bin_height : float or None
        The bin's height above the hopper section [m]. The simulated bin wall reaches
        higher where the loose packed fill needs it (the settled fill is reported).
    clog_time : float or None
        A run that has discharged nothing for this long while particles remain above
        the outlet ends as clogged [s] (None: 1 s), whatever its protocol.
    """

    mu: float
    alpha_deg: float
    outlet: float
    particle_diameter: float
    geometry: str = "cone"
    particles: int = 3000
    time: float = 0.5
    protocol: str = "rain"
    seed: int = 1
    size_spread: float = 0.0
    density: float = DEFAULT_DENSITY
    youngs_modulus: float = 5e6
    poisson_ratio: float = 0.3
    restitution: float = 0.5
    wall_friction: float | None = None
    timestep: float | None = None
    height: float | None = None
    periodic_depth: float | None = None
    recycle_interval: float = 0.01
    sample_interval: float = 0.02
    bin_width: float = 1.0
    sector_fraction: float = 0.5
    beverloo_k: float = BEVERLOO_K
    g: float = G_STANDARD
    fill: str = "auto"
    checkpoint_interval: float | None = None
    bin: float | None = None
    bin_height: float | None = None
    clog_time: float | None = None
    _checked: bool = field(default=False, repr=False, compare=False)

    def __post_init__(self):
        if self._checked:
            return
        self._geometry_name()  # a Cone or Wedge: its name, the same angle
        self._check_choices()
        self._check_hopper_and_material()
        self._check_contact_and_numerics()
        self._check_outlet()
        self._check_depth_and_height()
        self._check_bin()
        self._check_enough_particles()
        self._check_time_step()
        self._check_fill_and_checkpoints()
        object.__setattr__(self, "_checked", True)

    def _check_choices(self) -> None:
        if self.geometry not in ("cone", "wedge"):
            raise InputError(f"unknown geometry {self.geometry!r}; allowed: cone, wedge")
        if self.protocol not in PROTOCOLS:
            raise InputError(
                f"unknown protocol {self.protocol!r}; allowed: " + ", ".join(PROTOCOLS)
            )
        if not isinstance(self.particles, int) or isinstance(self.particles, bool):
            raise InputError(f"{name('particles')} must be a whole number; got {self.particles!r}")
        if not 10 <= self.particles <= 2_000_000:
            raise InputError(f"{name('particles')} must lie in [10, 2000000]; got {self.particles}")
        if not isinstance(self.seed, int) or not 1 <= self.seed < 2**31 - 1:
            raise InputError(
                f"{name('seed')} must be a whole number in [1, 2^31 - 2]; got {self.seed!r}"
            )

    def _check_hopper_and_material(self) -> None:
        v = _Checks
        v.nonnegative(name("particle_friction"), self.mu)
        if self.wall_friction is not None:
            v.nonnegative(name("wall_friction"), self.wall_friction)
        a = float(self.alpha_deg)
        if not (math.isfinite(a) and 0 < a < 90):
            raise InputError(f"{name('half_angle_deg')} must lie in (0, 90) deg; got {a:g}")
        v.positive(name("particle_diameter"), self.particle_diameter, " m")
        v.positive(name(f"outlet_{'diameter' if self.geometry == 'cone' else 'width'}"),
                   self.outlet, " m")  # fmt: skip
        v.positive(name("particle_density"), self.density, " kg/m^3")
        v.positive(name("g"), self.g, " m/s^2")
        if not 0 <= self.beverloo_k < 5:
            raise InputError(f"{name('beverloo_k')} must lie in [0, 5); got {self.beverloo_k:g}")

    def _check_contact_and_numerics(self) -> None:
        v = _Checks
        v.positive(name("youngs_modulus"), self.youngs_modulus, " Pa")
        if not 0 <= self.poisson_ratio < 0.5:
            raise InputError(
                f"{name('poisson_ratio')} must lie in [0, 0.5); got {self.poisson_ratio:g}"
            )
        if not 0 < self.restitution <= 1:
            raise InputError(f"{name('restitution')} must lie in (0, 1]; got {self.restitution:g}")
        if not 0 <= self.size_spread < 0.5:
            raise InputError(
                f"{name('size_spread')} must lie in [0, 0.5); got {self.size_spread:g}"
            )
        v.positive(name("time"), self.time, " s")
        v.positive("recycle interval", self.recycle_interval, " s")
        v.positive("sample interval", self.sample_interval, " s")
        if not 0.25 <= self.bin_width <= 20:
            raise InputError(
                f"bin width must lie in [0.25, 20] particle diameters; got {self.bin_width:g}"
            )
        if not 0 < self.sector_fraction <= 1:
            raise InputError(
                "sector fraction (of the half-angle) must lie in (0, 1]; got "
                f"{self.sector_fraction:g}"
            )
        if self.recycle_interval > self.time:
            raise InputError("the recycle interval is longer than the simulated time")

    def _check_outlet(self) -> None:
        ratio = self.outlet / self.d_max
        if ratio < 2:
            raise InputError(
                f"the outlet ({self.outlet:g} m) is {ratio:.2g} particle diameters wide; below "
                "2 it cannot discharge at all (allowed: >= 3)"
            )
        if ratio < MIN_OUTLET_GRAINS:
            # refused before the engine starts: such a run jams within a few arches and
            # ends without a rate, after minutes of simulation (Zuriguel et al. 2005)
            raise InputError(
                f"the outlet ({self.outlet:g} m) is {ratio:.2g} particle diameters wide: "
                f"arches jam it (allowed: >= {MIN_OUTLET_GRAINS:g} diameters)"
            )
        if ratio < WARN_OUTLET_GRAINS:
            warnings.warn(
                f"the outlet is only {ratio:.2g} particle diameters wide: it may jam "
                f"(arches form below about {WARN_OUTLET_GRAINS:g} diameters)",
                stacklevel=4,
            )

    def _check_depth_and_height(self) -> None:
        v = _Checks
        if self.periodic_depth is not None:
            v.positive("periodic depth", self.periodic_depth, " m")
            if self.geometry != "wedge":
                raise InputError("the periodic depth is a wedge's (DEM numerics); a cone has none")
            if self.periodic_depth < 3 * self.d_max:
                raise InputError(
                    f"periodic depth {self.periodic_depth:g} m is under 3 particle diameters; "
                    "the periodic slot needs at least 3"
                )
        if self.height is not None:
            v.positive("wall height", self.height, " m")
            fits = self.capacity(self.height)
            if self.fill_method != "pack" and self.particles > fits:  # pack: its own check
                raise InputError(
                    f"{self.particles} particles do not fit a hopper {self.height:g} m high "
                    f"(at most {fits} at the filling solids fraction 0.3); allowed: fewer "
                    "particles or a taller hopper"
                )

    def _check_bin(self) -> None:
        """A silo's bin: both its size and height, wider than the outlet, drained, packed."""
        what = "bin diameter" if self.geometry == "cone" else "bin width"
        self._check_clog_time()
        if self.bin is None and self.bin_height is None:
            return
        if self.bin is None or self.bin_height is None:
            given, missing = (what, "bin height") if self.bin is not None else ("bin height", what)
            raise InputError(f"a silo's {given} needs its {missing} too")
        for label, v in ((what, self.bin), ("bin height", self.bin_height)):
            if isinstance(v, bool):
                raise InputError(f"{label} must be a length in m; got {v!r}")
            _Checks.positive(label, v, " m")
        if self.bin <= self.outlet + 2 * self.d_max:
            raise InputError(
                f"the {what} ({self.bin:g} m) must exceed the outlet ({self.outlet:g} m) by "
                "more than two particle diameters"
            )
        if self.protocol != "drain":
            raise InputError(
                f"a silo is drained: protocol {self.protocol!r} refills a hopper; allowed: drain"
            )
        if self.fill == "random":
            raise InputError("a silo is filled packed: allowed fill: pack or auto")
        if self.height is not None:
            raise InputError(
                "a silo's walls are its hopper section and bin: give the bin height, not the "
                "wall height"
            )
        top = self.transition_height + self.bin_height
        holds = math.floor(self.volume_below(top) * MIN_BED_FRACTION / self.mean_particle_volume())
        if self.particles > holds:
            raise InputError(
                f"{self.particles} particles settled at a solids fraction of "
                f"{MIN_BED_FRACTION:g} stand above the silo's top ({top:.4g} m above the "
                f"outlet); allowed: at most {holds} particles, or a taller bin"
            )

    def _check_clog_time(self) -> None:
        """Long enough for a grain to fall clear of the outlet."""
        if self.clog_time is None:
            return
        if isinstance(self.clog_time, bool):
            raise InputError(f"clog time must be a number of seconds; got {self.clog_time!r}")
        c = _Checks.positive("clog time", self.clog_time, " s")
        low = self.min_clog_time
        if c < low:
            raise InputError(
                f"clog time {c:g} s is shorter than a grain takes to fall clear of the outlet "
                f"and be counted; allowed: at least {low:.3g} s"
            )

    @property
    def min_clog_time(self) -> float:
        """The shortest clog time [s]: five recycle intervals, and four times the fall
        from the outlet to where a grain is counted as gone (3 diameters below it)."""
        fall = math.sqrt(2 * 3.0 * self.d_max / self.g)
        return max(5 * self.recycle_interval, 4 * fall)

    @property
    def clog_after(self) -> float:
        """The clog time used [s]: ``clog_time``, else 1 s."""
        return CLOG_TIME if self.clog_time is None else float(self.clog_time)

    @property
    def transition_height(self) -> float | None:
        """A silo: the height above the outlet where the hopper's wall meets the bin's
        [m], ``(D_b - D_o) / (2 tan alpha)``; None for a hopper."""
        if self.bin is None:
            return None
        return (self.bin - self.outlet) / (2 * math.tan(self.alpha))

    def min_particles(self) -> int:
        """The fewest particles that form a flow: enough to bury the outlet under a bed
        :data:`MIN_BED_DEPTH` particle diameters deep at the solids fraction
        :data:`MIN_BED_FRACTION` of a poured bed (fewer fall through as a dilute spray,
        and the fill never settles)."""
        h = MIN_BED_DEPTH * self.particle_diameter
        return math.ceil(self.volume_below(h) * MIN_BED_FRACTION / self.mean_particle_volume())

    def _check_enough_particles(self) -> None:
        need = self.min_particles()
        if self.particles < need:
            raise InputError(
                f"particles = {self.particles} is too few to form a flow out of this hopper; "
                f"allowed: at least {need} (a bed {MIN_BED_DEPTH:g} particle diameters deep "
                f"over the outlet at a solids fraction of {MIN_BED_FRACTION:g})"
            )

    def _check_time_step(self) -> None:
        dt = self.dt
        limit = self.contact_time / MIN_STEPS_PER_CONTACT
        if not dt <= limit:
            raise InputError(
                f"time step {dt:g} s is above the stable limit {limit:.3g} s (a Hertz "
                f"contact of {self.contact_time:.3g} s resolved in at least "
                f"{MIN_STEPS_PER_CONTACT:g} steps)"
            )
        if self.steps(self.time) > 50_000_000:
            raise InputError("the run needs over 5e7 time steps; shorten it or raise the time step")

    def _check_fill_and_checkpoints(self) -> None:
        """The fill method, that a given height holds the packed fill, and the checkpoint
        interval (a positive whole number of recycle intervals, within the run)."""
        if self.fill not in ("auto", *FILLS):
            raise InputError(f"unknown fill {self.fill!r}; allowed: auto, " + ", ".join(FILLS))
        if self.height is not None and self.fill_method == "pack":
            from .fill import pack_capacity

            fits = pack_capacity(self, self.height)
            if self.particles > fits:
                raise InputError(
                    f"{self.particles} particles do not fit a hopper {self.height:g} m high "
                    f"(at most {fits} in the packed fill, at a solids fraction of 0.3); "
                    "allowed: fewer particles or a taller hopper"
                )
        if self.checkpoint_interval is not None:
            c = _Checks.positive("checkpoint interval", self.checkpoint_interval, " s")
            if c > self.time:
                raise InputError(
                    f"the checkpoint interval {c:g} s is longer than the run ({self.time:g} s); "
                    f"allowed: (0, {self.time:g}] s"
                )
            if c < self.recycle_interval:
                raise InputError(
                    f"the checkpoint interval {c:g} s is shorter than the recycle interval "
                    f"({self.recycle_interval:g} s); allowed: [{self.recycle_interval:g}, "
                    f"{self.time:g}] s"
                )

    @property
    def fill_method(self) -> str:
        """``'random'`` or ``'pack'`` (see :data:`FILLS`; ``'auto'`` resolved)."""
        if self.fill != "auto":
            return self.fill
        if self.bin is not None:
            return "pack"
        return "random" if self.particles <= AUTO_RANDOM_FILL_MAX else "pack"

    @property
    def checkpoint_every(self) -> int:
        """Recycle intervals between checkpoints: the given interval, or a quarter of the
        run (a few checkpoints a run)."""
        every = self.checkpoint_interval if self.checkpoint_interval is not None else self.time / 4
        return max(1, round(every / self.recycle_interval))

    # --- derived quantities --------------------------------------------------------------
    @property
    def d_max(self) -> float:
        """The largest particle diameter [m]."""
        return self.particle_diameter * (1 + self.size_spread)

    @property
    def d_min(self) -> float:
        """The smallest particle diameter [m]."""
        return self.particle_diameter * (1 - self.size_spread)

    @property
    def mu_wall(self) -> float:
        """The particle-wall friction used: ``wall_friction``, else ``mu`` [-]."""
        return self.mu if self.wall_friction is None else float(self.wall_friction)

    @property
    def slot(self) -> float:
        """Periodic depth of a wedge [m] (``periodic_depth``, default 8 particle diameters)."""
        if self.periodic_depth is None:
            return 8 * self.particle_diameter
        return float(self.periodic_depth)

    def mean_particle_volume(self) -> float:
        d, s = self.particle_diameter, self.size_spread
        # <d^3> of a uniform d(1 + s u), u in [-1, 1]: d^3 (1 + s^2)
        return math.pi / 6 * d**3 * (1 + s * s)

    def volume_below(self, h: float) -> float:
        """Volume of the hopper (or silo) between the outlet and height ``h`` above it."""
        top = self.transition_height
        if top is not None and h > top:
            section = self.bin * (self.slot if self.geometry == "wedge" else math.pi * self.bin / 4)
            return self.volume_below(top) + section * (h - top)
        t = math.tan(self.alpha)
        if self.geometry == "wedge":
            return self.slot * h * (self.outlet + h * t)
        a = self.apex_depth
        return math.pi / 3 * t * t * ((h + a) ** 3 - a**3)

    def capacity(self, h: float, fraction: float = 0.3) -> int:
        return int(self.volume_below(h) * fraction / self.mean_particle_volume())

    @property
    def wall_height(self) -> float:
        """Height of the walls above the outlet [m]."""
        if self.height is not None:
            return float(self.height)
        if self.fill_method == "pack":
            from .fill import pack_wall_height

            if self.bin is not None:
                return max(self.transition_height + self.bin_height, pack_wall_height(self))
            return pack_wall_height(self)
        need = self.particles * self.mean_particle_volume() / 0.3
        lo, hi = 0.0, self.outlet
        while self.volume_below(hi) < need:
            hi *= 2
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.volume_below(mid) < need else (lo, mid)
        return hi + 6 * self.d_max  # room above the settled pile for the recycling band

    @property
    def contact_time(self) -> float:
        """Hertz contact time of the smallest particles at the free-fall speed over the
        hopper's height (the fastest impacts of the run) [s]."""
        v = math.sqrt(2 * self.g * self.wall_height)
        return hertz_contact_time(
            self.d_min, self.density, self.youngs_modulus, self.poisson_ratio, v
        )

    @property
    def dt(self) -> float:
        """The time step used [s]."""
        if self.timestep is not None:
            return _Checks.positive("time step", self.timestep, " s")
        return float(f"{self.contact_time / DEFAULT_STEPS_PER_CONTACT:.2g}")

    def steps(self, seconds: float) -> int:
        return max(1, round(seconds / self.dt))

    def to_dict(self) -> dict:
        """Plain JSON-able dict of the inputs, with the derived numerics resolved (but a
        silo's wall height, which follows from its bin and fill)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
        d.update(
            wall_friction=self.mu_wall,
            timestep=self.dt,
            height=self.wall_height if self.bin is None else None,
            # a recycling run's only where given and not the default (those stored before
            # it had none, and the default given is the same run)
            clog_time=self.clog_after
            if self.protocol == "drain"
            else (None if self.clog_after == CLOG_TIME else self.clog_after),
            periodic_depth=self.slot if self.geometry == "wedge" else None,
            fill=self.fill_method,
        )
        return d

    @classmethod
    def from_dict(cls, d: dict) -> DEMInputs:
        """The inputs from :meth:`to_dict` (a run directory's ``result.json``); the key
        ``slot_length`` of earlier run directories is read as ``periodic_depth``."""
        d = dict(d)
        if "slot_length" in d and "periodic_depth" not in d:
            d["periodic_depth"] = d.pop("slot_length")
        names = {f.name for f in fields(cls) if not f.name.startswith("_")}
        unknown = set(d) - names
        if unknown:
            raise InputError("unknown DEM inputs: " + ", ".join(sorted(unknown)))
        required = [
            f.name for f in fields(cls)
            if f.default is MISSING and f.default_factory is MISSING and f.init
        ]  # fmt: skip
        missing = [k for k in required if k not in d]
        if missing:
            raise InputError("the DEM inputs lack " + ", ".join(missing))
        # a run recorded before the fill was an input used LAMMPS' random fill
        return cls(**{"fill": "random", **d})

    def same_run(self, other: DEMInputs) -> bool:
        """Whether ``other`` simulates the same run (how often it checkpoints does not
        change what it simulates)."""
        return _identity(self) == _identity(other)

    def differences(self, other: DEMInputs) -> list[str]:
        """The names of the inputs that make ``other`` another run."""
        a, b = _identity(self), _identity(other)
        return [k for k in a if a[k] != b.get(k)]

    # --- the domain objects ------------------------------------------------------------
    @classmethod
    def from_domain(cls, hopper, material, **numerics) -> DEMInputs:
        """The run of a :class:`~hopperflow.domain.Hopper` (its half-angle and outlet; its
        wall friction, else the particle friction) filled with a
        :class:`~hopperflow.domain.Material` (its friction coefficient and particle
        diameter needed; particle density 2500 kg/m^3 where not given; its Beverloo k),
        with the ``numerics`` (``particles``, ``time``, ``protocol``, ``periodic_depth``,
        ``height``, ...). The fill is set by the particle count, not by the hopper's r1
        or fill height (the run measures its free surface); the hopper's slot length is
        not the periodic depth (a run's rate per unit length converts to it)."""
        needs = {
            "the outlet": hopper.outlet,
            f"the particle friction ({source('particle_friction')})": material.mu,
            f"the particle diameter ({source('particle_diameter')})": material.particle_diameter,
        }
        for what, value in needs.items():
            if value is None:
                raise InputError(f"a DEM run needs {what}")
        density = material.particle_density
        return cls(
            mu=material.mu, alpha_deg=hopper.half_angle_deg, outlet=hopper.outlet,
            particle_diameter=material.particle_diameter, geometry=hopper.name,
            density=DEFAULT_DENSITY if density is None else density,
            wall_friction=hopper.wall_friction, beverloo_k=material.beverloo_k, g=hopper.g,
            bin=hopper.bin, bin_height=hopper.bin_height, **numerics,
        )  # fmt: skip

    @property
    def hopper(self):
        """This run's :class:`~hopperflow.domain.Hopper` (its wall friction resolved)."""
        from ..domain import Hopper
        from ..geometry import GEOMETRIES

        return Hopper(GEOMETRIES[self.geometry](self.alpha_deg), self.outlet,
                      wall_friction=self.mu_wall, g=self.g, bin=self.bin,
                      bin_height=self.bin_height)  # fmt: skip

    @property
    def material(self):
        """This run's :class:`~hopperflow.domain.Material`."""
        from ..domain import Material

        return Material(particle_diameter=self.particle_diameter, particle_density=self.density,
                        particle_friction=self.mu, beverloo_k=self.beverloo_k)  # fmt: skip


#: Inputs that do not change what a run simulates.
NOT_THE_RUN = ("checkpoint_interval",)


def _identity(p: DEMInputs) -> dict:
    return {k: v for k, v in p.to_dict().items() if k not in NOT_THE_RUN}


__all__ = ["FILLS", "PROTOCOLS", "DEMInputs", "hertz_contact_time", "tangential_damping_ratio"]
