"""A hopper discharge in LAMMPS, driven in-process from Python.

The hopper's outlet is the plane ``z = 0``, its axis ``z``; the virtual apex lies
``apex_depth`` below. Walls: a LAMMPS ``region cone`` with both ends open (cone), or two
slanted ``region prism`` slabs with the box periodic along ``y`` (wedge), each a
``fix wall/gran/region`` with the particles' own contact model. Contacts: pair style
``granular``, ``hertz/material`` with damping from the restitution coefficient and
Mindlin tangential stiffness with Coulomb friction, the Hertz-Mindlin model of LIGGGHTS
(Thornton, Cummins & Cleary 2013 for the damping). Integration ``nve/sphere``.

Protocol: fill (:data:`~hopperflow.dem.inputs.FILLS`: particles placed at random, free
of overlaps, in the hopper above a temporary floor over the outlet), settle (until the
kinetic energy per particle is below ``1e-4 m g d``, however long a tall fill takes),
open (the floor removed), discharge for ``time`` with the recycling of
:data:`~hopperflow.dem.inputs.PROTOCOLS`. Every ``recycle_interval`` the run stops,
counts the particles that have fallen ``3 d`` below the outlet (the discharged mass),
recycles them, bins the particles across the outlet and along the axis
(:mod:`hopperflow.dem.outlet`), and every ``sample_interval`` it bins a snapshot by
radius (:mod:`hopperflow.dem.measure`) and on the 2-D grid of the field maps
(:mod:`hopperflow.dem.fields`).

LAMMPS' ``run`` blocks in C: the steps are run in pieces of about half a second of wall
time, so that SIGINT and SIGTERM are honoured within a second or so in every phase; the
run then writes a checkpoint (:mod:`hopperflow.dem.checkpoint`) and ends with the
signal's own exception. Checkpoints are also written after settling and every
``checkpoint_interval`` of discharge; a run built from one continues where it stopped.

Under ``mpiexec -n N`` every rank runs this same code: LAMMPS decomposes the domain, the
snapshots are gathered to every rank, and the recycling draws the same random numbers
on each, so all ranks agree; they agree on where to stop and on the pieces to run (an
MPI reduction); only rank 0 writes.
"""

from __future__ import annotations

import math
import signal
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .._signals import Deferred
from ..errors import InputError
from . import fields, measure, outlet
from ._engine import RunFailed, lammps_module
from .inputs import DEMInputs, tangential_damping_ratio

#: Particles this far below the outlet (in diameters) have left the hopper.
EXIT_DEPTH = 3.0
#: Wall time a piece of a LAMMPS run aims at [s] (how soon a signal is honoured).
PIECE_WALL_TIME = 0.5
#: Settling rounds [s of simulated time] and the kinetic energy (per particle, in m g d)
#: below which the packing counts as settled.
SETTLE_ROUND, SETTLE_KE = 0.02, 1e-4
#: Settling gives up after this many free-fall times over the walls' height (at least 2 s).
SETTLE_FALLS = 40.0


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived; raised at the next point where the run can stop."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


@dataclass
class RawRun:
    """What a run recorded, before the analysis of :mod:`hopperflow.dem.result`."""

    inputs: DEMInputs
    t: list = field(default_factory=list)  # s after opening, one per recycle interval
    discharged: list = field(default_factory=list)  # cumulative count
    discharged_mass: list = field(default_factory=list)  # cumulative kg
    in_hopper: list = field(default_factory=list)  # particles above the outlet plane
    kinetic_energy: list = field(default_factory=list)  # J
    total_mass: list = field(default_factory=list)  # kg of all particles, after recycling
    sample_t: list = field(default_factory=list)
    samples: list = field(default_factory=list)  # bin sums, one (fields, nbins) per sample
    field_samples: list = field(default_factory=list)  # grid sums, (SUMS, nr, ntheta) each
    bin_edges: np.ndarray | None = None
    grid: fields.Grid | None = None
    timings: dict = field(default_factory=dict)
    complete: bool = False
    status: str = "running"
    rank: int = 0
    ranks: int = 1
    periodic_replaced: int = 0
    opening_kinetic_energy: float = 0.0
    opening_mass: float = 0.0
    settled_surface_z: float | None = None
    history: list = field(default_factory=list)  # resumes and checkpoints, in words
    band_raised: float = 0.0  # how far the rain band had to reach above its top [m]
    surface_height: list = field(default_factory=list)  # drain: m, one per recycle interval
    filled_surface: float | None = None  # drain: the settled fill's surface [m]
    wall_filled: np.ndarray | None = None  # a silo: (2, bands) bin wall forces, settled
    wall_t: list = field(default_factory=list)  # a silo: the times of wall_samples
    wall_samples: list = field(default_factory=list)  # (2, bands) bin wall forces each
    clogged_at: float | None = None  # a clog: the last exit before nothing left [s]
    outlet: outlet.Layout | None = None  # the bins across the outlet and along the axis
    outlet_samples: list = field(default_factory=list)  # their sums, one per interval (t)


