import numpy as np
import pytest

from hopperflow import InputError, K_from_friction_angle, hgt_flow_rate, hgt_stress
from reference import hgt_numerical


@pytest.mark.parametrize("K", [1.0, 1.3, 1.5, 1.778, 2.5, 4.0])
@pytest.mark.parametrize("r1", [1.5, 10.0, 60.0])
def test_closed_form_against_numerical_shooting(K, r1):
    V_num, sig_num = hgt_numerical(K, r1, phi=0.6)
    assert hgt_flow_rate(K, r1) == pytest.approx(V_num, rel=1e-10)
    r = np.linspace(1, r1, 50)
    sig = hgt_stress(r, K, r1, 0.6)
    assert np.allclose(sig, sig_num(r)[0], rtol=1e-8, atol=1e-10 * sig.max())


def test_K_three_halves_is_the_continuous_limit():
    # spec §2: special case K = 3/2, V^2 = (5/2) ln r1 / (1 - r1^-5)
    r1 = 10.0
    exact = np.sqrt(2.5 * np.log(r1) / (1 - r1**-5))
    assert hgt_flow_rate(1.5, r1) == pytest.approx(exact, rel=1e-15)
    for dK in (1e-6, 1e-9, 1e-12):
        assert hgt_flow_rate(1.5 + dK, r1) == pytest.approx(exact, rel=5 * dK)
        assert hgt_flow_rate(1.5 - dK, r1) == pytest.approx(exact, rel=5 * dK)
    sig = hgt_stress(np.linspace(1, r1, 9), 1.5, r1, 0.5)
    assert np.all(np.isfinite(sig)) and sig[0] == 0 and abs(sig[-1]) < 1e-12


def test_stress_boundary_conditions_and_phi_scaling():
    r = np.linspace(1, 10, 101)
    s1 = hgt_stress(r, 1.8, 10.0, 0.3)
    s2 = hgt_stress(r, 1.8, 10.0, 0.6)
    assert s1[0] == 0 and s1[-1] == 0 and np.all(s1[1:-1] > 0)
    assert np.allclose(s2, 2 * s1, rtol=1e-14)


def test_no_friction_limit_is_free_fall():
    # K = 1 (isotropic): V^2 = 2 (r1^1 - 1)/(1 - r1^-4); flow rate grows with r1
    r1 = 4.0
    assert hgt_flow_rate(1.0, r1) == pytest.approx(np.sqrt(2 * (r1 - 1) / (1 - r1**-4)))


def test_mohr_coulomb_K():
    assert K_from_friction_angle(0.0) == 1.0
    assert K_from_friction_angle(30.0) == pytest.approx(3.0)
    with pytest.raises(InputError, match=r"\[0, 90\)"):
        K_from_friction_angle(90.0)
    with pytest.raises(InputError, match="delta"):
        K_from_friction_angle(-1.0)


@pytest.mark.parametrize(
    "K, r1, match", [(0.9, 10, "must be >= 1"), (1.5, 1.0, "r1"), (np.nan, 10, "finite")]
)
def test_bad_input(K, r1, match):
    with pytest.raises(InputError, match=match):
        hgt_flow_rate(K, r1)
