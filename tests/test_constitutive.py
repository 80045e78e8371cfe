import numpy as np
import pytest

import hopperflow as hf
from hopperflow import InputError
from hopperflow import constitutive as cm

P = hf.sun_sundaresan_parameters(0.3)
RNG = np.random.default_rng(7)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_fabric(rng, scale=0.05):
    X = rng.normal(size=(3, 3)) * scale
    return cm.deviator((X + X.T) / 2)


def rot(Q, X):
    return Q @ X @ Q.T


@pytest.mark.parametrize("seed", range(5))
def test_rotating_inputs_rotates_outputs(seed):
    rng = np.random.default_rng(seed)
    Q = random_rotation(rng)
    A, L = random_fabric(rng), rng.normal(size=(3, 3))
    D, _, _ = cm.rate_parts(L)
    for nsd in (True, False):
        assert np.allclose(
            cm.stress(2.0, rot(Q, A), rot(Q, D), P, nsd),
            rot(Q, cm.stress(2.0, A, D, P, nsd)),
            atol=1e-13,
        )
    assert np.allclose(
        cm.fabric_rate(rot(Q, A), rot(Q, L), P), rot(Q, cm.fabric_rate(A, L, P)), atol=1e-12
    )
    for scalar in (
        lambda A, L: cm.friction(A, cm.rate_parts(L)[0], P),
        lambda A, L: cm.coordination_rate(5.0, A, L, 0.6, P),
        lambda A, L: cm.pressure(5.0, A, P),
        lambda A, L: cm.tnorm(A, "full"),
    ):
        assert scalar(rot(Q, A), rot(Q, L)) == pytest.approx(scalar(A, L), rel=1e-12, abs=1e-14)


def test_stacks_equal_loops():
    A = np.stack([random_fabric(RNG) for _ in range(4)])
    L = RNG.normal(size=(4, 3, 3))
    D = cm.rate_parts(L)[0]
    stacked = cm.stress(np.arange(1.0, 5.0), A, D, P)
    for i in range(4):
        assert np.allclose(stacked[i], cm.stress(i + 1.0, A[i], D[i], P))
    assert cm.fabric_rate(A, L, P).shape == (4, 3, 3)


def test_rates_keep_A_symmetric_and_traceless():
    A, L = random_fabric(RNG), RNG.normal(size=(3, 3))
    dA = cm.fabric_rate(A, L, P)
    assert np.allclose(dA, dA.T, atol=1e-15) and abs(np.trace(dA)) < 1e-14


@pytest.mark.parametrize("A_rr", [0.0, -0.02, -0.0513])
@pytest.mark.parametrize("nsd", [True, False])
def test_radial_state_gives_the_radial_K(A_rr, nsd):
    D = np.diag([2.0, -1.0, -1.0]) * 0.37  # any rate: only S_hat matters
    A = A_rr * np.diag([1.0, -0.5, -0.5])
    sig = cm.stress(1.0, A, D, P, nsd)
    eta, mu_b, K = hf.stress_ratio(A_rr, P, nsd)
    assert sig[1, 1] / sig[0, 0] == pytest.approx(K, rel=1e-14)
    assert sig[0, 0] == pytest.approx(1 - 2 * mu_b / 3, rel=1e-14)
    assert cm.friction(A, D, P) == pytest.approx(eta, rel=1e-14)
    assert cm.principal_stress_ratio(sig) == pytest.approx(K, rel=1e-13)
    # the a4 term vanishes in this flow
    assert np.allclose(cm.stress(1.0, A, D, P.replace(a4=7.0)), cm.stress(1.0, A, D, P))


def test_radial_fabric_equation_is_the_tensor_one():
    # D = diag(2,-1,-1) V/r^3 along dt = -r^2 dr/V: dA_rr/dln r = -(2c1 + sqrt3 c2 A + 3c3 A^2)
    A_rr = -0.03
    A = A_rr * np.diag([1.0, -0.5, -0.5])
    dA_dt = cm.fabric_rate(A, np.diag([2.0, -1.0, -1.0]), P)  # V = r = 1
    dA_dlnr = -dA_dt[0, 0]  # dt = -dr for V = r = 1
    expected = -(2 * P.c1 + np.sqrt(3) * P.c2 * A_rr + 3 * P.c3 * A_rr**2)
    assert dA_dlnr == pytest.approx(expected, rel=1e-14)


