import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hopperflow as hf
from hopperflow import InputError, SolverError
from hopperflow.radial import SQRT3
from reference import V_hat_shooting, fabric_numerical, sigma_shooting


# ---------------------------------------------------------------- eigenvalue V_hat
@pytest.mark.parametrize("model", ["nsd", "no-nsd"])
@pytest.mark.parametrize("mu", [0.0, 0.1, 0.3, 0.65, 1.0])
@pytest.mark.parametrize("r1", [1.5, 3.0, 10.0, 35.0, 100.0])
def test_V_hat_against_independent_shooting(model, mu, r1):
    # reference: DOP853 (rtol 1e-13) on the fabric + momentum ODEs as written in spec §2,
    # V^2 from two shots; no closed form or quadrature of hopperflow involved
    ref = V_hat_shooting(mu, r1, nsd=(model == "nsd"))
    assert hf.flow_rate(mu, model, r1=r1) == pytest.approx(ref, rel=1e-9)
    assert hf.solve(mu, model, r1=r1).V_hat == pytest.approx(ref, rel=1e-9)


def test_flow_rate_broadcasts_without_loss():
    mu = np.linspace(0, 1, 6)
    r1 = np.array([[1.5], [10.0], [80.0]])
    V = hf.flow_rate(mu, "nsd", r1=r1)
    assert V.shape == (3, 6)
    loop = np.array([[hf.flow_rate(m, "nsd", r1=float(x)) for m in mu] for x in r1[:, 0]])
    # the one-case path uses math, the array path numpy: equal to rounding
    assert np.allclose(V, loop, rtol=1e-14, atol=0)


