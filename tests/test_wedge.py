"""The wedge (plane-flow) hopper: the radial solution of every model against independent
solutions of the full tensor model, its closed forms and its limits."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hopperflow as hf
from hopperflow import UnboundedFlowWarning, Wedge, point
from hopperflow.radial import radial_stress
from reference import V_hat_tensor_shooting

WEDGE = Wedge(30.0)


@pytest.mark.parametrize("model", ["nsd", "no-nsd"])
@pytest.mark.parametrize("mu", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("r1", [1.5, 10.0, 60.0])
def test_wedge_V_hat_against_full_tensor_shooting(model, mu, r1):
    # reference: the 3x3 fabric integrated with the general Jaumann law under the wedge's
    # velocity gradient, the stress from the general formula, V from two shots
    ref = V_hat_tensor_shooting(mu, r1, model == "nsd", WEDGE)
    assert hf.flow_rate(mu, model, r1=r1, geometry=WEDGE) == pytest.approx(ref, rel=1e-9)
    assert hf.solve(mu, model, r1=r1, geometry=WEDGE).V_hat == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("geometry", [hf.Cone(30.0), WEDGE])
def test_anisotropic_top_fabric_against_full_tensor_shooting(geometry):
    top = [0.02, -0.05, 0.03]  # A_rr, A_thth, A_33: traceless, not proportional to S_hat
    ref = V_hat_tensor_shooting(0.3, 10.0, True, geometry, top_fabric=top)
    sol = hf.solve(0.3, geometry=geometry, top_fabric=top)
    assert sol.V_hat == pytest.approx(ref, rel=1e-9)
    assert sol.A_33[-1] == pytest.approx(0.03, abs=1e-12)  # the given top, kept
    if geometry.m == 1:  # A_zz relaxes away in a wedge (stays 0 from an isotropic top)
        assert abs(sol.A_33[0]) < 1e-6
    else:  # in a cone A_phph relaxes to the axisymmetric fixed point, -A_rr / 2
        assert sol.A_33[0] == pytest.approx(-sol.A_rr[0] / 2, rel=1e-4)


def test_isotropic_top_fabric_through_the_general_path_is_the_closed_form():
    closed = hf.solve(0.3, geometry=WEDGE)
    general = hf.solve(0.3, geometry=WEDGE, top_fabric=[0.0, 0.0, 0.0])
    assert general.V_hat == pytest.approx(closed.V_hat, rel=1e-11)
    assert np.allclose(general.K, closed.K, rtol=1e-9)
    assert np.allclose(general.Kz, closed.Kz, rtol=1e-9)
    assert np.max(np.abs(general.sigma_rr - closed.sigma_rr)) < 1e-9 * closed.sigma_max


def test_wedge_stress_ratios_are_the_plane_strain_forms():
    # sigma_rr = p(1 - eta + e), sigma_thth = p(1 + eta + e), sigma_zz = p(1 - 2e) with
    # eta = b1 + 2 b2 a and e = (2/3) a3 a, a = A_rr (the a4 term vanishes)
    sol = hf.solve(0.3, "nsd", geometry=WEDGE)
    P = sol.params
    a = sol.A_rr
    eta = P.b1 + 2 * P.b2 * a
    e = 2 / 3 * P.a3 * a
    assert np.allclose(sol.eta, eta, rtol=1e-14)
    assert np.allclose(sol.K, (1 + eta + e) / (1 - eta + e), rtol=1e-13)
    assert np.allclose(sol.Kz, (1 - 2 * e) / (1 - eta + e), rtol=1e-13)
    no = hf.solve(0.3, "no-nsd", geometry=WEDGE)
    eta0 = P.b1 + 2 * P.b2 * no.A_rr
    assert np.allclose(no.Kz, 1 / (1 - eta0), rtol=1e-13)  # sigma_zz = p without NSD


def test_wedge_fabric_closed_form_and_fixed_point():
    P = hf.sun_sundaresan_parameters(0.3)
    r = np.linspace(1.0, 10.0, 50)
    sol = solve_ivp(
        lambda x, y: [-(P.c1 + P.c2 * y[0] + 2 * P.c3 * y[0] ** 2) / x],
        (10.0, 1.0),
        [0.0],
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        dense_output=True,
    )
    A = hf.fabric_profile(r, 10.0, geometry=WEDGE)
    assert np.allclose(A, sol.sol(r)[0], rtol=1e-10, atol=1e-14)
    # the fixed point of any irrotational flow with fixed S_hat: A = (chi/2) S_hat
    assert hf.fabric_profile(1.0, 1e4, geometry=WEDGE) == pytest.approx(P.chi / 2, rel=1e-12)


def test_cone_out_of_plane_ratio_is_K():
    sol = hf.solve(0.3, "nsd")
    assert np.array_equal(sol.Kz, sol.K) or np.allclose(sol.Kz, sol.K, rtol=1e-14)
    assert sol.summary()["Kz_bottom"] == pytest.approx(sol.K_bottom, rel=1e-14)


def test_material_point_driver_reproduces_the_wedge_profiles():
    # plane-radial preset: unit rate of e_rr; along a wedge streamline r = r1 exp(-e_rr)
    r1 = 10.0
    res = point.simulate("plane-radial", np.log(r1), 0.3, n_out=60)
    r = r1 * np.exp(-res.strain)
    r[-1] = 1.0
    A = hf.fabric_profile(r, r1, geometry=WEDGE)
    st = radial_stress(A, res.params, True, WEDGE)
    assert np.max(np.abs(res.A[:, 0, 0] - A)) < 1e-9
    assert np.max(np.abs(res.sigma[:, 1, 1] / res.sigma[:, 0, 0] - st["K"])) < 1e-8
    assert np.max(np.abs(res.sigma[:, 2, 2] / res.sigma[:, 0, 0] - st["Kz"])) < 1e-8


def _momentum_residual(sol):
    """dsigma/dr - [m phi V^2 r^(-2m-1) + m (K - 1) sigma / r - phi] by finite differences."""
    m = sol.geometry.m
    r, s = sol.r, sol.sigma_rr
    ds = np.gradient(s, r, edge_order=2)
    rhs = m * sol.phi * sol.V_hat**2 * r ** (-2 * m - 1) + m * (sol.K - 1) * s / r - sol.phi
    return np.max(np.abs(ds - rhs)[2:-2]) / np.max(np.abs(rhs))


@pytest.mark.parametrize("model", ["nsd", "no-nsd", "hgt"])
def test_wedge_stress_profile_satisfies_the_momentum_balance(model):
    sol = hf.solve(0.3, model, geometry=WEDGE, n=4001)
    assert sol.sigma_rr[0] == 0.0 and abs(sol.sigma_rr[-1]) < 1e-12
    assert _momentum_residual(sol) < 1e-5  # the finite differences' own error


def _hgt_shooting(K, r1, m):
    def f(r, y, V):
        return [m * 0.6 * V * V / r ** (2 * m + 1) + m * (K - 1) * y[0] / r - 0.6]

    def end(V):
        out = solve_ivp(f, (r1, 1.0), [0.0], args=(V,), method="DOP853", rtol=1e-13, atol=1e-15)
        return out.y[0, -1]

    s0, s1 = end(0.0), end(1.0)
    return np.sqrt(-s0 / (s1 - s0))


@pytest.mark.parametrize("K", [1.2, 1.8, 2.0, 2.4, 4.0])
@pytest.mark.parametrize("r1", [3.0, 10.0, 100.0])
def test_wedge_hgt_closed_form(K, r1):
    V = hf.hgt_flow_rate(K, r1, WEDGE)
    assert V == pytest.approx(_hgt_shooting(K, r1, 1), rel=1e-9)
    if K != 2.0:
        L = np.log(r1)
        V2 = (1 + K) * (r1 ** (2 - K) - 1) / ((2 - K) * (1 - r1 ** (-1 - K)))
        assert V == pytest.approx(np.sqrt(V2), rel=1e-12)
    else:  # the K = 2 limit 3 ln r1 / (1 - r1^-3)
        L = np.log(r1)
        assert V == pytest.approx(np.sqrt(3 * L / (1 - r1**-3)), rel=1e-14)


def test_wedge_hgt_continuous_through_K_2():
    V = [hf.hgt_flow_rate(K, 10.0, WEDGE) for K in (2 - 1e-9, 2.0, 2 + 1e-9)]
    assert max(V) - min(V) < 1e-8


def test_K_below_two_makes_the_wedge_unbounded_and_warns():
    # below K = 2 the smooth wedge's walls cannot carry the weight: V grows with r1
    low = [hf.hgt_flow_rate(1.8, r1, WEDGE) for r1 in (10.0, 1e3, 1e5)]
    high = [hf.hgt_flow_rate(2.5, r1, WEDGE) for r1 in (10.0, 1e3, 1e5)]
    assert low[2] > 2 * low[0]
    assert high[2] == pytest.approx(np.sqrt(3.5 / 0.5), rel=1e-2)  # (K + 1)/(K - 2) as r1 -> inf
    with pytest.warns(UnboundedFlowWarning, match=r"K = 1\.8 < 2 .* smooth wedge"):
        hf.solve(0.3, "hgt", geometry=WEDGE, hgt_K=1.8)
    with pytest.warns(UnboundedFlowWarning, match="< 2"):
        hf.end_values([0.3], "hgt", geometry=WEDGE, hgt_K=1.9)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", UnboundedFlowWarning)
        hf.solve(0.3, "nsd", geometry=WEDGE)  # K_bottom = 2.10: no warning


def test_wedge_end_values_match_solve():
    ends = hf.end_values([0.1, 0.3, 1.0], "nsd", geometry=WEDGE)
    for i, mu in enumerate((0.1, 0.3, 1.0)):
        sol = hf.solve(mu, "nsd", geometry=WEDGE)
        for key in ("V_hat", "K_top", "K_bottom", "Kz_top", "Kz_bottom", "f_bottom"):
            assert ends[key][i] == pytest.approx(getattr(sol, key), rel=1e-12)


def test_wedge_summary_has_the_solve_contract_plus_Kz():
    s = hf.solve(0.3, "nsd", geometry=WEDGE).summary()
    keys = {"V_hat", "K_top", "K_bottom", "f_top", "f_bottom", "A_rr_bottom", "sigma_max"}
    assert keys | {"r_at_sigma_max", "Kz_top", "Kz_bottom"} <= set(s)
    h = hf.solve(0.3, "hgt", geometry=WEDGE).summary()
    assert h["Kz_top"] is None  # HGT says nothing about sigma_zz


def test_repr_is_a_short_summary():
    text = repr(hf.solve(0.3, geometry=WEDGE))
    assert len(text) < 200 and "wedge" in text and "V_hat=2.52997" in text