def test_chi_is_the_coaxial_fixed_point():
    # in irrotational flow with A coaxial with S, A:S_hat = chi makes the fabric steady
    D = np.diag([1.0, -1.0, 0.0])
    Sh = cm.S_hat(D)
    A = P.chi / 2 * Sh  # A:S_hat = chi * (S_hat:S_hat)/2 = chi
    assert cm.ddot(A, Sh) == pytest.approx(P.chi)
    assert np.allclose(cm.fabric_rate(A, D, P), 0, atol=1e-14)
    # ... and then dZ/dt vanishes at Z = f(phi) for isochoric flow
    Zs = cm.coordination_target(0.6, P)
    assert cm.coordination_rate(Zs, A, D, 0.6, P) == pytest.approx(0, abs=1e-14)


def test_pressure_law_and_unjammed_state():
    A = np.zeros((3, 3))
    Z = P.Zc + 0.4
    assert cm.pressure(Z, A, P, stiffness=1e5, diameter=1e-3) == pytest.approx(1e8 * P.a1 * 0.4**2)
    assert cm.pressure(P.Zc, A, P) == 0.0 and cm.pressure(P.Zc - 1, A, P) == 0.0
    # |A| beyond a1/|a2| = 0.073 switches the amplitude off: zero pressure, not negative
    big = np.diag([0.1, -0.05, -0.05]) * 1.0
    assert P.a1 + P.a2 * cm.tnorm(big) < 0 and cm.pressure(Z, big, P) == 0.0
    with pytest.raises(InputError, match="stiffness"):
        cm.pressure(Z, A, P, stiffness=0.0)


def test_norms_and_bad_input():
    X = np.diag([1.0, -1.0, 0.0])
    assert cm.tnorm(X) == pytest.approx(1.0) and cm.tnorm(X, "full") == pytest.approx(np.sqrt(2))
    with pytest.raises(InputError, match="unknown norm"):
        cm.tnorm(X, "max")
    with pytest.raises(InputError, match="strain rate D is zero"):
        cm.stress(1.0, np.zeros((3, 3)), np.zeros((3, 3)), P)


D_RADIAL = np.diag([2.0, -1.0, -1.0])
BAD_TENSORS = [
    (np.full((3, 3), np.nan), "must be finite"),
    (np.diag([np.inf, 0.0, 0.0]), "must be finite"),
    (np.zeros((2, 2)), r"shape \(2, 2\)"),
    ("A", "3x3 tensor"),
    ([[1, 2], [3]], "3x3 tensor"),
]


@pytest.mark.parametrize("bad, match", BAD_TENSORS)
def test_every_tensor_input_is_checked(bad, match):
    # NaN or inf must never pass through silently: every public function says what is wrong
    A, L = np.zeros((3, 3)), D_RADIAL
    calls = [
        lambda: cm.stress(1.0, bad, D_RADIAL, P),
        lambda: cm.stress(1.0, A, bad, P),
        lambda: cm.friction(bad, D_RADIAL, P),
        lambda: cm.fabric_rate(bad, L, P),
        lambda: cm.fabric_rate(A, bad, P),
        lambda: cm.coordination_rate(5.0, bad, L, 0.6, P),
        lambda: cm.volume_fraction_rate(0.6, bad),
        lambda: cm.pressure(5.0, bad, P),
        lambda: cm.tnorm(bad),
        lambda: cm.deviator(bad),
        lambda: cm.bulk_friction(bad),
        lambda: cm.principal_stress_ratio(bad),
    ]
    for call in calls:
        with pytest.raises(InputError, match=match):
            call()


def test_scalar_inputs_and_undefined_outputs_are_refused():
    A = np.zeros((3, 3))
    with pytest.raises(InputError, match="pressure p"):
        cm.stress(np.nan, A, D_RADIAL, P)
    with pytest.raises(InputError, match="coordination number Z"):
        cm.coordination_rate(np.inf, A, D_RADIAL, 0.6, P)
    with pytest.raises(InputError, match="volume fraction phi"):
        cm.volume_fraction_rate(np.nan, D_RADIAL)
    with pytest.raises(InputError, match="mean stress"):
        cm.bulk_friction(np.diag([1.0, -1.0, 0.0]))
    with pytest.raises(InputError, match="zero principal stress"):
        cm.principal_stress_ratio(np.diag([1.0, 2.0, 0.0]))


def test_coordination_target_below_phi_c():
    assert cm.coordination_target(P.phi_c - 0.1, P) == P.Zc
    assert cm.coordination_target(P.phi_c + 0.01, P) == pytest.approx(P.Zc + 7.5 * 0.1)