def test_large_r1_stays_accurate():
    # the relaxed part of the domain is integrated exactly, so r1 = 1e4 is as good
    ref = V_hat_shooting(0.3, 1e4, nsd=True)
    assert hf.flow_rate(0.3, "nsd", r1=1e4) == pytest.approx(ref, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(mu=st.floats(0, 1), r1=st.floats(1.01, 1e5), model=st.sampled_from(["nsd", "no-nsd"]))
def test_flow_rate_is_finite_and_positive(mu, r1, model):
    V = hf.flow_rate(mu, model, r1=r1)
    assert np.isfinite(V) and V > 0


# ----------------------------------------------------------------------- fabric
@pytest.mark.parametrize("r1", [1.2, 10.0, 50.0])
def test_closed_form_fabric_against_numerical_integration(r1):
    r = np.linspace(1, r1, 200)
    assert np.allclose(hf.fabric_profile(r, r1), fabric_numerical(r, r1), rtol=0, atol=1e-12)


def test_fabric_tends_to_the_stable_root():
    # dA/dln r = -(2c1 + sqrt3 c2 A + 3 c3 A^2): stable root (3c3 A^2 + sqrt3 c2 A + 2c1 = 0)
    p = hf.sun_sundaresan_parameters(0.3)
    a, b, c = 3 * p.c3, SQRT3 * p.c2, 2 * p.c1
    q = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert hf.fabric_profile(1.0, 100.0) == pytest.approx(q, rel=1e-14)
    assert hf.fabric_profile(10.0, 10.0) == 0.0


def test_linear_fabric_and_fixed_point_limits():
    # c3 = 0: dA/ds = sqrt3 c2 A + 2 c1, so A = q (1 - exp(sqrt3 c2 s)), q = -2c1/(sqrt3 c2)
    p = hf.sun_sundaresan_parameters(0.3, c3=0.0)
    r = np.array([1.0, 2.0, 5.0])
    q = -2 * p.c1 / (SQRT3 * p.c2)
    expected = q * (1 - np.exp(SQRT3 * p.c2 * np.log(5.0 / r)))
    assert np.allclose(hf.fabric_profile(r, 5.0, params=p), expected, rtol=1e-13)
    # c1 = 0: A = 0 is a fixed point, the fabric stays isotropic and K is constant
    sol = hf.solve(0.3, "nsd", params={"c1": 0.0})
    assert np.all(sol.A_rr == 0) and sol.K_bottom == pytest.approx(sol.K_top)
    assert sol.V_hat == pytest.approx(hf.hgt_flow_rate(sol.K_top, 10.0), rel=1e-12)


# ---------------------------------------------------------- stress and profiles
def test_sigma_meets_both_boundary_conditions():
    for model in hf.MODELS:
        sol = hf.solve(0.3, model)
        assert sol.sigma_rr[0] == 0.0
        assert sol.sigma_rr[-1] == 0.0
        assert np.all(sol.sigma_rr[1:-1] > 0)


def test_V_hat_independent_of_phi_and_sigma_proportional():
    a = hf.solve(0.3, "nsd", phi=0.3)
    b = hf.solve(0.3, "nsd", phi=0.6)
    assert a.V_hat == b.V_hat
    assert np.allclose(b.sigma_rr, 2 * a.sigma_rr, rtol=1e-13, atol=0)
    assert hf.solve(0.3).phi == pytest.approx(hf.sun_sundaresan_parameters(0.3).phi_c)


def test_sigma_profile_solves_the_momentum_equation():
    # spectral check of d sigma/dr = 2 phi V^2 / r^5 + 2 (K-1) sigma / r - phi on a fine grid
    sol = hf.solve(0.3, "nsd", n=4001)
    r, s = sol.r, sol.sigma_rr
    lhs = np.gradient(s, r, edge_order=2)
    rhs = 2 * sol.phi * sol.V_hat**2 / r**5 + 2 * (sol.K - 1) * s / r - sol.phi
    assert np.max(np.abs(lhs - rhs)[2:-2]) < 1e-4


@pytest.mark.parametrize("model", ["nsd", "no-nsd"])
@pytest.mark.parametrize("mu", [0.0, 1.0])
@pytest.mark.parametrize(
    "r1, n", [(1.05, 3), (1.5, 5), (10.0, 3), (10.0, 401), (1e3, 11), (1e3, 401)]
)
def test_sigma_profile_against_independent_integration(model, mu, r1, n):
    # reference: DOP853 (rtol 1e-13) down from the free top with the shot V_hat. The
    # accuracy must not depend on the output grid: coarse cells are split, also inside
    # the fabric boundary layer below the top.
    sol = hf.solve(mu, model, r1=r1, n=n)
    ref = sigma_shooting(mu, r1, model == "nsd", sol.r, sol.phi)
    assert np.max(np.abs(sol.sigma_rr - ref)) <= 1e-11 * np.max(ref)


@pytest.mark.parametrize("n", [5, 401])
def test_large_K_stays_accurate(n):
    # c3 = 0 drives mu_b to 1.46 at the outlet, K = 41.6: G spans ~80 decades, so the
    # panels and cells must follow the integrands' growth rate, and sigma must be summed
    # without cancellation between the arch and the top
    over = {"c3": 0.0}
    sol = hf.solve(0.3, "nsd", params=over, n=n)
    assert sol.K_bottom > 40
    V = V_hat_shooting(0.3, 10.0, True, over)
    assert sol.V_hat == pytest.approx(V, rel=1e-9)
    assert hf.flow_rate(0.3, "nsd", params=over) == pytest.approx(V, rel=1e-9)
    ref = sigma_shooting(0.3, 10.0, True, sol.r, sol.phi, over)
    assert np.max(np.abs(sol.sigma_rr - ref)) <= 1e-11 * np.max(ref)


def _zero_or(lo, hi):
    # 0, or a magnitude the DOP853 reference can multiply without underflow
    return st.one_of(st.just(0.0), st.floats(lo, hi))


@settings(max_examples=30, deadline=None)
@given(
    c2=_zero_or(-6.0, -1e-6),
    c3=_zero_or(1e-6, 1000.0),
    b1=_zero_or(1e-6, 0.4),
    b2=_zero_or(-4.0, -1e-6),
    r1=st.floats(1.2, 200.0),
)
def test_V_hat_and_sigma_for_any_accepted_constants(c2, c3, b1, b2, r1):
    # whatever constants the solver accepts, it must stay accurate (or refuse them)
    over = {"c2": c2, "c3": c3, "b1": b1, "b2": b2}
    try:
        sol = hf.solve(0.3, "nsd", r1=r1, params=over, n=41)
    except InputError:
        return
    except SolverError as exc:  # only where K is so large that G underflows
        assert "underflows" in str(exc)
        assert hf.flow_rate(0.3, "nsd", r1=r1, params=over) > 0  # V_hat is still fine
        return
    assert sol.V_hat == pytest.approx(V_hat_shooting(0.3, r1, True, over), rel=1e-9)
    # (the shooting reference itself is good to ~1e-9 where V_hat is large and stiff)
    ref = sigma_shooting(0.3, r1, True, sol.r, sol.phi, over)
    # at the outlet (r = r0) the solver's sigma_rr is zero by construction, the reference's
    # is its own shooting error (its V_hat's error times the steep stress there: found
    # at 2e-8 of the largest stress at r1 = 183, V_hat = 804): compared inside only
    assert sol.r[0] == 1.0 and sol.sigma_rr[0] == 0.0
    assert np.max(np.abs(sol.sigma_rr[1:] - ref[1:])) <= 1e-8 * np.max(ref)


@pytest.mark.parametrize("c2", [0.0, -1e-300, -2.2e-311])
def test_fabric_without_relaxation_grows_linearly(c2):
    # c3 = 0 and c2 -> 0 leave dA/ds = 2 c1: A = 2 c1 ln(r1/r); the stable root runs off
    # to infinity, and nothing in the closed form may overflow on the way
    # (b1 = b2 = 0 keeps mu_b = -sqrt3 a3 A inside (-3, 3/2) for this large A)
    p = hf.sun_sundaresan_parameters(0.3, c2=c2, c3=0.0, b1=0.0, b2=0.0)
    if c2 == 0.0:
        with pytest.raises(InputError, match="no real fixed point"):
            hf.solve(0.3, params=p)
        return
    r = np.array([1.0, 1.5, 2.0])
    assert np.allclose(hf.fabric_profile(r, 2.0, params=p), 2 * p.c1 * np.log(2.0 / r), rtol=1e-14)
    sol = hf.solve(0.3, "nsd", r1=2.0, params=p, n=41)
    assert np.isfinite(sol.V_hat) and np.all(np.isfinite(sol.sigma_rr))
    assert sol.A_rr[0] == pytest.approx(2 * p.c1 * np.log(2.0), rel=1e-14)


def test_profile_relations():
    p = hf.sun_sundaresan_parameters(0.3)
    nsd = hf.solve(0.3, "nsd")
    no = hf.solve(0.3, "no-nsd")
    assert np.array_equal(nsd.A_rr, no.A_rr)  # the fabric does not see the stress model
    assert np.allclose(no.mu_b, SQRT3 * no.eta, rtol=1e-15)
    assert np.allclose(nsd.mu_b, SQRT3 * (nsd.eta - p.a3 * nsd.A_rr), rtol=1e-15)
    assert np.allclose(nsd.K, (1 + nsd.mu_b / 3) / (1 - 2 * nsd.mu_b / 3), rtol=1e-15)
    assert np.allclose(nsd.f, (nsd.K - 1) / (2 * np.sqrt(nsd.K)), rtol=1e-15)
    # at the stress-free top the fabric is isotropic: K from b1 alone
    mu_b = SQRT3 * p.b1
    assert nsd.K_top == pytest.approx((1 + mu_b / 3) / (1 - 2 * mu_b / 3), rel=1e-15)
    assert nsd.r[0] == 1.0 and nsd.r[-1] == 10.0
    with pytest.raises(ValueError):
        nsd.K[0] = 3.0  # results are read-only


def test_mean_K_is_the_arithmetic_mean_over_r():
    sol = hf.solve(0.3, "nsd", n=20001)
    direct = np.trapezoid(sol.K, sol.r) / (sol.r1 - 1)
    assert hf.mean_K(0.3) == pytest.approx(direct, rel=1e-8)
    hgt = hf.solve(0.3, "hgt")
    assert hgt.hgt_K == pytest.approx(hf.mean_K(0.3), rel=1e-15)
    assert hgt.A_rr is None and hgt.eta is None


def test_hgt_options():
    assert hf.solve(0.3, "hgt", hgt_K=2.0).V_hat == pytest.approx(hf.hgt_flow_rate(2.0, 10.0))
    assert hf.solve(0.3, "hgt", hgt_delta=30.0).hgt_K == pytest.approx(3.0)
    with pytest.raises(InputError, match="at most one"):
        hf.solve(0.3, "hgt", hgt_K=2.0, hgt_delta=30.0)
    with pytest.raises(InputError, match=r"applies to model .hgt. only"):
        hf.solve(0.3, "nsd", hgt_K=2.0)


# -------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mu": -0.1}, "mu"),
        ({"mu": np.nan}, "mu"),
        ({"mu": 0.3, "r1": 1.0}, "r1"),
        ({"mu": 0.3, "r1": 0.5}, "r1"),
        ({"mu": 0.3, "phi": 0.0}, "phi"),
        ({"mu": 0.3, "phi": 1.0}, "phi"),
        ({"mu": 0.3, "model": "mohr"}, "unknown model 'mohr'"),
        ({"mu": 0.3, "model": "hgt", "hgt_K": 0.99}, "must be >= 1"),
        ({"mu": 0.3, "model": "hgt", "hgt_delta": 95.0}, "delta"),
        ({"mu": 0.3, "params": {"b1": 0.9}}, "mu_b = 1.559 >= 3/2 at the top"),
        ({"mu": 0.3, "params": {"b2": -10.0}}, ">= 3/2 at the outlet"),
        ({"mu": 0.3, "params": {"c1": 0.52}}, "no real fixed point"),
        ({"mu": 0.3, "params": {"c1": 0.52, "c2": 25.0}}, "diverge"),
    ],
)
def test_bad_input_is_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        hf.solve(**kwargs)


