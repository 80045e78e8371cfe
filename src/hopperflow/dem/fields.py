"""Field maps of a DEM run: time averages on a 2-D grid over the whole hopper.

Pure numpy (no DEM engine). The grid is polar about the virtual apex, in the plane of the
radial flow: ``r`` from just below the outlet rim to above the free surface, in cells
:data:`RADIAL_CELL` particle diameters wide, and the angle ``theta`` from the axis to the
wall in :data:`ANGULAR_CELLS` equal cells (a cone's cells are rings about the axis; a
wedge's two halves are folded onto one, the ``theta`` components taken away from the
axis on both sides). Each snapshot adds per-cell sums (:func:`grid_snapshot`); over the
steady window the sums of each time block give one map, and :func:`block_fields`
returns the mean over blocks with its standard error, as for the axis profiles:

- velocity ``v_r``, ``v_theta`` and the speed (mass-weighted means), solids fraction;
- contact stress ``sigma_rr, sigma_thth, sigma_33, sigma_rth`` (the sum of the particles'
  ``sum r F`` over the cell volume), the mean pressure ``p`` and ``K = sigma_thth/sigma_rr``,
  ``K3 = sigma_33/sigma_rr`` (a wedge's ``Kz``), ``f``;
- streaming stress ``kinetic_rr, kinetic_thth, kinetic_33, kinetic_rth`` about each
  cell's mean flow;
- the contact fabric ``A = <n n> - I/3`` (``A_rr, A_thth, A_33, A_rth``) over the contacts
  whose contact point lies in the cell, and the coordination number ``Z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .measure import contact_pairs, rotate_stress, spherical_frame, tensor_from_voigt

#: Radial cell size, in particle diameters.
RADIAL_CELL = 2.0
#: Cells across the half-angle.
ANGULAR_CELLS = 6

SUMS = (
    "n", "solid_volume", "mass", "mom_r", "mom_t",
    "c_rr", "c_tt", "c_33", "c_rt",
    "k_rr", "k_tt", "k_33", "k_rt",
    "contacts", "n_rr", "n_tt", "n_33", "n_rt",
)  # fmt: skip
#: The quantities of a field map, each with ``_err``.
QUANTITIES = (
    "v_r", "v_theta", "speed", "phi",
    "sigma_rr", "sigma_thth", "sigma_33", "sigma_rth", "p", "K", "K3", "f",
    "kinetic_rr", "kinetic_thth", "kinetic_33", "kinetic_rth",
    "A_rr", "A_thth", "A_33", "A_rth", "Z",
)  # fmt: skip


@dataclass(frozen=True)
class Grid:
    """A polar grid about the apex: ``r_edges`` [m], ``theta_edges`` [rad] from 0 to the
    half-angle; ``length`` the slot length of a wedge [m]."""

    r_edges: np.ndarray
    theta_edges: np.ndarray
    geometry: str = "cone"
    length: float = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.r_edges) - 1, len(self.theta_edges) - 1

    @property
    def volumes(self) -> np.ndarray:
        """Cell volumes (nr, ntheta): ``2 pi/3 (r_b^3 - r_a^3)(cos t_a - cos t_b)`` (cone)
        or ``L (r_b^2 - r_a^2)(t_b - t_a)`` (wedge, both halves)."""
        r, t = np.asarray(self.r_edges), np.asarray(self.theta_edges)
        if self.geometry == "wedge":
            return self.length * np.outer(np.diff(r**2), np.diff(t))
        return 2 * np.pi / 3 * np.outer(np.diff(r**3), -np.diff(np.cos(t)))

    def index(self, r, theta) -> np.ndarray:
        """Flat cell index of each point (row-major over (r, theta)); -1 outside."""
        nr, nt = self.shape
        i = np.searchsorted(self.r_edges, r, side="right") - 1
        j = np.searchsorted(self.theta_edges, theta, side="right") - 1
        out = (i < 0) | (i >= nr) | (j < 0) | (j >= nt)
        flat = i * nt + j
        flat[out] = -1
        return flat


def grid_for(p, r_top: float) -> Grid:
    """The grid of a run (:class:`~hopperflow.dem.inputs.DEMInputs` ``p``): from the
    outlet plane on the axis (``r = r0 cos alpha``) to ``r_top`` [m]."""
    dr = RADIAL_CELL * p.particle_diameter
    below = math.ceil(p.r0 * (1 - math.cos(p.alpha)) / dr)
    start = p.r0 - below * dr
    n = max(1, math.ceil((r_top - start) / dr))
    r_edges = start + dr * np.arange(n + 1)
    theta_edges = np.linspace(0.0, p.alpha, ANGULAR_CELLS + 1)
    return Grid(r_edges, theta_edges, p.geometry, p.slot if p.geometry == "wedge" else 1.0)


def _frame(points, geometry):
    """``r, theta, e_r, e_t, e_3`` with ``e_t`` away from the axis on both halves of a
    wedge (its signed ``theta`` folded)."""
    r, th, er, et, e3 = spherical_frame(points, geometry)
    if geometry == "wedge":
        et = et * np.where(np.asarray(points)[:, 0] < 0, -1.0, 1.0)[:, None]
    return r, th, er, et, e3


def grid_snapshot(grid: Grid, points, velocities, radii, masses, stress_volume, pairs):
    """Per-cell sums of one snapshot, an array (len(SUMS), nr, ntheta); the arguments as
    in :func:`~hopperflow.dem.measure.bin_snapshot` (points relative to the apex)."""
    x, v = np.asarray(points, dtype=float), np.asarray(velocities, dtype=float)
    rad, m = np.asarray(radii, dtype=float), np.asarray(masses, dtype=float)
    nr, nt = grid.shape
    size = nr * nt
    out = np.zeros((len(SUMS), size))
    r, th, er, et, e3 = _frame(x, grid.geometry)
    cell = grid.index(r, th)
    ok = cell >= 0
    c = cell[ok]

    def add(name, w):
        out[SUMS.index(name)] += np.bincount(c, weights=w, minlength=size)

    if ok.any():
        er, et, e3, mi, vi = er[ok], et[ok], e3[ok], m[ok], v[ok]
        add("n", np.ones(c.size))
        add("solid_volume", 4 / 3 * np.pi * rad[ok] ** 3)
        add("mass", mi)
        add("mom_r", mi * np.einsum("ni,ni->n", vi, er))
        add("mom_t", mi * np.einsum("ni,ni->n", vi, et))
        comps = rotate_stress(tensor_from_voigt(stress_volume[ok]), er, et, e3)
        for name, val in zip(("c_rr", "c_tt", "c_33", "c_rt"), comps, strict=True):
            add(name, val)
        msum = np.bincount(c, weights=mi, minlength=size)
        mom = np.stack([np.bincount(c, weights=mi * vi[:, k], minlength=size) for k in range(3)], 1)
        mean = np.divide(mom, msum[:, None], out=np.zeros_like(mom), where=msum[:, None] > 0)
        dv = vi - mean[c]
        dr_, dt_, d3 = (np.einsum("ni,ni->n", dv, e) for e in (er, et, e3))
        add("k_rr", mi * dr_**2)
        add("k_tt", mi * dt_**2)
        add("k_33", mi * d3**2)
        add("k_rt", mi * dr_ * dt_)
    _add_fabric(out, grid, x, rad, pairs, size)
    return out.reshape(len(SUMS), nr, nt)


def _add_fabric(out, grid, x, rad, pairs, size) -> None:
    idx, normals = pairs
    if not len(idx):
        return
    i = idx[:, 0]
    cp = x[i] + rad[i, None] * normals
    r, th, er, et, e3 = _frame(cp, grid.geometry)
    cell = grid.index(r, th)
    ok = cell >= 0
    if not ok.any():
        return
    n, c = normals[ok], cell[ok]
    nr_, nt_, n3 = (np.einsum("ni,ni->n", n, e[ok]) for e in (er, et, e3))
    for name, w in (("contacts", None), ("n_rr", nr_**2), ("n_tt", nt_**2), ("n_33", n3**2),
                    ("n_rt", nr_ * nt_)):  # fmt: skip
        out[SUMS.index(name)] += np.bincount(c, weights=w, minlength=size)


def snapshot_sums(grid: Grid, snap: dict, apex_depth: float, periodic=None, pairs=None):
    """:func:`grid_snapshot` of a simulation snapshot (positions from the outlet plane)."""
    if pairs is None:
        pairs = contact_pairs(snap["x"], snap["radius"], periodic)
    pts = snap["x"] + [0.0, 0.0, apex_depth]
    return grid_snapshot(
        grid, pts, snap["v"], snap["radius"], snap["mass"], snap["stress_volume"], pairs
    )


def _maps_of(s: dict, volumes) -> dict:
    with np.errstate(divide="ignore", invalid="ignore"):
        v_r, v_t = s["mom_r"] / s["mass"], s["mom_t"] / s["mass"]
        rr, tt, s33 = s["c_rr"] / volumes, s["c_tt"] / volumes, s["c_33"] / volumes
        K = tt / rr
        nc = s["contacts"]
        return {
            "v_r": v_r,
            "v_theta": v_t,
            "speed": np.hypot(v_r, v_t),
            "phi": s["solid_volume"] / volumes,
            "sigma_rr": rr,
            "sigma_thth": tt,
            "sigma_33": s33,
            "sigma_rth": s["c_rt"] / volumes,
            "p": (rr + tt + s33) / 3,
            "K": K,
            "K3": s33 / rr,
            "f": (K - 1) / (2 * np.sqrt(K)),
            "kinetic_rr": s["k_rr"] / volumes,
            "kinetic_thth": s["k_tt"] / volumes,
            "kinetic_33": s["k_33"] / volumes,
            "kinetic_rth": s["k_rt"] / volumes,
            "A_rr": s["n_rr"] / nc - 1 / 3,
            "A_thth": s["n_tt"] / nc - 1 / 3,
            "A_33": s["n_33"] / nc - 1 / 3,
            "A_rth": s["n_rt"] / nc,
            "Z": 2 * nc / s["n"],
        }


def block_fields(samples, grid: Grid, n_blocks: int = 5) -> dict:
    """Mean maps (nr, ntheta) and their standard errors over ``n_blocks`` time blocks of
    the snapshot sums ``samples`` (S, len(SUMS), nr, ntheta); NaN where undefined (an empty
    cell, a cell without contacts or with ``sigma_rr <= 0`` for K)."""
    s = np.asarray(samples, dtype=float)
    if s.ndim != 4 or len(s) == 0:
        raise InputError("block_fields needs at least one snapshot of grid sums")
    n_blocks = max(1, min(int(n_blocks), len(s)))
    vols = grid.volumes
    per = [
        _maps_of(dict(zip(SUMS, b.sum(axis=0) / len(b), strict=True)), vols)
        for b in np.array_split(s, n_blocks)
    ]
    out = {}
    for q in QUANTITIES:
        vals = np.array([p[q] for p in per])
        bad = ~np.isfinite(vals).all(axis=0)
        if q in ("K", "K3", "f"):
            bad |= ~(np.array([p["sigma_rr"] for p in per]) > 0).all(axis=0)
        with np.errstate(invalid="ignore"):
            mean = vals.mean(axis=0)
            err = (
                vals.std(axis=0, ddof=1) / np.sqrt(n_blocks)
                if n_blocks > 1
                else np.full(mean.shape, np.nan)
            )
        mean[bad], err[bad] = np.nan, np.nan
        out[q], out[q + "_err"] = mean, err
    return out


#: The cell columns of ``fields.csv``, before the quantities.
CELL_COLUMNS = ("r_over_r0", "theta_deg", "r_lo_over_r0", "r_hi_over_r0", "theta_lo_deg",
                "theta_hi_deg")  # fmt: skip


#: Cells smaller than this many (mean) particle volumes are left out of the maps: a
#: particle is binned whole by its centre, so the solids fraction of a cell that holds
#: one or two of them is not one (it can exceed 1 by the outlet of a narrow cone).
MIN_CELL_PARTICLES = 4.0


def columns(grid: Grid, maps: dict, p) -> dict:
    """The maps as the columns of ``fields.csv``: one row per cell that held particles
    and holds at least :data:`MIN_CELL_PARTICLES` particle volumes (``r`` over ``r0``,
    ``theta`` in degrees), each quantity with ``_err``."""
    nr, nt = grid.shape
    r, th = np.asarray(grid.r_edges) / p.r0, np.degrees(grid.theta_edges)
    i, j = np.meshgrid(np.arange(nr), np.arange(nt), indexing="ij")
    big = grid.volumes >= MIN_CELL_PARTICLES * p.mean_particle_volume()
    keep = np.isfinite(maps["phi"]) & (maps["phi"] > 0) & big
    out = {
        "r_over_r0": (0.5 * (r[:-1] + r[1:]))[i][keep],
        "theta_deg": (0.5 * (th[:-1] + th[1:]))[j][keep],
        "r_lo_over_r0": r[:-1][i][keep],
        "r_hi_over_r0": r[1:][i][keep],
        "theta_lo_deg": th[:-1][j][keep],
        "theta_hi_deg": th[1:][j][keep],
    }
    for q in QUANTITIES:
        out[q] = maps[q][keep]
        out[q + "_err"] = maps[q + "_err"][keep]
    return out


def to_grid(cols: dict, name: str):
    """A quantity of ``fields.csv`` columns back on its grid: ``(r_edges, theta_edges
    [deg], values (nr, ntheta))`` over r/r0, NaN where a cell holds no value."""
    r_lo, r_hi = np.asarray(cols["r_lo_over_r0"]), np.asarray(cols["r_hi_over_r0"])
    t_lo, t_hi = np.asarray(cols["theta_lo_deg"]), np.asarray(cols["theta_hi_deg"])
    r_edges = np.unique(np.round(np.concatenate([r_lo, r_hi]), 9))
    t_edges = np.unique(np.round(np.concatenate([t_lo, t_hi]), 9))
    i = np.searchsorted(r_edges, np.round(r_lo, 9))
    j = np.searchsorted(t_edges, np.round(t_lo, 9))
    vals = np.full((len(r_edges) - 1, len(t_edges) - 1), np.nan)
    vals[i, j] = np.asarray(cols[name], dtype=float)
    return r_edges, t_edges, vals


__all__ = [
    "ANGULAR_CELLS",
    "CELL_COLUMNS",
    "QUANTITIES",
    "RADIAL_CELL",
    "SUMS",
    "Grid",
    "block_fields",
    "columns",
    "grid_for",
    "grid_snapshot",
    "snapshot_sums",
    "to_grid",
]
