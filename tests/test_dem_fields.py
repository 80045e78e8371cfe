"""Field maps (hopperflow.dem.fields) on particle data with known answers, no LAMMPS:
cell volumes, a uniform packing, the axis sector of the grid against the radial profile
of the same snapshot, a radial sink flow, the wedge's folded halves and the fabric."""

import math

import numpy as np
import pytest

from hopperflow.dem import DEMInputs
from hopperflow.dem import fields as F
from hopperflow.dem import measure as M

NONE = (np.empty((0, 2), dtype=int), np.empty((0, 3)))


def _uniform_in_cone(rng, n, r_max, theta_max):
    r = r_max * rng.uniform(0, 1, n) ** (1 / 3)
    cos_t = rng.uniform(math.cos(theta_max), 1, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - cos_t**2)
    return np.stack([r * s * np.cos(ph), r * s * np.sin(ph), r * cos_t], axis=1)


def _uniform_in_wedge(rng, n, r_max, theta_max, L):
    r = r_max * np.sqrt(rng.uniform(0, 1, n))
    th = rng.uniform(-theta_max, theta_max, n)
    return np.stack([r * np.sin(th), rng.uniform(0, L, n), r * np.cos(th)], axis=1)


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_cell_volumes_against_monte_carlo(geometry):
    rng = np.random.default_rng(1)
    a = math.radians(30)
    grid = F.Grid(np.linspace(0.5, 2.0, 4), np.linspace(0, a, 4), geometry, 0.7)
    n = 600_000
    if geometry == "cone":
        pts = _uniform_in_cone(rng, n, 2.0, a)
        total = 2 * np.pi * (1 - math.cos(a)) / 3 * 8.0
    else:
        pts = _uniform_in_wedge(rng, n, 2.0, a, 0.7)
        total = 2 * a / 2 * 4.0 * 0.7  # both halves: 2 a (r^2/2) L
    r, th = M.spherical_frame(pts, geometry)[:2]
    cell = grid.index(r, th)
    frac = np.bincount(cell[cell >= 0], minlength=9).reshape(3, 3) / n
    np.testing.assert_allclose(frac * total, grid.volumes, rtol=0.03)


def test_a_uniform_isotropic_packing_maps_to_its_solids_fraction_and_K_one():
    rng = np.random.default_rng(2)
    a = math.radians(30)
    pts = _uniform_in_cone(rng, 300_000, 2.0, a)
    rad = np.full(len(pts), 0.01)
    vp = 4 / 3 * np.pi * 0.01**3
    sv = np.zeros((len(pts), 6))
    sv[:, :3] = 800.0 * vp
    grid = F.Grid(np.linspace(1.0, 2.0, 5), np.linspace(0, a, 4))
    s = F.grid_snapshot(grid, pts, np.zeros_like(pts), rad, np.ones(len(pts)), sv, NONE)
    maps = F.block_fields(np.array([s, s]), grid, 2)
    phi = len(pts) / (2 * np.pi * (1 - math.cos(a)) / 3 * 8.0) * vp
    counts = s[F.SUMS.index("n")]
    assert np.all(np.abs(maps["phi"] / phi - 1) < 4 / np.sqrt(counts))
    np.testing.assert_allclose(maps["K"], 1.0, rtol=1e-10)
    np.testing.assert_allclose(maps["p"], 800.0 * maps["phi"], rtol=1e-10)
    np.testing.assert_allclose(maps["K_err"], 0.0, atol=1e-12)  # identical blocks
    assert np.isnan(maps["A_rr"]).all()  # no contacts: no fabric, said as NaN (blank)


def test_the_axis_sector_of_the_grid_adds_up_to_the_radial_profile():
    # the same snapshot binned both ways: cells with theta < alpha/2 hold exactly what the
    # profile's sector bins hold (counts, volume, mass, contact stress, contacts, n_r^2)
    rng = np.random.default_rng(3)
    a = math.radians(30)
    pts = _uniform_in_cone(rng, 50_000, 2.0, a)
    v = rng.normal(size=pts.shape)
    rad = rng.uniform(0.004, 0.006, len(pts))
    m = rng.uniform(1, 2, len(pts))
    sv = rng.normal(size=(len(pts), 6))
    pairs = M.contact_pairs(pts, rad * 4)
    edges = np.linspace(1.0, 2.0, 6)
    prof = M.bin_snapshot(M.Bins(edges, a / 2), pts, v, rad, m, sv, pairs)
    grid = F.Grid(edges, np.linspace(0, a, 7))
    cells = F.grid_snapshot(grid, pts, v, rad, m, sv, pairs)[:, :, :3].sum(axis=2)
    same = {"n": "n", "solid_volume": "solid_volume", "mass": "mass", "c_rr": "c_rr",
            "c_tt": "c_tt", "c_33": "c_33", "c_rt": "c_rt", "contacts": "contacts",
            "nr2": "n_rr"}  # fmt: skip
    for a_name, b_name in same.items():
        np.testing.assert_allclose(
            cells[F.SUMS.index(b_name)], prof[M.SUM_FIELDS.index(a_name)], rtol=1e-10, atol=1e-12
        )


