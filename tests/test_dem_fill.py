"""The packed fill (hopperflow.dem.fill): random sequential addition checked on its own
terms, without LAMMPS: no two spheres overlap (across the wedge's periodic slot too),
none pierces a wall or the floor, the region's volume is right, and the closed-form fill
height inverts it."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hopperflow import InputError
from hopperflow.dem import DEMInputs
from hopperflow.dem import fill as F

BASE = dict(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004)


def hopper(geometry="cone", particles=5000, **kw):
    return DEMInputs(**{**BASE, "geometry": geometry, "particles": particles, "fill": "pack", **kw})


def _min_gap(x, p):
    if p.geometry == "wedge":
        q = x + np.array([1.0, 0.0, 1.0])
        q[:, 1] %= p.slot
        tree = cKDTree(q, boxsize=[10.0, p.slot, 10.0])
    else:
        q, tree = x, cKDTree(x)
    return tree.query(q, k=2)[0][:, 1].min()


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_packing_is_free_of_overlaps_inside_the_walls_and_above_the_floor(geometry):
    p = hopper(geometry, 6000, size_spread=0.1)
    x = F.random_packing(p, np.random.default_rng(3))
    assert x.shape == (6000, 3)
    assert _min_gap(x, p) >= p.d_max * (1 - 1e-12)  # spheres of the largest diameter
    assert x[:, 2].min() >= F.FLOOR_CLEARANCE * p.d_max - 1e-15
    assert x[:, 2].max() <= F.pack_top(p) + 1e-12 < p.wall_height
    t = math.tan(p.alpha)
    across = np.hypot(x[:, 0], x[:, 1]) if geometry == "cone" else np.abs(x[:, 0])
    # distance to the wall along its normal: (half + z tan a - across) cos a
    gap = (p.half + x[:, 2] * t - across) * math.cos(p.alpha)
    assert gap.min() >= F.WALL_CLEARANCE * p.d_max - 1e-12
    if geometry == "wedge":
        assert 0 <= x[:, 1].min() and x[:, 1].max() < p.slot


def test_the_packing_fills_the_region_uniformly_at_the_packing_fraction():
    p = hopper("cone", 8000)
    x = F.random_packing(p, np.random.default_rng(4))
    z_lo, z_hi = F.FLOOR_CLEARANCE * p.d_max, F.pack_top(p)
    phi = len(x) * math.pi / 6 * p.d_max**3 / F.region_volume(p, z_lo, z_hi)
    assert phi == pytest.approx(F.PACK_FRACTION, rel=1e-9)
    # equal-volume slabs hold equal counts, to Poisson error (uniform in the region)
    edges = [z_lo]
    for k in range(1, 5):  # bisect for the heights that cut the volume in quarters
        lo, hi = z_lo, z_hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if F.region_volume(p, z_lo, mid) < k / 4 * F.region_volume(
                p, z_lo, z_hi) else (lo, mid)  # fmt: skip
        edges.append(hi)
    counts = np.histogram(x[:, 2], bins=edges)[0]
    assert np.all(np.abs(counts - 2000) < 4 * math.sqrt(2000))


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_region_volume_against_monte_carlo_and_the_fill_height_inverts_it(geometry):
    p = hopper(geometry, 3000)
    rng = np.random.default_rng(5)
    z_lo, z_hi = 0.01, 0.08
    X0 = p.half - F.WALL_CLEARANCE * p.d_max / math.cos(p.alpha)
    t = math.tan(p.alpha)
    Xm = X0 + t * z_hi
    n = 400_000
    pts = rng.uniform([-Xm, -Xm, z_lo], [Xm, Xm, z_hi], (n, 3))
    across = np.hypot(pts[:, 0], pts[:, 1]) if geometry == "cone" else np.abs(pts[:, 0])
    inside = across < X0 + t * pts[:, 2]
    box = (2 * Xm) ** 2 * (z_hi - z_lo) if geometry == "cone" else 2 * Xm * (z_hi - z_lo)
    depth = 1.0 if geometry == "cone" else p.slot
    mc = inside.mean() * box * depth
    assert F.region_volume(p, z_lo, z_hi) == pytest.approx(mc, rel=5 / math.sqrt(n))
    top = F.pack_top(p, 2500)
    got = F.region_volume(p, F.FLOOR_CLEARANCE * p.d_max, top) * F.PACK_FRACTION
    assert got == pytest.approx(2500 * math.pi / 6 * p.d_max**3, rel=1e-12)


def test_a_given_height_too_low_for_the_packed_fill_is_refused_before_the_engine():
    with pytest.raises(InputError, match=r"do not fit .* packed fill"):
        hopper("wedge", 30000, height=0.2)
    h = 0.3
    fits = F.pack_capacity(hopper("wedge", 1000, height=h), h)
    hopper("wedge", fits, height=h)  # exactly what it holds is accepted


def test_the_fill_is_reproducible_and_seeded():
    p = hopper("wedge", 2000)
    a = F.random_packing(p, np.random.default_rng([1, 1]))
    b = F.random_packing(p, np.random.default_rng([1, 1]))
    c = F.random_packing(p, np.random.default_rng([2, 1]))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_auto_fill_keeps_the_original_fill_for_small_runs():
    from hopperflow.dem.inputs import AUTO_RANDOM_FILL_MAX

    small = DEMInputs(**BASE, particles=AUTO_RANDOM_FILL_MAX)
    big = DEMInputs(**BASE, particles=AUTO_RANDOM_FILL_MAX + 1)
    assert small.fill_method == "random" and big.fill_method == "pack"
    assert small.to_dict()["fill"] == "random" and big.to_dict()["fill"] == "pack"
    # a run recorded before fills were named used the random fill
    old = {k: v for k, v in big.to_dict().items() if k != "fill"}
    assert DEMInputs.from_dict(old).fill_method == "random"
    with pytest.raises(InputError, match="unknown fill"):
        DEMInputs(**BASE, fill="sprinkle")
