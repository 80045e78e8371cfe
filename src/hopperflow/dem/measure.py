"""What a DEM run measures, from particle data alone: pure numpy, no DEM engine.

The functions here turn snapshots of a hopper (positions, velocities, radii, masses and
per-particle contact stress x volume) into the quantities the continuum theories
predict, in the spherical (cone) or cylindrical (wedge) frame of the radial flow with its
origin at the hopper's virtual apex:

* :func:`spherical_frame` / :func:`rotate_stress`: the unit vectors ``r, theta, third`` at
  a point and a Cartesian tensor's components in them;
* :func:`bin_snapshot`: bin sums by radius within a cone ``theta < theta_max`` about the
  axis - contact stress, the streaming (kinetic) stress with the bin's mean flow removed,
  solids fraction, and the contact-normal fabric ``A = <n n> - I/3`` over touching pairs;
* :func:`block_profiles`: time-block means and errors of the binned profiles, with
  ``K = sigma_thth / sigma_rr`` and ``f = (K - 1) / (2 sqrt K)`` formed block by block;
* :func:`steady_window` / :func:`discharge_rate`: the steady part of a cumulative
  discharged-mass record and the rate over it with a block-average error.

Stress is compressive-positive (the theories' convention): a particle's contact stress
x volume is ``sum_c r_c F_c`` (branch vector times contact force, the Love-Weber form),
the negative of the per-atom stress LAMMPS reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

GEOMETRIES = ("cone", "wedge")


def spherical_frame(points, geometry: str = "cone"):
    """Radius, polar angle and the unit vectors of the radial-flow frame at ``points``.

    ``points`` (N, 3) are positions relative to the virtual apex with ``z`` up the hopper
    axis. In a cone the frame is spherical (``theta`` from the axis, third direction
    ``phi``); in a wedge it is cylindrical about the apex line ``y`` (the slot's length),
    ``theta`` in the x-z plane from the axis, the third direction ``y``.

    Returns ``r, theta, e_r, e_theta, e_3`` with ``r, theta`` of shape (N,) and the unit
    vectors (N, 3).

    Examples
    --------
    >>> r, th, er, et, e3 = spherical_frame([[1.0, 0.0, 1.0]])
    >>> round(float(r[0]), 6), round(float(np.degrees(th[0])), 6)
    (1.414214, 45.0)
    >>> np.round(er[0], 6).tolist(), np.round(et[0], 6).tolist(), (e3[0] + 0.0).tolist()
    ([0.707107, 0.0, 0.707107], [0.707107, 0.0, -0.707107], [0.0, 1.0, 0.0])
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if geometry not in GEOMETRIES:
        raise InputError(f"unknown geometry {geometry!r}; allowed: cone, wedge")
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    if geometry == "wedge":
        r = np.hypot(x, z)
        theta = np.arctan2(x, z)  # signed: the two halves of the wedge
        s, c = np.sin(theta), np.cos(theta)
        zero, one = np.zeros_like(r), np.ones_like(r)
        e_r = np.stack([s, zero, c], axis=1)
        e_t = np.stack([c, zero, -s], axis=1)
        e_3 = np.stack([zero, one, zero], axis=1)
        return r, np.abs(theta), e_r, e_t, e_3
    rho = np.hypot(x, y)
    r = np.hypot(rho, z)
    theta = np.arctan2(rho, z)
    ph = np.arctan2(y, x)
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(ph), np.cos(ph)
    e_r = np.stack([st * cp, st * sp, ct], axis=1)
    e_t = np.stack([ct * cp, ct * sp, -st], axis=1)
    e_3 = np.stack([-sp, cp, np.zeros_like(r)], axis=1)
    return r, theta, e_r, e_t, e_3


def tensor_from_voigt(s6):
    """(N, 6) components in LAMMPS' order ``xx, yy, zz, xy, xz, yz`` -> (N, 3, 3)."""
    s6 = np.atleast_2d(np.asarray(s6, dtype=float))
    t = np.empty((len(s6), 3, 3))
    t[:, 0, 0], t[:, 1, 1], t[:, 2, 2] = s6[:, 0], s6[:, 1], s6[:, 2]
    t[:, 0, 1] = t[:, 1, 0] = s6[:, 3]
    t[:, 0, 2] = t[:, 2, 0] = s6[:, 4]
    t[:, 1, 2] = t[:, 2, 1] = s6[:, 5]
    return t


def rotate_stress(tensors, e_r, e_t, e_3):
    """``(sigma_rr, sigma_thth, sigma_33, sigma_rth)`` of Cartesian tensors (N, 3, 3) in the
    frames given by the unit vectors (N, 3) each.

    Examples
    --------
    A uniaxial stress along z seen at 45 degrees: ``sigma_rr = sigma_thth = -sigma_rth``.

    >>> t = np.zeros((1, 3, 3)); t[0, 2, 2] = 2.0
    >>> _, _, er, et, e3 = spherical_frame([[1.0, 0.0, 1.0]])
    >>> [round(float(v[0]), 12) for v in rotate_stress(t, er, et, e3)]
    [1.0, 1.0, 0.0, -1.0]
    """
    t = np.asarray(tensors, dtype=float)

    def proj(a, b):
        return np.einsum("ni,nij,nj->n", a, t, b)

    return proj(e_r, e_r), proj(e_t, e_t), proj(e_3, e_3), proj(e_r, e_t)


def sector_volume(edges, theta_max: float, geometry: str = "cone", length: float = 1.0):
    """Volume of the shells ``edges[i] <= r < edges[i+1]`` within ``theta < theta_max``:
    ``2 pi (1 - cos theta_max)/3 (r_b^3 - r_a^3)`` (cone) or ``theta_max L (r_b^2 - r_a^2)``
    (wedge, both halves, slot length ``L``).

    >>> bool(sector_volume([0.0, 1.0], np.pi)[0] == 4 * np.pi / 3)
    True
    """
    e = np.asarray(edges, dtype=float)
    if geometry == "wedge":
        return theta_max * length * np.diff(e**2)
    return 2 * np.pi * (1 - np.cos(theta_max)) / 3 * np.diff(e**3)


def contact_pairs(positions, radii, periodic_y=None):
    """Index pairs ``(i, j)`` of touching particles (centre distance < ``r_i + r_j``) and
    their unit normals from ``i`` to ``j``: true contacts, not neighbour-list pairs.

    ``periodic_y = (y_lo, L)`` wraps the ``y`` direction with period ``L`` (a wedge
    periodic along its slot); distances then take the nearest image.

    Examples
    --------
    >>> pairs, n = contact_pairs([[0, 0, 0], [0.9, 0, 0], [3, 0, 0]], [0.5, 0.5, 0.5])
    >>> pairs.tolist(), n.tolist()
    ([[0, 1]], [[1.0, 0.0, 0.0]])
    >>> contact_pairs([[0, 0.1, 0], [0, 2.9, 0]], [0.5, 0.5], periodic_y=(0.0, 3.0))[0].tolist()
    [[0, 1]]
    """
    from scipy.spatial import cKDTree

    x = np.array(positions, dtype=float, ndmin=2)
    rad = np.asarray(radii, dtype=float)
    empty = np.empty((0, 2), dtype=int), np.empty((0, 3))
    if len(x) < 2:
        return empty
    if periodic_y is None:
        tree = cKDTree(x)
    else:
        y_lo, L = periodic_y
        x = x - [x[:, 0].min(), 0.0, x[:, 2].min()]
        x[:, 1] = np.mod(x[:, 1] - y_lo, L)
        far = 2 * (x[:, [0, 2]].max() + 4 * rad.max()) + 1.0  # no wrap along x and z
        tree = cKDTree(x, boxsize=[far, L, far])
    pairs = tree.query_pairs(2 * rad.max(), output_type="ndarray")
    if len(pairs) == 0:
        return empty
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    if periodic_y is not None:
        d[:, 1] -= periodic_y[1] * np.round(d[:, 1] / periodic_y[1])
    dist = np.linalg.norm(d, axis=1)
    touching = dist < rad[pairs[:, 0]] + rad[pairs[:, 1]]
    return pairs[touching], d[touching] / dist[touching, None]


@dataclass(frozen=True)
class Bins:
    """Radial bins of a hopper: ``edges`` [m] from the apex, the sector ``theta_max``."""

    edges: np.ndarray
    theta_max: float
    geometry: str = "cone"
    length: float = 1.0  # slot length of a wedge [m]

    @property
    def centres(self):
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def volumes(self):
        return sector_volume(self.edges, self.theta_max, self.geometry, self.length)

    def index(self, r, theta):
        """Bin of each point, -1 outside the sector or the radius range."""
        i = np.searchsorted(self.edges, r, side="right") - 1
        i[(i < 0) | (i >= len(self.edges) - 1) | (theta >= self.theta_max)] = -1
        return i


#: The per-bin sums of one snapshot (see :func:`bin_snapshot`), in this order.
SUM_FIELDS = (
    "n",
    "solid_volume",
    "mass",
    "c_rr",
    "c_tt",
    "c_33",
    "c_rt",
    "k_rr",
    "k_tt",
    "k_33",
    "contacts",
    "nr2",
)


def bin_snapshot(bins: Bins, points, velocities, radii, masses, contact_stress_volume, pairs):
    """Per-bin sums of one snapshot, an array (len(SUM_FIELDS), nbins).

    ``points`` are relative to the apex; ``contact_stress_volume`` (N, 6) is each particle's
    compressive-positive ``sum_c r_c F_c`` in ``xx, yy, zz, xy, xz, yz`` order; ``pairs`` is
    :func:`contact_pairs`' output. Stress components are taken in the frame at each
    particle; the streaming stress ``sum m v' v'`` uses ``v'`` = velocity minus the bin's
    mass-weighted mean velocity; a contact belongs to the bin of its contact point
    (``x_i + r_i n``) and adds ``(n . e_r)^2`` there.
    """
    x = np.asarray(points, dtype=float)
    v = np.asarray(velocities, dtype=float)
    rad = np.asarray(radii, dtype=float)
    m = np.asarray(masses, dtype=float)
    nb = len(bins.edges) - 1
    out = np.zeros((len(SUM_FIELDS), nb))
    r, th, er, et, e3 = spherical_frame(x, bins.geometry)
    b = bins.index(r, th)
    inside = b >= 0
    if inside.any():
        bi = b[inside]

        def add(k, w):
            out[SUM_FIELDS.index(k)] += np.bincount(bi, weights=w, minlength=nb)

        add("n", np.ones(bi.size))
        add("solid_volume", 4 / 3 * np.pi * rad[inside] ** 3)
        add("mass", m[inside])
        comps = rotate_stress(
            tensor_from_voigt(contact_stress_volume[inside]), *_sel(inside, er, et, e3)
        )
        for k, c in zip(("c_rr", "c_tt", "c_33", "c_rt"), comps, strict=True):
            add(k, c)
        # streaming stress about the bin's mean flow (momentum per bin / mass per bin)
        mi, vi = m[inside], v[inside]
        mom = np.stack([np.bincount(bi, weights=mi * vi[:, k], minlength=nb) for k in range(3)], 1)
        msum = np.bincount(bi, weights=mi, minlength=nb)
        mean = np.divide(mom, msum[:, None], out=np.zeros_like(mom), where=msum[:, None] > 0)
        dv = vi - mean[bi]
        for k, e in (("k_rr", er), ("k_tt", et), ("k_33", e3)):
            add(k, mi * np.einsum("ni,ni->n", dv, e[inside]) ** 2)
    pairs_idx, normals = pairs
    if len(pairs_idx):
        i = pairs_idx[:, 0]
        cp = x[i] + rad[i, None] * normals
        rc, thc, erc, _, _ = spherical_frame(cp, bins.geometry)
        bc = bins.index(rc, thc)
        ok = bc >= 0
        if ok.any():
            nr = np.einsum("ni,ni->n", normals[ok], erc[ok])
            out[SUM_FIELDS.index("contacts")] += np.bincount(bc[ok], minlength=nb)
            out[SUM_FIELDS.index("nr2")] += np.bincount(bc[ok], weights=nr**2, minlength=nb)
    return out


def _sel(mask, *arrays):
    return tuple(a[mask] for a in arrays)


def _profiles_of(sums, volumes):
    """Profiles from bin sums (one snapshot or a block's total); NaN where undefined."""
    s = dict(zip(SUM_FIELDS, sums, strict=True))
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma_rr = s["c_rr"] / volumes
        sigma_tt = s["c_tt"] / volumes
        sigma_33 = s["c_33"] / volumes
        K = sigma_tt / sigma_rr
        prof = {
            "sigma_rr": sigma_rr,
            "sigma_thth": sigma_tt,
            "sigma_33": sigma_33,
            "sigma_rth": s["c_rt"] / volumes,
            "K": K,
            "K3": sigma_33 / sigma_rr,
            "f": (K - 1) / (2 * np.sqrt(K)),
            "kinetic_rr": s["k_rr"] / volumes,
            "kinetic_thth": s["k_tt"] / volumes,
            "kinetic_33": s["k_33"] / volumes,
            "phi": s["solid_volume"] / volumes,
            "A_rr": s["nr2"] / s["contacts"] - 1 / 3,
            "Z": 2 * s["contacts"] / s["n"],
        }
    return prof


#: Profile names of :func:`block_profiles`, each with ``_err``.
PROFILE_NAMES = (
    "sigma_rr",
    "sigma_thth",
    "sigma_33",
    "sigma_rth",
    "K",
    "K3",
    "f",
    "kinetic_rr",
    "kinetic_thth",
    "kinetic_33",
    "phi",
    "A_rr",
    "Z",
)


def block_profiles(samples, volumes, n_blocks: int = 5):
    """Mean profiles and their errors from the bin sums of successive snapshots.

    ``samples`` (S, len(SUM_FIELDS), nbins) in time order are split into ``n_blocks``
    consecutive blocks; each block's summed bins give one profile (ratios such as K are
    formed within the block, not averaged as ratios of snapshots); the result is the mean
    over blocks and its standard error ``std / sqrt(n_blocks)``. Returns a dict of arrays,
    each name with a ``name + '_err'`` twin; undefined entries (an empty bin) are NaN.
    """
    s = np.asarray(samples, dtype=float)
    if s.ndim != 3 or len(s) == 0:
        raise InputError("block_profiles needs at least one snapshot of bin sums")
    n_blocks = max(1, min(int(n_blocks), len(s)))
    blocks = [b.sum(axis=0) / len(b) for b in np.array_split(s, n_blocks)]
    per = [_profiles_of(b, volumes) for b in blocks]
    out = {}
    for name in PROFILE_NAMES:
        vals = np.array([p[name] for p in per])
        with np.errstate(invalid="ignore"):
            out[name] = vals.mean(axis=0)
            out[name + "_err"] = (
                vals.std(axis=0, ddof=1) / np.sqrt(n_blocks)
                if n_blocks > 1
                else np.full(vals.shape[1], np.nan)
            )
    return out


#: A trend of the block rates beyond this many standard errors is not steady (a steady
#: record fails it about 1 % of the time; the transient after opening, a rise from zero,
#: fails it by far).
TREND_LIMIT = 3.0


@dataclass(frozen=True)
class Rate:
    """A discharge rate over a window: ``W`` [kg/s] and its block-average error."""

    W: float
    W_err: float
    window: tuple[float, float]
    n_blocks: int
    block_rates: tuple[float, ...]
    steady: bool
    trend_sigma: float  # fitted trend of the block rates over the window, in errors


def discharge_rate(t, mass, window=None, n_blocks: int = 8) -> Rate:
    """Mass flow rate from a cumulative discharged mass ``mass(t)`` over ``window``.

    The window ``[t0, t1]`` (default the whole record) is split into ``n_blocks`` equal
    time blocks; each block's rate is its mass increment over its duration (linear
    interpolation of the record at the block edges). ``W`` is the mean block rate - the
    same as the mean slope over the window - and ``W_err = std / sqrt(n_blocks)``.
    ``steady`` says that a straight-line trend of the block rates across the window is
    within :data:`TREND_LIMIT` standard errors of none (``trend_sigma`` is that trend, end
    to end, in units of its standard error).

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> rate = discharge_rate(t, 2.5 * t + 1.0)
    >>> round(rate.W, 12), rate.W_err < 1e-12, rate.steady
    (2.5, True, True)
    """
    t = np.asarray(t, dtype=float)
    m = np.asarray(mass, dtype=float)
    if t.ndim != 1 or t.shape != m.shape or len(t) < 2:
        raise InputError("a discharge record needs matching time and mass series of length >= 2")
    if np.any(np.diff(t) <= 0):
        raise InputError("the times of a discharge record must increase")
    t0, t1 = (t[0], t[-1]) if window is None else (float(window[0]), float(window[1]))
    if not t[0] <= t0 < t1 <= t[-1]:
        raise InputError(
            f"window [{t0:g}, {t1:g}] s lies outside the record [{t[0]:g}, {t[-1]:g}] s"
        )
    n_blocks = max(2, int(n_blocks))
    edges = np.linspace(t0, t1, n_blocks + 1)
    me = np.interp(edges, t, m)
    rates = np.diff(me) / np.diff(edges)
    W = float(rates.mean())
    err = float(rates.std(ddof=1) / np.sqrt(n_blocks))
    trend = _trend_sigma(rates)
    return Rate(
        W,
        err,
        (float(t0), float(t1)),
        n_blocks,
        tuple(map(float, rates)),
        trend < TREND_LIMIT,
        trend,
    )


def _trend_sigma(values) -> float:
    """The least-squares trend of ``values`` against their index, end to end, in units of
    its standard error (0 for a perfectly flat or a perfect-line-free series)."""
    y = np.asarray(values, dtype=float)
    n = len(y)
    if n < 3:
        return 0.0
    x = np.arange(n) - (n - 1) / 2
    slope = float(x @ (y - y.mean()) / (x @ x))
    resid = y - y.mean() - slope * x
    s2 = float(resid @ resid) / (n - 2)
    se = np.sqrt(s2 / (x @ x))
    if se == 0.0:
        return 0.0 if slope == 0.0 else float("inf")
    return abs(slope) / se


@dataclass(frozen=True)
class Window:
    """The steady part of a discharge record: ``[t0, t1]``, whether the steadiness test
    passed (``steady``) and, where it did not, why (``reason``)."""

    t0: float
    t1: float
    steady: bool
    reason: str | None = None


def steady_window(t, mass, t_start: float = 0.0, n_blocks: int = 10, min_blocks: int = 5):
    """The steady part of a discharge record: ``(t0, t1, steady)`` (see :func:`window`)."""
    w = window(t, mass, t_start, n_blocks, min_blocks)
    return w.t0, w.t1, w.steady


def window(t, mass, t_start: float = 0.0, n_blocks: int = 10, min_blocks: int = 5) -> Window:
    """The steady part of a discharge record, with the reason where there is none.

    The record from the later of ``t_start`` (the opening) and the start of the interval
    in which the first mass left is cut into ``n_blocks`` equal time blocks, but no more
    than it has record intervals (a block shorter than an interval would only
    interpolate); fewer than ``min_blocks`` blocks is too short a record to call steady.
    The window starts at the first block whose rate lies within :data:`TREND_LIMIT`
    standard deviations of the later blocks' mean and from which the block rates to the end
    show no trend beyond :data:`TREND_LIMIT` standard errors (:func:`discharge_rate`'s
    test), keeping at least ``min_blocks`` blocks; it ends at the end of the record. If no
    start passes, the last ``min_blocks`` blocks are returned with ``steady = False``.
    """
    t = np.asarray(t, dtype=float)
    m = np.asarray(mass, dtype=float)
    t1 = float(t[-1])
    t_start = max(float(t_start), float(t[0]))
    if not t_start < t1:
        raise InputError("the discharge record ends before the outlet opened")
    moved = np.nonzero(m > m[0])[0]
    if moved.size == 0:
        return Window(t_start, t1, False, "nothing was discharged")
    t_start = max(t_start, float(t[moved[0] - 1]))
    intervals = int(np.sum((t > t_start + 1e-12 * max(1.0, t1)) & (t <= t1)))
    n_blocks = min(int(n_blocks), intervals)
    if n_blocks < min_blocks:
        return Window(
            t_start, t1, False,
            f"only {intervals} recycle intervals after the first particles left at "
            f"{t_start:.3g} s (the steadiness test needs {min_blocks})",
        )  # fmt: skip
    edges = np.linspace(t_start, t1, n_blocks + 1)
    rates = np.diff(np.interp(edges, t, m)) / np.diff(edges)
    for j in range(0, n_blocks - min_blocks + 1):
        rest = rates[j + 1 :]
        spread = rest.std(ddof=1)
        first_ok = (
            abs(rates[j] - rest.mean()) <= TREND_LIMIT * spread
            if spread > 0
            else (rates[j] == rest.mean())
        )
        if first_ok and _trend_sigma(rates[j:]) < TREND_LIMIT:
            return Window(float(edges[j]), t1, True)
    return Window(
        float(edges[n_blocks - min_blocks]), t1, False,
        "no part of the record passes the steadiness test (a trend of the block rates "
        f"beyond {TREND_LIMIT:g} standard errors); run longer",
    )  # fmt: skip


def bulk_solids_fraction(edges, phi, volumes, r_s: float, upto: int | None = None):
    """The bulk solids fraction: the volume-weighted mean of ``phi`` over the radial bins
    wholly below the free surface (outer edge ``<= r_s``), from the first (outlet) bin up
    and at most the first ``upto`` bins; None if no bin qualifies.

    A bin that straddles the free surface is partly empty; leaving it out keeps the mean
    from depending on where ``r_s`` falls relative to the bin edges.

    >>> bulk_solids_fraction([1.0, 2.0, 3.0, 4.0], [0.6, 0.6, 0.3], [1.0, 1.0, 1.0], 3.5)
    0.6
    """
    e = np.asarray(edges, dtype=float)
    n = int(np.count_nonzero(e[1:] <= r_s))
    if upto is not None:
        n = min(n, int(upto))
    if n <= 0:
        return None
    v = np.asarray(volumes, dtype=float)[:n]
    return float(np.sum(np.asarray(phi, dtype=float)[:n] * v) / np.sum(v))


def free_surface_radius(centres, phi, fraction: float = 0.5):
    """The radius where the solids fraction profile, past its peak, falls below ``fraction``
    of the peak, by linear interpolation; the last centre if it never does.

    >>> free_surface_radius([1.0, 2.0, 3.0, 4.0], [0.6, 0.6, 0.2, 0.0])
    2.75
    """
    c = np.asarray(centres, dtype=float)
    p = np.nan_to_num(np.asarray(phi, dtype=float))
    if not (p > 0).any():
        raise InputError("no particles in the measuring sector: the hopper is empty")
    level = fraction * float(p.max())
    start = int(np.argmax(p))
    below = np.nonzero(p[start:] < level)[0]
    if below.size == 0:
        return float(c[-1])
    k = start + int(below[0])
    if k == 0:
        return float(c[0])
    x0, x1, y0, y1 = c[k - 1], c[k], p[k - 1], p[k]
    return float(x0 + (level - y0) * (x1 - x0) / (y1 - y0))
