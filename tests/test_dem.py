"""DEM measurement, inputs and run directories on synthetic data with known answers.

Nothing here needs LAMMPS: the estimators are checked on particle data built by hand,
the run directory on a synthetic run. The simulation itself is in test_dem_smoke.py.
"""

import json
import math
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.dem import DEMInputs, hertz_contact_time, load, save
from hopperflow.dem import measure as M
from hopperflow.dem.result import analyse
from hopperflow.dem.simulation import RawRun

BASE = dict(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004)


# ------------------------------------------------------------------ frames and rotation
@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_frame_is_orthonormal_and_right_handed(geometry):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(200, 3)) + np.array([0, 0, 3])
    r, _, er, et, e3 = M.spherical_frame(pts, geometry)
    for a in (er, et, e3):
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1, atol=1e-14)
    np.testing.assert_allclose(np.einsum("ni,ni->n", er, et), 0, atol=1e-14)
    np.testing.assert_allclose(np.einsum("ni,ni->n", er, e3), 0, atol=1e-14)
    np.testing.assert_allclose(np.einsum("ni,ni->n", et, e3), 0, atol=1e-14)
    if geometry == "cone":
        np.testing.assert_allclose(r[:, None] * er, pts, atol=1e-13)  # e_r points at x
        np.testing.assert_allclose(np.cross(er, et), e3, atol=1e-14)  # (r, theta, phi)
    else:
        flat = pts.copy()
        flat[:, 1] = 0
        np.testing.assert_allclose(r[:, None] * er, flat, atol=1e-13)


def test_rotation_keeps_the_invariants_and_isotropy():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(50, 3, 3))
    t = a + a.transpose(0, 2, 1)
    pts = rng.normal(size=(50, 3))
    _, _, er, et, e3 = M.spherical_frame(pts)
    rr, tt, pp, rt = M.rotate_stress(t, er, et, e3)
    np.testing.assert_allclose(rr + tt + pp, np.trace(t, axis1=1, axis2=2), atol=1e-12)
    iso = np.broadcast_to(2.5 * np.eye(3), (50, 3, 3))
    rr, tt, pp, rt = M.rotate_stress(iso, er, et, e3)
    np.testing.assert_allclose([rr, tt, pp], 2.5, atol=1e-14)
    np.testing.assert_allclose(rt, 0, atol=1e-14)


def test_rotation_of_a_radial_field_gives_its_spherical_components():
    # sigma = s_r e_r e_r + s_t (I - e_r e_r): sigma_rr = s_r, sigma_thth = sigma_phph = s_t
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(40, 3))
    _, _, er, et, e3 = M.spherical_frame(pts)
    t = 1.5 * np.eye(3) + (4.0 - 1.5) * np.einsum("ni,nj->nij", er, er)
    rr, tt, pp, rt = M.rotate_stress(t, er, et, e3)
    np.testing.assert_allclose(rr, 4.0, rtol=1e-13)
    np.testing.assert_allclose([tt, pp], 1.5, rtol=1e-13)
    np.testing.assert_allclose(rt, 0, atol=1e-13)


def test_voigt_order_is_lammps():
    t = M.tensor_from_voigt([[1, 2, 3, 4, 5, 6]])[0]
    assert t.tolist() == [[1, 4, 5], [4, 2, 6], [5, 6, 3]]


# ------------------------------------------------------------------ binning
def _uniform_in_cone(rng, n, r_max, theta_max):
    # uniform in the spherical sector r < r_max, theta < theta_max
    r = r_max * rng.uniform(0, 1, n) ** (1 / 3)
    cos_t = rng.uniform(math.cos(theta_max), 1, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - cos_t**2)
    return np.stack([r * s * np.cos(ph), r * s * np.sin(ph), r * cos_t], axis=1)


def test_sector_volume_against_monte_carlo():
    rng = np.random.default_rng(4)
    th = math.radians(20)
    pts = _uniform_in_cone(rng, 400_000, 2.0, math.radians(40))
    bins = M.Bins(np.linspace(0.5, 2.0, 7), th)
    i = bins.index(*M.spherical_frame(pts)[:2])
    total = 2 * np.pi * (1 - math.cos(math.radians(40))) / 3 * 8.0
    frac = np.bincount(i[i >= 0], minlength=6) / len(pts)
    np.testing.assert_allclose(frac * total, bins.volumes, rtol=0.02)
    # wedge: theta_max L (r_b^2 - r_a^2), both halves
    assert M.sector_volume([1.0, 2.0], 0.25, "wedge", 3.0)[0] == pytest.approx(0.25 * 3 * 3)