@dataclass(frozen=True)
class _Hopper:
    """The hopper in the simulation box: wall height, tan(alpha), outlet half-size, the
    half-size at the top of the walls, and the depth of the box below the outlet [m]."""

    height: float
    tan: float
    half: float
    top: float
    below: float


class HopperSimulation:
    """Build and run one hopper; :meth:`run` returns a :class:`RawRun`.

    ``progress(t, t_end, discharged)`` is called after every recycle interval (and
    ``progress.phase(text)``, where it exists, when a phase starts). ``store`` is the
    run directory's :class:`~hopperflow.dem.checkpoint.CheckpointStore` (None: no
    checkpoints); ``resume`` a :class:`~hopperflow.dem.checkpoint.Checkpoint` to go on
    from; ``on_checkpoint(raw)`` is called after each one is written (to write the
    partial results beside it).
    """

    def __init__(self, inputs: DEMInputs, progress=None, cmdargs=None, store=None,
                 resume=None, on_checkpoint=None):  # fmt: skip
        self.p = inputs
        self.progress = progress
        self.store, self.resume, self.on_checkpoint = store, resume, on_checkpoint
        self.rng = np.random.default_rng(inputs.seed)
        lammps = lammps_module()
        args = ["-log", "none", "-screen", "none", "-nocite", *(cmdargs or [])]
        self.lmp = lammps.lammps(cmdargs=args)
        self.rank = int(self.lmp.extract_setting("world_rank"))
        self.ranks = int(self.lmp.extract_setting("world_size"))
        self.raw = RawRun(inputs, rank=self.rank, ranks=self.ranks)
        self._lammps_time = 0.0
        self._steps = 0
        self._piece = None  # steps in one piece of a run (set from the measured speed)
        self._signals = Deferred()
        self.phase = "build"
        self.k = 0  # recycle intervals done
        self.settle_rounds = 0
        self._acc = {}  # timings accumulated before a resume
        self._ckpt_seq = 0  # checkpoints written (numbers the next one)

    # --- LAMMPS set-up -----------------------------------------------------------------
    def cmd(self, text: str) -> None:
        self.lmp.command(text)

    def _model(self, friction: float) -> str:
        p = self.p
        return (
            f"hertz/material {p.youngs_modulus:.17g} {p.restitution:.17g} {p.poisson_ratio:.17g} "
            f"damping coeff_restitution tangential mindlin NULL "
            f"{tangential_damping_ratio(p.poisson_ratio):.17g} {friction:.17g}"
        )

    def _geometry(self) -> _Hopper:
        p = self.p
        H = p.wall_height
        t = math.tan(p.alpha)
        half = p.outlet / 2
        dt_rec = p.recycle_interval
        v_fall = math.sqrt(2 * p.g * (H + EXIT_DEPTH * p.d_max))
        below = EXIT_DEPTH * p.d_max + 2 * (v_fall * dt_rec + p.g * dt_rec**2) + 4 * p.d_max
        top = half + H * t if p.bin is None else p.bin / 2
        return _Hopper(H, t, half, top, below)

    def build(self, restart=None) -> None:
        """The box, the particles' contact model and the walls; from ``restart`` (a
        checkpoint's restart file) the box and the particles come from the file."""
        p, c = self.p, self.cmd
        if restart is None:
            self._new_box()
        else:
            c("atom_modify map array")
            c(f"read_restart {restart}")
            c("newton off")
        c("comm_modify vel yes")
        c("pair_style granular")
        c(f"pair_coeff * * {self._model(p.mu)}")
        self._walls()
        if restart is None or self.phase == "settle":
            c(f"fix floor all wall/gran granular {self._model(p.mu_wall)} zplane 0 NULL")
        c(f"fix gravity all gravity {p.g:.17g} vector 0 0 -1")
        c("fix integrate all nve/sphere")
        c(f"timestep {p.dt:.17g}")
        c(f"neighbor {0.5 * p.d_max:.17g} bin")
        c("neigh_modify delay 0 every 1 check yes")
        if self.ranks > 1:
            # the particles fill only part of the box: balance the ranks by particle count
            c("comm_style tiled")
            c(f"fix balance all balance {max(1, self.p.steps(0.02))} 1.1 rcb")
        c("compute ke all ke")
        c("thermo_style custom step atoms c_ke")
        c("thermo 100000")
        c("thermo_modify lost error norm no")

    def _new_box(self) -> None:
        p, c = self.p, self.cmd
        g = self._geometry()
        H, top, below = g.height, g.top, g.below
        wall = 2 * p.d_max
        c("units si")
        c("atom_style sphere")
        c("atom_modify map array")
        c("newton off")
        if p.geometry == "cone":
            c("boundary f f f")
            c(
                f"region box block {-top - wall:.17g} {top + wall:.17g} {-top - wall:.17g} "
                f"{top + wall:.17g} {-below:.17g} {H + 2 * p.d_max:.17g} units box"
            )
        else:
            c("boundary f p f")
            c(
                f"region box block {-top - 2 * wall:.17g} {top + 2 * wall:.17g} 0 {p.slot:.17g} "
                f"{-below:.17g} {H + 2 * p.d_max:.17g} units box"
            )
        c("create_box 1 box")

    def _walls(self) -> None:
        """The walls: their regions (which a restart file does not hold) and fixes."""
        p, c = self.p, self.cmd
        g = self._geometry()
        H, t, half, top = g.height, g.tan, g.half, g.top
        wall = 2 * p.d_max
        wall_model = self._model(p.mu_wall)
        Ht = H if p.bin is None else p.transition_height  # the hopper section's top
        if p.geometry == "cone":
            c(
                f"region hopper cone z 0 0 {half:.17g} {half + Ht * t:.17g} 0 {Ht:.17g} side in "
                "units box open 1 open 2"
            )
            c(f"fix walls all wall/gran/region granular {wall_model} region hopper")
            if p.bin is not None:  # the bin's wall, its contact forces kept (wall pressure)
                c(
                    f"region bin cylinder z 0 0 {top:.17g} {Ht:.17g} {H:.17g} side in "
                    "units box open 1 open 2"
                )
                c(f"fix bin all wall/gran/region granular {wall_model} region bin contacts")
            return
        # two slabs with their inner faces on the walls, bottom edges at the slot
        for name, x0, x1, tilt in (
            ("wall_left", -half - wall, -half, -Ht * t),
            ("wall_right", half, half + wall, Ht * t),
        ):
            c(
                f"region {name} prism {x0:.17g} {x1:.17g} -1 {p.slot + 1:.17g} 0 {Ht:.17g} "
                f"0 {tilt:.17g} 0 side out units box"
            )
            c(f"fix {name} all wall/gran/region granular {wall_model} region {name}")
        if p.bin is None:
            return
        for name, x0, x1 in (("bin_left", -top - wall, -top), ("bin_right", top, top + wall)):
            c(
                f"region {name} block {x0:.17g} {x1:.17g} -1 {p.slot + 1:.17g} {Ht:.17g} "
                f"{H:.17g} side out units box"
            )
            c(f"fix {name} all wall/gran/region granular {wall_model} region {name} contacts")

    # --- filling -------------------------------------------------------------------------
    def _fill_region(self, name: str, z_lo: float, z_hi: float) -> None:
        p = self.p
        g = self._geometry()
        half, t = g.half, g.tan
        off = 0.6 * p.d_max / math.cos(p.alpha)  # clear of the walls
        lo, hi = half + z_lo * t - off, half + z_hi * t - off
        if p.geometry == "cone":
            self.cmd(
                f"region {name} cone z 0 0 {lo:.17g} {hi:.17g} {z_lo:.17g} {z_hi:.17g} side in "
                "units box"
            )
        else:
            # the block inscribed in the wedge between z_lo and z_hi
            self.cmd(
                f"region {name} block {-lo:.17g} {lo:.17g} INF INF {z_lo:.17g} {z_hi:.17g} "
                "units box"
            )

    def fill(self) -> None:
        """Create the particles above the closed outlet (:data:`~.inputs.FILLS`)."""
        p = self.p
        if p.fill_method == "pack":
            self._fill_packed()
        else:
            self._fill_random()
        self._set_sizes()
        self._tables()

    def _fill_random(self) -> None:
        """LAMMPS places them at random in rounds, with 50 ms of falling between."""
        p = self.p
        H = p.wall_height
        self._fill_region("fill", p.d_max, H - p.d_max)
        made = 0
        for attempt in range(40):
            want = p.particles - made
            if want <= 0:
                break
            self.cmd(
                f"create_atoms 1 random {want} {p.seed + attempt} fill overlap "
                f"{p.d_max:.17g} maxtry 50 units box"
            )
            self.cmd(f"set type 1 diameter {p.particle_diameter:.17g} density {p.density:.17g}")
            made = int(self.lmp.get_natoms())
            self._poll()
            if made < p.particles:
                self._advance(p.steps(0.05))  # let them fall to make room
        if made < p.particles:
            raise InputError(
                f"{p.particles} particles do not fit this hopper (placed {made}); allowed: "
                "fewer particles, or a taller hopper (--wall-height)"
            )

    def _fill_packed(self) -> None:
        """hopperflow places them all at once (:func:`~.fill.random_packing`), created in
        batches so that a signal is seen between them."""
        from .fill import random_packing

        p = self.p
        rng = np.random.default_rng([p.seed, 1])  # apart from the recycling's stream
        x = random_packing(p, rng, should_stop=self._poll)
        batch = 5000
        for a in range(0, len(x), batch):
            xs = x[a : a + batch]
            ids = np.arange(a + 1, a + 1 + len(xs))
            self.lmp.create_atoms(len(xs), ids.tolist(), [1] * len(xs), xs.ravel().tolist())
            self._poll()
        made = int(self.lmp.get_natoms())
        if made != p.particles:  # pragma: no cover - every point lies inside the box
            raise RunFailed(f"LAMMPS created {made} of the {p.particles} particles of the fill")
        self.cmd(f"set type 1 diameter {p.particle_diameter:.17g} density {p.density:.17g}")

    def _set_sizes(self) -> None:
        p = self.p
        if p.size_spread == 0:
            return  # set when they were made
        # uniform diameters in d (1 +- s) by atom id, the same on every rank (one seeded
        # generator); mass from the density
        ids = np.sort(self._gather_int("id"))
        radius = p.particle_diameter / 2 * (1 + p.size_spread * self.rng.uniform(-1, 1, ids.size))
        self._scatter(ids, "radius", radius, 1)
        self._scatter(ids, "rmass", p.density * 4 / 3 * np.pi * radius**3, 1)

    def _tables(self) -> None:
        """Sizes and masses never change: kept by atom id, not gathered again."""
        ids = self._gather_int("id")
        self.radius_by_id = np.zeros(int(ids.max()) + 1)
        self.mass_by_id = np.zeros(int(ids.max()) + 1)
        self.radius_by_id[ids] = self._gather("radius", 1)
        self.mass_by_id[ids] = self._gather("rmass", 1)

    # --- data exchange -------------------------------------------------------------------
    def _gather(self, name: str, count: int) -> np.ndarray:
        """A per-atom quantity of every atom, on every rank (in LAMMPS' gathered order)."""
        arr = np.ctypeslib.as_array(self.lmp.gather_concat(name, 1, count)).copy()
        return arr.reshape(-1, count) if count > 1 else arr

    def _gather_int(self, name: str) -> np.ndarray:
        return np.ctypeslib.as_array(self.lmp.gather_concat(name, 0, 1)).copy()

    def _scatter(self, ids, name: str, values, count: int) -> None:
        import ctypes

        ids = np.ascontiguousarray(ids, dtype=np.int32)
        vals = np.ascontiguousarray(values, dtype=np.float64).ravel()
        self.lmp.scatter_atoms_subset(
            name,
            1,
            count,
            len(ids),
            ids.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            vals.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
        )

    def snapshot(self, with_stress: bool) -> dict:
        snap = {"id": self._gather_int("id"), "x": self._gather("x", 3), "v": self._gather("v", 3)}
        if with_stress:
            # LAMMPS' per-atom stress x volume is -(sum r F): flip to compressive-positive
            snap["stress_volume"] = -self._gather("f_stress", 6)
        order = np.argsort(snap["id"], kind="stable")
        snap = {k: v[order] for k, v in snap.items()}
        snap["radius"] = self.radius_by_id[snap["id"]]
        snap["mass"] = self.mass_by_id[snap["id"]]
        return snap

    # --- running in pieces ---------------------------------------------------------------
    def _run(self, steps: int, pre: bool = True) -> None:
        t0 = _time.perf_counter()
        try:
            self.cmd(f"run {int(steps)} pre {'yes' if pre else 'no'} post no")
        except Exception as exc:
            msg = " ".join(str(exc).split())
            if "Lost atoms" in msg:
                raise RunFailed(
                    f"the simulation lost atoms ({msg.removeprefix('ERROR: ')})"
                ) from None
            raise RunFailed(f"LAMMPS stopped: {msg}") from None
        finally:
            self._lammps_time += _time.perf_counter() - t0
        self._steps += int(steps)

    def _advance(self, steps: int, pre: bool = True) -> None:
        """Run ``steps`` in pieces of about :data:`PIECE_WALL_TIME` of wall time (the same
        trajectory as one run: the later pieces skip the set-up), a signal seen between
        pieces."""
        left, first = int(steps), True
        while left > 0:
            k = left if self._piece is None else min(left, self._piece)
            t0 = _time.perf_counter()
            self._run(k, pre=pre and first)
            signum, wall = self._agree(_time.perf_counter() - t0)
            if self._piece is None or k == self._piece:
                self._piece = max(1, int(k * PIECE_WALL_TIME / max(wall, 1e-6)))
            first, left = False, left - k
            if signum and left > 0:
                raise Interrupted(signum)

    def _agree(self, wall: float) -> tuple[int, float]:
        """The signal noted on any rank (0: none) and the longest ``wall`` of the ranks:
        the same on every rank, so that all stop at the same point and run the same pieces
        (an MPI reduction under mpiexec)."""
        signum = self._signals.pending or 0
        if self.ranks == 1:
            return signum, wall
        from ._engine import allreduce_max

        seen, longest = allreduce_max([float(signum), float(wall)])
        return int(seen), longest

    def _poll(self) -> None:
        """Raise :class:`Interrupted` where a signal arrived (on any rank)."""
        signum, _ = self._agree(0.0)
        if signum:
            raise Interrupted(signum)

    # --- phases --------------------------------------------------------------------------
    def settle(self) -> None:
        """Rounds of :data:`SETTLE_ROUND` until the kinetic energy is below
        :data:`SETTLE_KE` per particle; a tall fill simply takes more rounds."""
        p = self.p
        self.phase = "settle"
        m = p.density * p.mean_particle_volume()
        threshold = SETTLE_KE * m * p.g * p.particle_diameter * p.particles
        fall = math.sqrt(2 * p.wall_height / p.g)
        rounds = max(100, math.ceil(SETTLE_FALLS * fall / SETTLE_ROUND))
        round_steps = p.steps(SETTLE_ROUND)
        ke = math.inf
        while self.settle_rounds < rounds:
            done = self._step() - self._settle_start
            self._advance(round_steps * (self.settle_rounds + 1) - done)
            self.settle_rounds += 1
            v, m = self._gather("v", 3), self._gather("rmass", 1)
            ke = float(0.5 * np.sum(m * np.sum(v * v, axis=1)))
            if not math.isfinite(ke):
                raise RunFailed("the settling blew up (non-finite kinetic energy)")
            if ke < threshold:
                break
            if self.settle_rounds % self._settle_checkpoint_every == 0:
                self._checkpoint("settling")
            self._poll()
        else:
            raise RunFailed(
                f"the fill did not settle in {rounds * SETTLE_ROUND:g} s (kinetic energy "
                f"{ke / threshold:.3g} times the settled level)"
            )
        x = self._gather("x", 3)
        z = x[:, 2]
        self.raw.settled_surface_z = float(np.quantile(z, 0.995))
        if p.protocol == "drain":
            self.raw.filled_surface = self._surface(self._ids_radius(), x)
            if p.bin is not None:
                self.raw.wall_filled = self._wall()
        self.raw.opening_kinetic_energy = ke
        self.raw.opening_mass = float(np.sum(m))
        self.raw.timings["settle_simulated_s"] = self.settle_rounds * round_steps * p.dt

    @property
    def _settle_checkpoint_every(self) -> int:
        return max(1, round(self.p.checkpoint_every * self.p.recycle_interval / SETTLE_ROUND))

    def _step(self) -> int:
        return int(self.lmp.extract_global("ntimestep"))

    def open(self, fresh: bool = True) -> None:
        """Remove the floor (``fresh``: not a resumed discharge) and set up the
        measurement of the discharge."""
        p = self.p
        if fresh:
            self.cmd("unfix floor")
            self.cmd("reset_timestep 0")
        self.phase = "discharge"
        steps = p.steps(p.recycle_interval)
        self._chunk = steps
        # contact stress x volume, valid at the end of every recycle interval
        self.cmd("compute stress all stress/atom NULL pair")
        self.cmd(f"fix stress all ave/atom 1 1 {steps} c_stress[*]")
        H = self._geometry().height
        surface = self.raw.settled_surface_z
        self.band = (surface + 1.0 * p.d_max, surface + 4.0 * p.d_max)
        if self.band[1] > H - 0.5 * p.d_max:
            raise InputError(
                "the settled pile reaches the top of the walls, leaving no room to recycle; "
                "allowed: fewer particles or a taller hopper (--wall-height)"
            )
        r_hi = (self.raw.settled_surface_z + 20 * p.d_max) + p.apex_depth
        if p.bin is not None:  # a silo: the profiles and maps in the hopper section
            r_hi = min(r_hi, p.transition_height + p.apex_depth)
        edges = p.r0 + np.arange(0.0, r_hi - p.r0 + 1e-12, p.bin_width * p.particle_diameter)
        self.bins = measure.Bins(
            edges, p.sector_fraction * p.alpha, p.geometry, p.slot if p.geometry == "wedge" else 1.0
        )
        self.raw.bin_edges = edges
        self.raw.grid = fields.grid_for(p, r_hi)
        self.raw.outlet = outlet.layout_for(p)

    def _free_positions(self, n: int, occupied):
        """``n`` positions in the insertion band, clear of ``occupied`` (M, 3) and of one
        another by the sum of radii (all particles taken at the largest radius); where the
        band is full, it reaches higher, 2 diameters at a time, up to the walls' top."""
        from scipy.spatial import cKDTree

        p = self.p
        g = self._geometry()
        half, t = g.half, g.tan
        z_lo, z_hi = self.band
        ceiling = g.height - 0.5 * p.d_max
        occupied = np.asarray(occupied, dtype=float).reshape(-1, 3)
        if p.geometry == "wedge":  # periodic along y: add the images near both ends
            L = p.slot
            near_lo, near_hi = occupied[:, 1] < p.d_max, occupied[:, 1] > L - p.d_max
            occupied = np.vstack(
                [occupied, occupied[near_lo] + [0, L, 0], occupied[near_hi] - [0, L, 0]]
            )
        tree = cKDTree(occupied) if len(occupied) else None
        placed = []
        gap = p.d_max
        tries = 0
        while len(placed) < n:
            tries += 1
            if tries > 200:
                if z_hi + 2 * p.d_max > ceiling:
                    raise RunFailed(
                        f"recycling found room for only {len(placed)} of {n} particles "
                        "above the free surface, up to the walls' top; the hopper is too "
                        "full to recycle"
                    )
                z_hi, tries = z_hi + 2 * p.d_max, 0
                self.raw.band_raised = max(self.raw.band_raised, z_hi - self.band[1])
            k = 4 * (n - len(placed)) + 16
            z = self.rng.uniform(z_lo, z_hi, k)
            limit = half + z * t - 0.6 * p.d_max / math.cos(p.alpha)
            if p.geometry == "cone":
                rr = limit * np.sqrt(self.rng.uniform(0, 1, k))
                ph = self.rng.uniform(0, 2 * np.pi, k)
                cand = np.stack([rr * np.cos(ph), rr * np.sin(ph), z], axis=1)
            else:
                cand = np.stack(
                    [self.rng.uniform(-1, 1, k) * limit, self.rng.uniform(0, p.slot, k), z], axis=1
                )
            for q in cand:
                if tree is not None and tree.query_ball_point(q, gap, return_length=True) > 0:
                    continue
                if placed and np.min(self._dist(np.array(placed), q)) < gap:
                    continue
                placed.append(q)
                if len(placed) == n:
                    break
        return np.array(placed)

    def _dist(self, pts, q):
        d = pts - q
        if self.p.geometry == "wedge":
            L = self.p.slot
            d[:, 1] -= L * np.round(d[:, 1] / L)
        return np.linalg.norm(d, axis=1)

    def recycle(self, snap) -> tuple[int, float]:
        """Count and recycle the particles below the exit depth; returns (count, mass)."""
        p = self.p
        out = snap["x"][:, 2] < -EXIT_DEPTH * p.d_max
        n = int(out.sum())
        if n == 0:
            return 0, 0.0
        mass = float(snap["mass"][out].sum())
        ids = snap["id"][out]
        if p.protocol == "drain":
            self.cmd("group gone id " + " ".join(map(str, ids.tolist())))
            self.cmd("delete_atoms group gone")
            self.cmd("group gone delete")
            return n, mass
        stay = snap["x"][~out]
        if p.protocol == "rain":
            new_x = self._free_positions(n, stay)
            new_v = np.zeros((n, 3))
        else:
            new_x, new_v = self._periodic_entry(snap, out, stay)
        self._scatter(ids, "x", new_x, 3)
        self._scatter(ids, "v", new_v, 3)
        self._scatter(ids, "omega", np.zeros((n, 3)), 3)
        # moved atoms: migrate them to their new owners (irregular communication)
        self.cmd("displace_atoms all move 0 0 0 units box")
        return n, mass

    def _periodic_entry(self, snap, out, stay):
        """Same place across the outlet, same velocity, top of the band; a re-entering
        particle that would overlap one in the hopper, or land below the band, is put at
        a free place in the band instead (counted)."""
        from scipy.spatial import cKDTree

        p = self.p
        new_x = snap["x"][out].copy()
        new_v = snap["v"][out].copy()
        new_x[:, 2] += self.band[1] - new_x[:, 2].max()
        tree = cKDTree(stay)
        clash = (tree.query(new_x, k=1)[0] < p.d_max) | (new_x[:, 2] < self.band[0])
        if clash.any():
            new_x[clash] = self._free_positions(int(clash.sum()), np.vstack([stay, new_x[~clash]]))
            self.raw.periodic_replaced += int(clash.sum())
        return new_x, new_v

    # --- a drain run's surface and a silo's wall ------------------------------------------
    def _ids_radius(self) -> np.ndarray:
        return self.radius_by_id[self._gather_int("id")]

    def _wall_contacts(self) -> list:
        names = ["bin"] if self.p.geometry == "cone" else ["bin_left", "bin_right"]
        return [self._gather(f"f_{n}", 8) for n in names]

    def _surface(self, radius, x) -> float:
        from .drain import surface_height

        return surface_height(x, radius, self.p)

    def _wall(self) -> np.ndarray:
        """The bin wall's normal and upward forces on the particles by band, now."""
        from . import drain

        return drain.wall_force_sums(self._wall_contacts(), self.p, drain.wall_bands(self.p))

    def _drained(self) -> bool:
        """Every particle has left (fallen past the exit depth, removed)."""
        return int(self.lmp.get_natoms()) == 0

    def _clogged(self) -> bool:
        """Nothing has left for ``clog_time`` while particles remain above the outlet."""
        p, d = self.p, self.raw.discharged
        n = max(1, round(p.clog_after / p.recycle_interval))
        if len(d) <= n or d[-1] != d[-1 - n]:
            return False
        i = len(d) - 1
        while i > 0 and d[i - 1] == d[-1]:
            i -= 1
        self.raw.clogged_at = float(self.raw.t[i]) if d[-1] > 0 else 0.0
        return True

    # --- the discharge -------------------------------------------------------------------
    def discharge(self) -> None:
        p = self.p
        n_chunks = max(1, round(p.time / p.recycle_interval))
        every = max(1, round(p.sample_interval / p.recycle_interval))
        t_end = n_chunks * self._chunk * p.dt
        moved = True
        while self.k < n_chunks:
            target = (self.k + 1) * self._chunk
            self._advance(target - self._step(), pre=moved)
            t0 = _time.perf_counter()
            self.k += 1
            moved = self._interval(self.k * self._chunk * p.dt, self.k % every == 0)
            self._python_time += _time.perf_counter() - t0
            if self.progress is not None:
                self.progress(self.k * self._chunk * p.dt, t_end, self.count)
            if (p.protocol == "drain" and self._drained()) or self._clogged():
                break
            if self.k % p.checkpoint_every == 0 and self.k < n_chunks:
                self._checkpoint("discharging")
            self._poll()

    def _interval(self, tk: float, sample: bool) -> bool:
        """The end of one recycle interval: snapshot, sample, recycle, record."""
        p, raw = self.p, self.raw
        snap = self.snapshot(with_stress=sample)
        self._check(snap)
        if sample:
            periodic = (0.0, p.slot) if p.geometry == "wedge" else None
            pairs = measure.contact_pairs(snap["x"], snap["radius"], periodic)
            pts = snap["x"] + [0.0, 0.0, p.apex_depth]
            raw.samples.append(
                measure.bin_snapshot(
                    self.bins, pts, snap["v"], snap["radius"], snap["mass"],
                    snap["stress_volume"], pairs,
                )
            )  # fmt: skip
            raw.field_samples.append(
                fields.snapshot_sums(raw.grid, snap, p.apex_depth, None, pairs)
            )
            raw.sample_t.append(tk)
        raw.outlet_samples.append(
            outlet.snapshot_sums(raw.outlet, snap["x"], snap["v"], snap["radius"], snap["mass"])
        )
        if p.protocol == "drain":
            raw.surface_height.append(self._surface(snap["radius"], snap["x"]))
            if sample and p.bin is not None:
                raw.wall_t.append(tk)
                raw.wall_samples.append(self._wall())
        n, m = self.recycle(snap)
        self.count += n
        self.mass_out += m
        raw.t.append(tk)
        raw.discharged.append(self.count)
        raw.discharged_mass.append(self.mass_out)
        raw.in_hopper.append(int((snap["x"][:, 2] > 0).sum()))
        ke = 0.5 * np.sum(snap["mass"] * np.sum(snap["v"] ** 2, axis=1))
        raw.kinetic_energy.append(float(ke))
        raw.total_mass.append(float(np.sum(snap["mass"])) - (m if p.protocol == "drain" else 0.0))
        return n > 0

    # --- the whole run -------------------------------------------------------------------
    def run(self) -> RawRun:
        """Fill, settle, open and discharge (or go on from ``resume``); the signal's own
        exception after a checkpoint where SIGINT or SIGTERM arrived."""
        from .checkpoint_state import restore, resumed_phase

        raw = self.raw
        self._marks = {"start": _time.perf_counter()}
        self._python_time = 0.0
        self.count, self.mass_out = 0, 0.0
        with self._signals:
            try:
                if self.resume is not None:
                    restore(self, self.resume)
                self._phases(resumed_phase(self.resume))
                raw.complete, raw.status = True, "complete"
            except Interrupted as exc:
                self._stopped(exc)
            except RunFailed as exc:
                raw.status = f"incomplete: {exc}"
                exc.partial = raw
                raise
            finally:
                self._timings()
                self.close()
        return raw

    def _phases(self, start: str) -> None:
        """From ``start``: ``'build'`` (a new run), ``'settle'`` (a resumed settling),
        ``'open'`` (a resumed settled fill) or ``'discharge'`` (a resumed discharge)."""
        if start == "build":
            self._say("filling")
            self.build()
            self.fill()
            self._marks["filled"] = _time.perf_counter()
            self._settle_start = self._step()
            self.settle_rounds = 0
        if start in ("build", "settle"):
            self._say("settling")
            self.settle()
            self._marks["settled"] = _time.perf_counter()
            self._checkpoint("settled")
        self.open(fresh=start != "discharge")
        self._lammps_time, self._steps = 0.0, 0
        self._marks["opened"] = _time.perf_counter()
        self.discharge()

    def _say(self, text: str) -> None:
        phase = getattr(self.progress, "phase", None)
        if phase is not None:
            phase(text)

    def _stopped(self, exc: Interrupted) -> None:
        """A signal: a checkpoint where there is something to keep, then the signal's
        exception (the run directory keeps the checkpoint, marked interrupted)."""
        name = "SIGINT" if exc.signum == signal.SIGINT else "SIGTERM"
        self.raw.status = f"interrupted ({name}) in the {self.phase} phase"
        if self.phase in ("settle", "discharge"):
            self._timings()
            self._checkpoint("interrupted")
        self.close()
        self._signals.deliver(exc.signum)

    def _checkpoint(self, why: str) -> None:
        if self.store is None:
            return
        from .checkpoint_state import write

        write(self, why)
        if self.on_checkpoint is not None and self.rank == 0:
            self.on_checkpoint(self.raw)

    def _timings(self) -> None:
        p, raw, marks = self.p, self.raw, self._marks
        now = _time.perf_counter()
        opened = marks.get("opened", now)
        lam = self._lammps_time if "opened" in marks else 0.0
        steps = self._steps if "opened" in marks else 0
        acc = self._acc
        lam_all, steps_all = (
            lam + acc.get("discharge_lammps_s", 0.0),
            steps + acc.get("discharge_steps", 0),
        )
        py_all = self._python_time + acc.get("discharge_python_s", 0.0)
        raw.timings.update(
            {
                "wall_s": now - marks["start"] + acc.get("wall_s", 0.0),
                "fill_s": marks.get("filled", marks["start"]) - marks["start"]
                + acc.get("fill_s", 0.0),
                "settle_s": marks.get("settled", marks.get("filled", marks["start"]))
                - marks.get("filled", marks["start"]) + acc.get("settle_s", 0.0),
                "discharge_wall_s": now - opened + acc.get("discharge_wall_s", 0.0),
                "discharge_lammps_s": lam_all,
                "discharge_python_s": py_all,
                "python_overhead": py_all / lam_all if lam_all > 0 else None,
                "discharge_steps": steps_all,
                "steps_per_s": steps_all / lam_all if lam_all > 0 else None,
                "particle_steps_per_s": steps_all * p.particles / lam_all if lam_all > 0 else None,
                "ranks": self.ranks,
            }
        )  # fmt: skip

    def _check(self, snap) -> None:
        p = self.p
        n = len(snap["id"])
        if p.protocol != "drain" and n != p.particles:
            raise RunFailed(f"the simulation lost atoms: {p.particles} created, {n} present")
        if not (np.isfinite(snap["x"]).all() and np.isfinite(snap["v"]).all()):
            raise RunFailed("the simulation blew up: non-finite positions or velocities")
        vmax = 20 * math.sqrt(2 * p.g * (p.wall_height + 50 * p.d_max))
        fastest = float(np.sqrt((snap["v"] ** 2).sum(1)).max()) if n else 0.0
        if fastest > vmax:
            raise RunFailed(
                f"the simulation blew up: a particle moves at {fastest:.3g} m/s (free fall "
                f"gives at most {vmax / 20:.3g}); lower the time step"
            )

    def close(self) -> None:
        try:
            self.lmp.close()
        except Exception:  # pragma: no cover - closing is best effort
            pass
