import numpy as np
import pytest

import hopperflow as hf
from hopperflow import InputError


def test_paper_beverloo_coefficient():
    # spec §3: C (small-angle form) >= 1.22 from V_hat = 1.550 at alpha = 30 deg
    assert round(hf.beverloo_coefficient(1.550, 30.0, "small-angle"), 2) == 1.22


def test_forms_agree_for_small_angles():
    # 1 - cos a = sin^2 a / (1 + cos a): the exact form is the small-angle one times
    # 2 / (1 + cos a) = 1 + a^2/4 + O(a^4)
    V = 1.7
    for a in (0.5, 1.0, 2.0, 30.0):
        small = hf.beverloo_coefficient(V, a, "small-angle")
        exact = hf.beverloo_coefficient(V, a, "exact")
        assert exact / small == pytest.approx(2 / (1 + np.cos(np.radians(a))), rel=1e-14)
        if a <= 2:
            assert exact / small - 1 == pytest.approx(np.radians(a) ** 2 / 4, rel=1e-3)


def test_W_closed_form_and_consistency_with_C():
    V, rho, phi, D, a = 1.8, 2500.0, 0.6, 0.1, 30.0
    r0 = D / (2 * np.sin(np.radians(a)))
    W = hf.discharge_rate(V, rho, phi, D, a, g=9.81)
    assert W == pytest.approx(
        2 * np.pi * rho * phi * (1 - np.cos(np.radians(a))) * V * np.sqrt(9.81 * r0**5), rel=1e-14
    )
    # exact-geometry C reproduces W through Beverloo's form without the annulus
    C = hf.beverloo_coefficient(V, a, "exact")
    assert hf.beverloo_rate(rho, phi, D, C=C, g=9.81) == pytest.approx(W, rel=1e-14)
    assert hf.arch_radius(D, a) == pytest.approx(r0)


def test_scaling_laws():
    # W ~ D^(5/2), ~ rho, ~ sqrt(g)
    base = hf.discharge_rate(1.5, 1000.0, 0.6, 0.05, 20.0)
    assert hf.discharge_rate(1.5, 1000.0, 0.6, 0.2, 20.0) == pytest.approx(base * 4**2.5)
    assert hf.discharge_rate(1.5, 3000.0, 0.6, 0.05, 20.0) == pytest.approx(3 * base)
    assert hf.discharge_rate(1.5, 1000.0, 0.6, 0.05, 20.0, g=4 * 9.80665) == pytest.approx(2 * base)


def test_beverloo_empty_annulus():
    W0 = hf.beverloo_rate(2500.0, 0.6, 0.1)
    W1 = hf.beverloo_rate(2500.0, 0.6, 0.1, particle_diameter=0.002, k=1.5)
    assert W1 == pytest.approx(W0 * (0.097 / 0.1) ** 2.5)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: hf.discharge_rate(1.5, 2500, 0.6, 0.1, 0.0), "half-angle"),
        (lambda: hf.discharge_rate(1.5, 2500, 0.6, 0.1, 90.0), "half-angle"),
        (lambda: hf.discharge_rate(1.5, -2500, 0.6, 0.1, 30.0), "density"),
        (lambda: hf.discharge_rate(1.5, 2500, 0.6, 0.0, 30.0), "outlet diameter"),
        (lambda: hf.discharge_rate(1.5, 2500, 1.2, 0.1, 30.0), "phi"),
        (lambda: hf.beverloo_coefficient(1.5, 30.0, "approx"), "unknown Beverloo form"),
        (lambda: hf.beverloo_rate(2500, 0.6, 0.1, particle_diameter=-1e-3), "particle diameter"),
        (lambda: hf.beverloo_rate(2500, 0.6, 0.01, particle_diameter=0.01), "exceed"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(InputError, match=match):
        call()