def test_solids_fraction_and_hydrostatic_stress_of_a_uniform_packing():
    # particles of radius a spread uniformly at number density n: phi = n 4/3 pi a^3;
    # each carries the same isotropic stress x volume p v: sigma_rr = sigma_thth = p phi/...
    rng = np.random.default_rng(5)
    theta_max = math.radians(15)
    pts = _uniform_in_cone(rng, 300_000, 2.0, math.radians(30))
    vol = 2 * np.pi * (1 - math.cos(math.radians(30))) / 3 * 8.0
    a = 0.01
    n_density = len(pts) / vol
    radii = np.full(len(pts), a)
    vp = 4 / 3 * np.pi * a**3
    p = 1000.0
    sv = np.zeros((len(pts), 6))
    sv[:, :3] = p * vp
    bins = M.Bins(np.linspace(1.0, 2.0, 5), theta_max)
    sums = M.bin_snapshot(
        bins,
        pts,
        np.zeros_like(pts),
        radii,
        np.ones(len(pts)),
        sv,
        M.contact_pairs(pts[:2], radii[:2]),
    )
    prof = M.block_profiles(np.array([sums, sums]), bins.volumes, 2)
    phi = n_density * vp
    counts = sums[M.SUM_FIELDS.index("n")]
    tol = 4 / np.sqrt(counts)  # four standard deviations of the Poisson count
    assert np.all(np.abs(prof["phi"] / phi - 1) < tol)
    np.testing.assert_allclose(prof["sigma_rr"], p * prof["phi"], rtol=1e-12)
    np.testing.assert_allclose(prof["K"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(prof["f"], 0.0, atol=1e-12)


def test_streaming_stress_removes_the_mean_flow():
    rng = np.random.default_rng(6)
    pts = _uniform_in_cone(rng, 100_000, 2.0, math.radians(20))
    bins = M.Bins(np.linspace(1.0, 2.0, 3), math.radians(10))
    m = np.full(len(pts), 2.0)
    sv = np.zeros((len(pts), 6))
    none = (np.empty((0, 2), dtype=int), np.empty((0, 3)))
    # a uniform flow: no streaming stress at all
    v = np.broadcast_to([0.3, -0.2, -1.0], pts.shape)
    s = M.bin_snapshot(bins, pts, v, np.full(len(pts), 0.01), m, sv, none)
    prof = M.block_profiles(np.array([s, s]), bins.volumes, 2)
    np.testing.assert_allclose(prof["kinetic_rr"], 0, atol=1e-9)
    # isotropic fluctuations of variance s2 about it: kinetic_rr = rho s2 (mass density)
    s2 = 0.04
    v = v + rng.normal(scale=math.sqrt(s2), size=pts.shape)
    s = M.bin_snapshot(bins, pts, v, np.full(len(pts), 0.01), m, sv, none)
    prof = M.block_profiles(np.array([s, s]), bins.volumes, 2)
    i = M.SUM_FIELDS.index("mass")
    rho = s[i] / bins.volumes
    for k in ("kinetic_rr", "kinetic_thth", "kinetic_33"):
        np.testing.assert_allclose(prof[k], rho * s2, rtol=0.03)


# ------------------------------------------------------------------ fabric
def test_contacts_are_touching_pairs_not_neighbours():
    x = np.array([[0, 0, 0], [0.99, 0, 0], [0, 1.01, 0], [0, 0, 2.0]])
    pairs, n = M.contact_pairs(x, np.full(4, 0.5))
    assert pairs.tolist() == [[0, 1]]
    np.testing.assert_allclose(n, [[1, 0, 0]])


def test_contacts_across_the_periodic_slot():
    x = np.array([[0.0, 0.05, 0.0], [0.0, 0.98, 0.0], [0.0, 0.5, 0.0]])
    pairs, n = M.contact_pairs(x, np.full(3, 0.05), periodic_y=(0.0, 1.0))
    assert pairs.tolist() == [[0, 1]]
    np.testing.assert_allclose(n, [[0, -1, 0]], atol=1e-12)  # from 0 to 1 through y = 0


def _fabric_of(normals, where):
    """A_rr of contacts with the given normals at the given contact points (pairs of
    particles placed on either side of each point)."""
    rad = 0.01
    a = where - rad * normals * 0.99
    b = where + rad * normals * 0.99
    pts = np.empty((2 * len(where), 3))
    pts[0::2], pts[1::2] = a, b
    radii = np.full(len(pts), rad)
    idx = np.stack([np.arange(0, len(pts), 2), np.arange(1, len(pts), 2)], axis=1)
    pairs = (idx, normals)
    bins = M.Bins(np.array([1.0, 2.0]), math.radians(20))
    s = M.bin_snapshot(
        bins, pts, np.zeros_like(pts), radii, np.ones(len(pts)), np.zeros((len(pts), 6)), pairs
    )
    return M.block_profiles(np.array([s, s]), bins.volumes, 2)["A_rr"][0]


def test_fabric_of_radial_chains_isotropic_and_tangential_contacts():
    rng = np.random.default_rng(7)
    where = _uniform_in_cone(rng, 20_000, 2.0, math.radians(15))
    where = where[np.linalg.norm(where, axis=1) > 1.05]
    er = where / np.linalg.norm(where, axis=1)[:, None]
    assert _fabric_of(er, where) == pytest.approx(2 / 3, abs=1e-12)  # all along e_r
    _, _, _, et, _ = M.spherical_frame(where)
    # all across (the contact point sits 1e-4 r off the point: e_r there tilts by ~1e-4)
    assert _fabric_of(et, where) == pytest.approx(-1 / 3, abs=1e-7)
    iso = rng.normal(size=where.shape)
    iso /= np.linalg.norm(iso, axis=1)[:, None]
    assert abs(_fabric_of(iso, where)) < 4 * math.sqrt(4 / 45 / len(where))


def test_fabric_estimator_on_a_real_contact_network():
    # a simple-cubic lattice: contacts along x, y, z; seen from the apex along z (theta
    # small) the radial direction is nearly z, so <(n.e_r)^2> -> 1/3 and A_rr -> 0
    g = np.arange(-6, 7) * 0.0199
    x, y, z = np.meshgrid(g, g, g + 1.5, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    pairs = M.contact_pairs(pts, np.full(len(pts), 0.01))
    # exactly 3 directions: 3 * 12 * 13 * 13 bonds in a 13^3 lattice
    assert len(pairs[0]) == 3 * 12 * 13 * 13
    bins = M.Bins(np.array([1.0, 2.0]), math.radians(90))
    s = M.bin_snapshot(
        bins,
        pts,
        np.zeros_like(pts),
        np.full(len(pts), 0.01),
        np.ones(len(pts)),
        np.zeros((len(pts), 6)),
        pairs,
    )
    prof = M.block_profiles(np.array([s, s]), bins.volumes, 2)
    assert abs(prof["A_rr"][0]) < 0.01
    assert prof["Z"][0] == pytest.approx(2 * len(pairs[0]) / len(pts), rel=1e-12)


# ------------------------------------------------------------------ rates and windows
def test_rate_of_a_poisson_discharge_and_its_error():
    rng = np.random.default_rng(8)
    W_true, dt, m = 0.4, 0.01, 8.4e-5
    Ws, errs = [], []
    for _ in range(300):
        counts = rng.poisson(W_true / m * dt, 60)
        t = np.arange(61) * dt
        mass = np.concatenate([[0.0], np.cumsum(counts)]) * m
        rate = M.discharge_rate(t, mass)
        Ws.append(rate.W)
        errs.append(rate.W_err)
    Ws, errs = np.array(Ws), np.array(errs)
    assert abs(Ws.mean() - W_true) < 3 * Ws.std() / math.sqrt(len(Ws))
    # the block error is an honest estimate of the scatter of W between runs
    assert np.mean(errs) == pytest.approx(Ws.std(), rel=0.15)


def test_steady_window_skips_the_opening_transient():
    t = np.linspace(0, 1, 201)
    rate = np.where(t < 0.2, 0.4 * t / 0.2, 0.4)  # a ramp, then steady
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    rng = np.random.default_rng(9)
    mass = mass + np.cumsum(rng.normal(0, 1e-4, mass.size))
    t0, t1, steady = M.steady_window(t, mass)
    assert steady and 0.2 <= t0 <= 0.35 and t1 == 1.0
    assert M.discharge_rate(t, mass, (t0, t1)).W == pytest.approx(0.4, rel=0.01)


def test_a_record_that_never_settles_is_not_steady():
    t = np.linspace(0, 1, 201)
    mass = 0.5 * t**2  # the rate keeps rising
    assert M.steady_window(t, mass)[2] is False
    assert M.discharge_rate(t, mass).steady is False


def test_rate_refuses_bad_records():
    with pytest.raises(InputError, match="increase"):
        M.discharge_rate([0, 1, 1], [0, 1, 2])
    with pytest.raises(InputError, match="outside"):
        M.discharge_rate([0, 1, 2], [0, 1, 2], (1, 3))


def test_free_surface_radius():
    c = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert M.free_surface_radius(c, [0.5, 0.6, 0.6, 0.3, 0.0]) == pytest.approx(4.0)
    assert M.free_surface_radius(c, [0.5, 0.6, 0.6, 0.6, 0.6]) == 5.0
    with pytest.raises(InputError, match="empty"):
        M.free_surface_radius(c, np.zeros(5))


# ------------------------------------------------------------------ inputs
def test_hertz_contact_time_against_the_collision_itself():
    # integrate m* x'' = -(4/3) E* sqrt(R*) x^(3/2) from x = 0 at speed v: the contact
    # lasts until x returns to 0 (Johnson 1985, section 11.4)
    d, rho, E, nu, v = 0.004, 2500.0, 5e6, 0.3, 1.3
    m_star = rho * math.pi / 6 * d**3 / 2
    E_star = E / (2 * (1 - nu**2))
    k = 4 / 3 * E_star * math.sqrt(d / 4)

    def rhs(t, y):
        return [y[1], -k * max(y[0], 0.0) ** 1.5 / m_star]

    def back(t, y):
        return y[0]

    back.terminal, back.direction = True, -1
    with np.errstate(under="ignore"):  # scipy's step-size floor at t = 0
        sol = solve_ivp(
            rhs, (0, 1e-2), [0.0, v], events=back, rtol=1e-11, atol=1e-16, max_step=1e-6
        )
    assert hertz_contact_time(d, rho, E, nu, v) == pytest.approx(sol.t_events[0][0], rel=2e-3)


def test_default_inputs_and_their_derived_numerics():
    p = DEMInputs(**BASE)
    assert p.r0 == pytest.approx(0.032)  # (D_o/2)/sin 30
    assert p.apex_depth == pytest.approx(0.016 / math.tan(math.radians(30)))
    assert p.dt <= p.contact_time / 10
    assert p.capacity(p.wall_height) >= p.particles
    assert DEMInputs.from_dict(p.to_dict()).to_dict() == p.to_dict()
    w = DEMInputs(**{**BASE, "geometry": "wedge", "outlet": 0.024})
    assert w.slot == pytest.approx(0.032) and w.to_dict()["periodic_depth"] == pytest.approx(0.032)
    # a run directory of earlier versions spells the periodic depth slot_length
    old = {**w.to_dict(), "slot_length": 0.04}
    del old["periodic_depth"]
    assert DEMInputs.from_dict(old).slot == 0.04
    # an edited result.json without a required input: named, not the dataclass's words
    lacking = p.to_dict()
    del lacking["mu"], lacking["outlet"]
    with pytest.raises(InputError, match=r"^the DEM inputs lack mu, outlet$"):
        DEMInputs.from_dict(lacking)


def test_inputs_from_and_to_the_domain_objects():
    from hopperflow import Hopper, Material

    h = Hopper.wedge(30.0, 0.024, slot_length=1.0, wall_friction=0.2)
    m = Material(particle_diameter=0.004, particle_friction=0.3)
    p = DEMInputs.from_domain(h, m, particles=700, periodic_depth=0.04)
    assert (p.mu, p.mu_wall, p.outlet, p.slot, p.density) == (0.3, 0.2, 0.024, 0.04, 2500.0)
    assert p.hopper.outlet_width == 0.024 and p.hopper.wall_friction == 0.2
    assert p.material.mu == 0.3 and p.material.particle_density == 2500.0
    # the DEM's wall friction defaults to mu: the view says what the run used
    q = DEMInputs.from_domain(Hopper.cone(30.0, 0.032), m)
    assert q.hopper.wall_friction == 0.3 and q == DEMInputs(**BASE)
    with pytest.raises(InputError, match="particle friction"):
        DEMInputs.from_domain(h, Material(particle_diameter=0.004))


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"outlet": 0.007}, "cannot discharge"),
        ({"particle_diameter": -0.004}, "particle diameter"),
        ({"density": 0.0}, "density"),
        ({"youngs_modulus": float("nan")}, "Young"),
        ({"mu": -0.1}, "friction"),
        ({"wall_friction": -0.1}, "wall friction"),
        ({"timestep": 1e-3}, "stable limit"),
        ({"height": 0.02}, "do not fit"),
        ({"protocol": "hose"}, "protocol"),
        ({"alpha_deg": 90.0}, "half-angle"),
        ({"poisson_ratio": 0.5}, "Poisson"),
        ({"restitution": 0.0}, "restitution"),
        ({"particles": 3.5}, "whole number"),
        ({"seed": 0}, "seed"),
        ({"periodic_depth": 0.1}, "cone has none"),
    ],
)
def test_bad_inputs_are_refused_with_the_reason(change, needle):
    with pytest.raises(InputError, match=needle):
        DEMInputs(**{**BASE, **change})