def test_a_radial_sink_flow_has_its_radial_velocity_and_no_other():
    rng = np.random.default_rng(4)
    a = math.radians(30)
    pts = _uniform_in_cone(rng, 200_000, 2.0, a)
    r = np.linalg.norm(pts, axis=1)
    V = 0.3
    v = -V * pts / r[:, None] ** 3  # v_r = -V / r^2
    grid = F.Grid(np.linspace(1.0, 2.0, 11), np.linspace(0, a, 4))
    s = F.grid_snapshot(grid, pts, v, np.full(len(pts), 1e-3), np.ones(len(pts)),
                        np.zeros((len(pts), 6)), NONE)  # fmt: skip
    maps = F.block_fields(np.array([s, s]), grid, 2)
    rc = 0.5 * (grid.r_edges[1:] + grid.r_edges[:-1])
    # the cell mean of -V/r^2 over r^2 dr: within the curvature of 1/r^2 across a cell
    np.testing.assert_allclose(maps["v_r"], (-V / rc**2)[:, None] * np.ones((1, 3)), rtol=0.01)
    np.testing.assert_allclose(maps["v_theta"], 0.0, atol=1e-12)


def test_the_wedges_halves_fold_with_theta_taken_away_from_the_axis():
    rng = np.random.default_rng(5)
    a = math.radians(30)
    right = _uniform_in_wedge(rng, 20_000, 2.0, a, 0.5)
    right[:, 0] = np.abs(right[:, 0])
    _, _, er, et, _ = M.spherical_frame(right, "wedge")
    v = 0.2 * et - 0.5 * er  # outward and inward components on the right half
    left = right * [-1, 1, 1]
    vl = v * [-1, 1, 1]  # the mirror image of the flow
    grid = F.Grid(np.linspace(1.0, 2.0, 3), np.linspace(0, a, 3), "wedge", 0.5)
    args = (np.full(len(right), 1e-3), np.ones(len(right)), np.zeros((len(right), 6)), NONE)
    R = F.block_fields(np.array([F.grid_snapshot(grid, right, v, *args)] * 2), grid, 2)
    L = F.block_fields(np.array([F.grid_snapshot(grid, left, vl, *args)] * 2), grid, 2)
    np.testing.assert_allclose(L["v_theta"], R["v_theta"], rtol=1e-12)
    np.testing.assert_allclose(R["v_theta"], 0.2, rtol=1e-12)
    np.testing.assert_allclose(L["v_r"], -0.5, rtol=1e-12)


def test_the_fabric_of_radial_contacts():
    rng = np.random.default_rng(6)
    where = _uniform_in_cone(rng, 5000, 2.0, math.radians(25))
    where = where[np.linalg.norm(where, axis=1) > 1.05]
    er = where / np.linalg.norm(where, axis=1)[:, None]
    rad = 1e-4
    pts = np.empty((2 * len(where), 3))
    pts[0::2], pts[1::2] = where - rad * er * 0.99, where + rad * er * 0.99
    idx = np.stack([np.arange(0, len(pts), 2), np.arange(1, len(pts), 2)], axis=1)
    grid = F.Grid(np.array([1.0, 2.0]), np.linspace(0, math.radians(25), 3))
    s = F.grid_snapshot(grid, pts, np.zeros_like(pts), np.full(len(pts), rad),
                        np.ones(len(pts)), np.zeros((len(pts), 6)), (idx, er))  # fmt: skip
    maps = F.block_fields(np.array([s, s]), grid, 2)
    np.testing.assert_allclose(maps["A_rr"], 2 / 3, atol=1e-6)
    np.testing.assert_allclose(maps["A_thth"], -1 / 3, atol=1e-6)
    np.testing.assert_allclose(maps["A_33"], -1 / 3, atol=1e-6)
    np.testing.assert_allclose(maps["A_rth"], 0.0, atol=1e-6)
    np.testing.assert_allclose(maps["Z"], 1.0, rtol=1e-12)  # one contact per two particles


def test_columns_round_trip_to_the_grid():
    p = DEMInputs(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004)
    grid = F.grid_for(p, 0.12)
    nr, nt = grid.shape
    assert grid.r_edges[0] <= p.apex_depth < grid.r_edges[1]  # from the outlet plane up
    maps = {q: np.arange(nr * nt, dtype=float).reshape(nr, nt) + 1 for q in F.QUANTITIES}
    maps.update({q + "_err": np.zeros((nr, nt)) for q in F.QUANTITIES})
    maps["phi"] = np.full((nr, nt), 0.5)
    maps["phi"][-1] = np.nan  # an empty row: left out of the file
    cols = F.columns(grid, maps, p)
    assert len(cols["r_over_r0"]) == (nr - 1) * nt
    r_e, t_e, vals = F.to_grid(cols, "K")
    np.testing.assert_allclose(r_e, grid.r_edges[:-1] / p.r0, rtol=1e-9)
    np.testing.assert_allclose(t_e, np.degrees(grid.theta_edges), rtol=1e-9)
    np.testing.assert_array_equal(vals, maps["K"][:-1])


def test_cells_smaller_than_a_few_particles_are_left_out_of_the_maps():
    # by the outlet of a narrow cone a cell holds one or two particles, binned whole by
    # their centres: their "solids fraction" can exceed 1 and would make the run directory
    # unreadable; such cells are not written
    import warnings

    import numpy as np

    from hopperflow.dem import DEMInputs, fields

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the narrow outlet's jam warning
        p = DEMInputs(mu=0.3, alpha_deg=30, outlet=0.014, particle_diameter=0.004)
    grid = fields.grid_for(p, 4 * p.r0)
    small = grid.volumes < fields.MIN_CELL_PARTICLES * p.mean_particle_volume()
    assert small.any() and not small.all()
    maps = {}
    for q in fields.QUANTITIES:
        maps[q] = np.full(grid.shape, 0.5)
        maps[q + "_err"] = np.full(grid.shape, 0.01)
    maps["phi"][small] = 1.05
    cols = fields.columns(grid, maps, p)
    assert len(cols["phi"]) == int((~small).sum()) and np.all(cols["phi"] < 1)