def test_flow_rate_bad_input():
    with pytest.raises(InputError, match="r1"):
        hf.flow_rate(0.3, r1=np.array([2.0, 1.0]))
    with pytest.raises(InputError, match="one case"):
        hf.solve(np.array([0.1, 0.2]))


def test_V_hat_against_20_digit_mpmath():
    pytest.importorskip("mpmath")
    from reference import V_hat_mpmath

    # Taylor-series ODE solution at 20 digits: agreement to rounding, not just 1e-9
    assert hf.flow_rate(0.3, "nsd") == pytest.approx(V_hat_mpmath(0.3, 10.0, True), rel=1e-14)


@pytest.mark.parametrize("r1", [1.5, 10.0, 1e3, 1e6])
@pytest.mark.parametrize("n", [5, 401])
def test_sigma_profile_exact_for_constant_K_on_any_grid(r1, n):
    # c1 = 0 keeps the fabric isotropic, so K is constant and HGT's closed form is exact
    sol = hf.solve(0.3, "nsd", r1=r1, n=n, params={"c1": 0.0})
    exact = hf.hgt_stress(sol.r, sol.K_top, r1, sol.phi)
    assert np.allclose(sol.sigma_rr, exact, rtol=0, atol=1e-13 * exact.max())


def test_r1_range_is_bounded():
    with pytest.raises(InputError, match=r"must lie in \(1, 1e\+06\]"):
        hf.flow_rate(0.3, r1=1e7)