def test_a_jamming_outlet_is_refused_before_the_engine_and_a_narrow_one_warns(capsys):
    # 2.5 d: arches jam it; refused with the reason before LAMMPS (issue #23: it used to
    # run for a minute and then exit 2 without saying why)
    with pytest.raises(InputError, match=r"2\.5 particle diameters wide: arches jam it"):
        DEMInputs(**{**BASE, "outlet": 0.010})
    code = main(["dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.01",
                 "--particle-diameter", "0.004", "--out", "/nonexistent-never/run"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "arches jam it" in err and len(err.splitlines()) == 1
    with pytest.warns(UserWarning, match="may jam"):
        DEMInputs(**{**BASE, "outlet": 0.014})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DEMInputs(**BASE)


# ------------------------------------------------------------------ results on disk
def synthetic_run(complete=True, W=0.4, seed=10, fill=None):
    """A RawRun as the simulation would record it, for a steady discharge at rate W with
    a uniform packing in the bins (``fill``: the full fraction of each of the 12 bins,
    by default 9 full ones, one a fifth full and two empty)."""
    p = DEMInputs(**BASE, time=0.4)
    raw = RawRun(p)
    raw.opening_mass = p.particles * p.density * p.mean_particle_volume()
    rng = np.random.default_rng(seed)
    m = p.density * p.mean_particle_volume()
    edges = p.r0 + np.arange(0, 13) * p.particle_diameter
    raw.bin_edges = edges
    bins = M.Bins(edges, p.sector_fraction * p.alpha)
    count = 0
    for k in range(1, 41):
        tk = 0.01 * k
        count += rng.poisson(W / m * 0.01)
        raw.t.append(tk)
        raw.discharged.append(count)
        raw.discharged_mass.append(count * m)
        raw.in_hopper.append(p.particles - 20)
        raw.kinetic_energy.append(1e-3)
        raw.total_mass.append(p.particles * m)
        if k % 2 == 0:
            s = np.zeros((len(M.SUM_FIELDS), len(edges) - 1))
            fill = np.r_[np.ones(9), 0.2, 0.0, 0.0] if fill is None else np.asarray(fill)
            s[M.SUM_FIELDS.index("n")] = 30 * fill
            s[M.SUM_FIELDS.index("solid_volume")] = 0.58 * bins.volumes * fill
            s[M.SUM_FIELDS.index("mass")] = 0.58 * bins.volumes * fill * p.density
            sig = 500.0 * (1 + 0.01 * rng.normal(size=edges.size - 1))
            s[M.SUM_FIELDS.index("c_rr")] = sig * bins.volumes * fill
            s[M.SUM_FIELDS.index("c_tt")] = 2 * sig * bins.volumes * fill
            s[M.SUM_FIELDS.index("c_33")] = 2 * sig * bins.volumes * fill
            s[M.SUM_FIELDS.index("contacts")] = 60 * fill
            s[M.SUM_FIELDS.index("nr2")] = 60 * fill * (1 / 3 - 0.08)
            raw.samples.append(s)
            raw.sample_t.append(tk)
    raw.complete = complete
    raw.status = "complete" if complete else "incomplete: the simulation lost atoms"
    raw.timings = {"wall_s": 1.0}
    return raw


def test_analysis_of_a_synthetic_run():
    res = analyse(synthetic_run(), {"lammps": "test"})
    assert res.W == pytest.approx(0.4, rel=0.05) and 0 < res.W_err < 0.02
    assert res.steady
    np.testing.assert_allclose(res.profiles["K"], 2.0, rtol=0.03)
    np.testing.assert_allclose(res.profiles["phi"], 0.58, rtol=1e-12)
    np.testing.assert_allclose(res.profiles["A_rr"], -0.08, atol=1e-12)
    assert res.phi_bulk == pytest.approx(0.58)
    # the free surface is where phi falls to half its peak: between bins 9 (0.58) and 10
    assert 9 < (res.r1_hat * res.inputs.r0 - res.inputs.r0) / res.inputs.particle_diameter < 10.5
    rho_b = 2500 * 0.58
    eff = 0.032 - 1.5 * 0.004
    assert res.C == pytest.approx(res.W / (rho_b * math.sqrt(9.80665) * eff**2.5))
    assert res.C_no_annulus == pytest.approx(res.W / (rho_b * math.sqrt(9.80665) * 0.032**2.5))


def clogged_run(after=25):
    """The synthetic run clogged after ``after`` recycle intervals: nothing leaves from
    then on, and the run stopped ``clog_after`` (1 s: 100 intervals) later."""
    raw = synthetic_run()
    last = raw.discharged[after - 1]
    for k in range(after, len(raw.t)):
        raw.discharged[k] = last
        raw.discharged_mass[k] = raw.discharged_mass[after - 1]
    raw.clogged_at = raw.t[after - 1]
    return raw


def test_a_recycling_run_that_clogged_is_a_result_with_its_time_and_the_rate_before():
    """A recycling run (rain) where nothing left the outlet for the clog time stops there;
    its rate is the flow's before the clog (not lowered by the time after it), the time
    is kept through the run directory, and the note says it."""
    res = analyse(clogged_run(), {})
    assert res.clogged_at == pytest.approx(0.25)
    assert res.W == pytest.approx(0.4, rel=0.08) and res.steady_window_s[1] <= 0.25 + 1e-12
    assert any(n.startswith("CLOGGED at t = 0.25 s") for n in res.notes)
    assert res.to_json()["clogged_at"] == res.clogged_at
    plain = analyse(synthetic_run(), {})
    assert plain.clogged_at is None and plain.to_json()["clogged_at"] is None


def test_a_run_that_clogged_before_a_rate_is_a_result_with_its_time(tmp_path, capsys):
    # fewer than MIN_FLOW_PARTICLES left before the clog: finished, no rate, the time kept
    # (read back: a finished run without a rate is one that clogged)
    from hopperflow.dem.result import MIN_FLOW_PARTICLES

    raw = clogged_run(after=3)
    assert raw.discharged[-1] < MIN_FLOW_PARTICLES
    res = analyse(raw, {})
    assert res.complete and res.W is None and res.clogged_at == pytest.approx(0.03)
    assert any(n.startswith("CLOGGED at t = 0.03 s after") for n in res.notes)
    save(res, tmp_path / "run")
    back = load(tmp_path / "run")
    assert back.clogged_at == res.clogged_at and back.W is None and back.complete
    # nothing for the models to be set against: dem compare says why, in one line
    assert main(["dem", "compare", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "clogged at t = 0.03 s before it had a rate" in err and len(err.splitlines()) == 1


def test_a_clog_the_runs_end_cut_short_is_a_clog():
    # nothing left over the record's last 0.25 s, far beyond 20 mean gaps between exits
    # (1/48 of an interval) and the shortest clog time (0.198 s), but shorter than the 1 s
    # clog time: clogged at the last exit, the rate the flow's before it (a steady Poisson
    # stream leaves no such gap)
    raw = clogged_run(after=15)
    raw.clogged_at = None
    res = analyse(raw, {})
    assert res.clogged_at == pytest.approx(0.15)
    assert res.W == pytest.approx(0.4, rel=0.08)
    assert any("the run's end came first" in n for n in res.notes)
    assert analyse(synthetic_run(), {}).clogged_at is None


def test_a_clog_outside_its_record_is_refused_as_damaged(tmp_path):
    import json as _json

    save(analyse(clogged_run(), {}), tmp_path / "run")
    path = tmp_path / "run" / "result.json"
    data = _json.loads(path.read_text())
    for bad in (100.0, 0.0):
        path.write_text(_json.dumps({**data, "clogged_at": bad}))
        with pytest.raises(InputError, match=r"clogged_at = .* lies outside the record"):
            load(tmp_path / "run")


def test_a_partial_record_with_nothing_leaving_in_its_window_has_no_rate():
    # a checkpoint's analysis while the outlet is blocked (not yet for the clog time):
    # the steady window's rate is zero; no rate, not a division by zero
    raw = clogged_run(after=10)  # its window: the 28 intervals after the last exit
    raw.clogged_at, raw.complete = None, False
    res = analyse(raw, {})
    assert res.W is None and any("nothing left the outlet" in n for n in res.notes)
    raw.complete = True  # finished so: a clog the run's end cut short
    assert analyse(raw, {}).clogged_at == pytest.approx(0.1)


def test_a_recycling_run_stops_where_nothing_left_for_the_clog_time():
    from types import SimpleNamespace

    from hopperflow.dem.simulation import HopperSimulation

    p = DEMInputs(**BASE, time=3.0)  # rain: recycles every particle
    n = round(p.clog_after / p.recycle_interval)
    raw = SimpleNamespace(t=[], discharged=[], clogged_at=None)
    sim = SimpleNamespace(p=p, raw=raw)
    for k in range(1, 3 * n):
        raw.t.append(k * p.recycle_interval)
        raw.discharged.append(min(k, 40) * 7)
        if HopperSimulation._clogged(sim):
            break
    assert raw.clogged_at == pytest.approx(40 * p.recycle_interval)
    assert len(raw.t) == 40 + n


def _surface_at(h):
    """The full fraction of each of the 12 unit bins of a pile whose level is ``h`` bins
    above the outlet (bins below full, the one it cuts partly)."""
    return np.clip(h - np.arange(12), 0.0, 1.0)


def test_phi_bulk_does_not_jump_as_the_free_surface_crosses_a_bin_edge():
    # a uniform packing (phi = 0.58) up to a level h that rises through bin 8 into bin 9:
    # the free surface (phi at half its peak) crosses the outer edge of bin 8 (9 d above
    # r0). The bin it cuts is partly empty; phi_bulk must not see it.
    seen = []
    for h in np.linspace(8.55, 9.45, 7):
        res = analyse(synthetic_run(fill=_surface_at(h)), {"lammps": "test"})
        p = res.inputs
        r_s = (res.r1_hat * p.r0 - p.r0) / p.particle_diameter  # in bins above r0
        seen.append(r_s)
        assert res.phi_bulk == pytest.approx(0.58, rel=1e-12), h
        assert res.bulk_density == pytest.approx(0.58 * p.density, rel=1e-12)
        # the profiles still report every bin whose centre is below the surface
        n = len(res.profiles["r_over_r0"])
        assert n == int(np.floor(r_s - 0.5)) + 1
    assert min(seen) < 9.0 < max(seen)  # the surface did cross the edge


def test_phi_bulk_is_the_mean_over_the_bins_wholly_below_the_surface():
    edges = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    phi = np.array([0.6, 0.5, 0.4, 0.1])
    for geometry, vols in (("cone", np.diff(edges**3)), ("wedge", np.diff(edges**2))):
        v = M.sector_volume(edges, 0.3, geometry)
        np.testing.assert_allclose(v / v[0], vols / vols[0], rtol=1e-12)
        # r_s on the outer edge of bin 2: bins 0-2; just under it: bins 0-1
        three = np.sum(phi[:3] * v[:3]) / np.sum(v[:3])
        assert M.bulk_solids_fraction(edges, phi, v, 4.0) == pytest.approx(three, rel=1e-14)
        two = np.sum(phi[:2] * v[:2]) / np.sum(v[:2])
        assert M.bulk_solids_fraction(edges, phi, v, 3.99) == pytest.approx(two, rel=1e-14)
        assert M.bulk_solids_fraction(edges, phi, v, 4.0, upto=2) == pytest.approx(two)
        # a surface inside the first bin leaves no bulk region
        assert M.bulk_solids_fraction(edges, phi, v, 1.7) is None
        assert M.bulk_solids_fraction(edges, phi, v, 9.0, upto=0) is None


def test_reanalysing_a_stored_run_gives_what_the_analysis_gives():
    from dataclasses import replace

    from hopperflow.dem.result import REANALYSED, reanalyse_bulk

    res = analyse(synthetic_run(fill=_surface_at(8.7)), {"lammps": "test"})
    p, n = res.inputs, len(res.profiles["r_over_r0"])
    # the old rule: every reported bin, the partly empty top one too
    edges = p.r0 + np.arange(n + 1) * p.particle_diameter
    v = M.sector_volume(edges, p.sector_fraction * p.alpha)
    old_phi = float(np.sum(res.profiles["phi"] * v) / np.sum(v))
    assert old_phi < 0.58 * 0.99
    old = replace(res, phi_bulk=old_phi, bulk_density=old_phi * p.density, C=1.0, C_err=1.0,
                  C_no_annulus=1.0)  # fmt: skip
    new = reanalyse_bulk(old)
    for k in ("phi_bulk", "bulk_density", "C", "C_err", "C_no_annulus"):
        assert getattr(new, k) == pytest.approx(getattr(res, k), rel=1e-12), k
    assert new.notes[-1].startswith(REANALYSED) and f"{old_phi:.6g}" in new.notes[-1]
    assert reanalyse_bulk(new) is None  # once only
    assert reanalyse_bulk(res) is None  # nothing to change: the same bins


def test_a_run_directory_reloads_to_the_same_result(tmp_path):
    res = analyse(synthetic_run(), {"lammps": "test"})
    save(res, tmp_path / "run")
    back = load(tmp_path / "run")
    assert back == res
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        "hopperflow.json",
        "profiles.csv",
        "result.json",
        "timeseries.csv",
    ]
    data = json.loads((tmp_path / "run" / "result.json").read_text())
    for key in ("inputs", "W", "W_err", "C", "steady_window_s", "profiles", "protocol", "timings"):
        assert key in data
    assert data["protocol"] == "rain" and data["versions"] == {"lammps": "test"}


def test_an_incomplete_run_is_kept_and_marked(tmp_path):
    raw = synthetic_run(complete=False)
    raw.t, raw.discharged, raw.discharged_mass = (
        raw.t[:2],
        raw.discharged[:2],
        raw.discharged_mass[:2],
    )
    raw.in_hopper, raw.kinetic_energy = raw.in_hopper[:2], raw.kinetic_energy[:2]
    raw.total_mass = raw.total_mass[:2]
    res = analyse(raw, {})
    assert res.W is None and not res.complete and "lost atoms" in res.status
    save(res, tmp_path / "run")
    assert load(tmp_path / "run").complete is False


def test_a_failed_write_leaves_nothing(tmp_path, monkeypatch):
    from hopperflow.dem import rundir as R

    res = analyse(synthetic_run(), {})

    def boom(columns):
        raise OSError("disk full")

    monkeypatch.setattr(R, "csv_text", boom)
    with pytest.raises(OSError):
        save(res, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


def test_a_directory_with_other_inputs_is_refused_before_simulating(tmp_path):
    from hopperflow import dem

    res = analyse(synthetic_run(), {})
    save(res, tmp_path / "run")
    other = DEMInputs(**{**BASE, "mu": 0.5}, time=0.4)
    with pytest.raises(InputError, match=r"different inputs .*mu"):
        dem.run(other, tmp_path / "run")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("x")
    with pytest.raises(InputError, match="not a hopperflow dem-run result"):
        dem.run(other, tmp_path / "junk")
    assert (tmp_path / "junk" / "x.txt").read_text() == "x"


def test_the_same_inputs_reuse_the_run(tmp_path):
    from hopperflow import dem

    res = analyse(synthetic_run(), {})
    save(res, tmp_path / "run")
    assert dem.run(res.inputs, tmp_path / "run") == res  # no simulation: LAMMPS not needed


def test_compare_and_its_command_on_a_synthetic_run(tmp_path, capsys):
    res = analyse(synthetic_run(), {})
    save(res, tmp_path / "run")
    code = main(
        ["dem", "compare", str(tmp_path / "run"), "--out", str(tmp_path / "c.png"), "--json"]
    )
    out = capsys.readouterr().out
    assert code == 0 and (tmp_path / "c.png").stat().st_size > 10_000
    row = json.loads(out)["runs"][0]
    assert row["r1_hat"] == pytest.approx(res.r1_hat)
    assert {"nsd", "no-nsd", "hgt"} <= set(row["C_models"])
    assert any(k.startswith("rough-nsd") for k in row["C_models"])  # wall friction 0.3


# ------------------------------------------------------------------ the extra stays optional
def test_nothing_outside_the_engine_imports_lammps():
    code = (
        "import sys, hopperflow, hopperflow.cli, hopperflow.dem, hopperflow.dem.measure, "
        "hopperflow.dem.result, hopperflow.dem.compare, hopperflow.dem.simulation, "
        "hopperflow.compare; print('lammps' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from pathlib import Path

    import hopperflow

    root = Path(hopperflow.__file__).parent
    statement = re.compile(r"^\s*(import lammps\b|from lammps\b)", re.MULTILINE)
    importers = sorted(
        str(p.relative_to(root))
        for p in root.rglob("*.py")
        if statement.search(p.read_text(encoding="utf-8"))
    )
    assert importers == ["dem/_engine.py"]


def test_missing_extra_is_one_line_naming_it(capsys, tmp_path):
    from hopperflow.dem import available

    if available():
        pytest.skip("the dem extra is installed here")
    code = main(["dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
                 "--particle-diameter", "0.004", "--out", str(tmp_path / "r")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and 'pip install "hopperflow[dem]"' in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_compare_and_rough_chart_take_dem_runs(tmp_path, capsys):
    res = analyse(synthetic_run(), {})
    save(res, tmp_path / "run")
    argv = ["compare", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032"]
    argv += ["--particle-diameter", "0.004", "--particle-density", "2500", "--json"]
    assert main([*argv, "--dem", str(tmp_path / "run"), "--out", str(tmp_path / "cmp")]) == 0
    dem_row = json.loads(capsys.readouterr().out)["theories"]["dem"]
    assert dem_row["W"] == pytest.approx(res.W)
    assert dem_row["C"] == pytest.approx(res.C)  # the same k = 1.5 and measured rho_b
    assert dem_row["C_err"] == pytest.approx(res.C_err)
    assert any("--r1" in n for n in dem_row["notes"])  # the run's r1 is not 10
    other = [*argv[:2], "0.5", *argv[3:]]
    assert main([*other, "--dem", str(tmp_path / "run")]) == 2
    assert "another hopper or material" in capsys.readouterr().err
    out = tmp_path / "chart"
    code = main(["rough-chart", "--points", "3", "--format", "png", "--out", str(out),
                 "--dem", str(tmp_path / "run")])  # fmt: skip
    assert code == 0 and (out / "rough_C.png").is_file()
    assert main(["rough-chart", "--mu", "0.5", "--dem", str(tmp_path / "run")]) == 2


def test_inputs_from_a_geometry_object():
    from hopperflow.geometry import Cone, Wedge

    p = DEMInputs.for_geometry(Wedge(25), mu=0.3, outlet=0.024, particle_diameter=0.004)
    assert (p.geometry, p.alpha_deg) == ("wedge", 25.0)
    assert DEMInputs(**{**BASE, "geometry": Cone(30)}).geometry == "cone"
    with pytest.raises(InputError, match="contradicts"):
        DEMInputs(**{**BASE, "geometry": Cone(40)})
