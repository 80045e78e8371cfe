import dataclasses
import math

import numpy as np
import pytest

import hopperflow as hf
from hopperflow import Cone, InputError, Wedge
from hopperflow.geometry import resolve


def test_geometry_objects_are_frozen_values():
    c, w = Cone(30.0), Wedge(25.0, length=2.0)
    assert (c.m, w.m) == (2, 1)
    assert c == Cone(30) and hash(c) == hash(Cone(30.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.half_angle_deg = 40.0
    assert w.length == 2.0 and w.extent == 2.0 and c.extent == 1.0


@pytest.mark.parametrize("bad", [0.0, 90.0, -5.0, 120.0, float("nan"), "30", [10, 20]])
@pytest.mark.parametrize("cls", [Cone, Wedge])
def test_half_angle_is_validated(cls, bad):
    with pytest.raises(InputError, match="half-angle"):
        cls(bad)


def test_wedge_length_is_validated():
    with pytest.raises(InputError, match="length"):
        Wedge(30.0, length=0.0)
    with pytest.raises(InputError, match="slot length"):
        Wedge(30.0).extent


def test_flux_factors_and_arch_radius():
    a = math.radians(30.0)
    assert Cone(30).flux_factor() == pytest.approx(2 * math.pi * (1 - math.cos(a)), rel=1e-15)
    assert Wedge(30).flux_factor() == pytest.approx(2 * a, rel=1e-15)
    # small angles: no cancellation (1 - cos a would give 0 at 1e-9 deg)
    tiny = math.radians(1e-9)
    assert Cone(1e-9).flux_factor() == pytest.approx(math.pi * tiny**2, rel=1e-12)
    for g in (Cone(30), Wedge(30)):
        assert g.arch_radius(0.1) == pytest.approx(0.1)  # 2 sin 30 = 1


def test_beverloo_forms_of_the_wedge():
    # Beverloo slot form W = C rho sqrt(g) L B^1.5 with W/L = 2 alpha rho V_hat sqrt(g r0^3):
    # exact C = 2 alpha V_hat / (2 sin alpha)^1.5; small angles C = V_hat / sqrt(2 sin alpha)
    V = 2.53
    for deg in (10.0, 30.0, 45.0):
        a = math.radians(deg)
        w = Wedge(deg)
        assert w.beverloo_coefficient(V, "exact") == pytest.approx(
            2 * a * V / (2 * math.sin(a)) ** 1.5, rel=1e-15
        )
        assert w.beverloo_coefficient(V, "small-angle") == pytest.approx(
            V / math.sqrt(2 * math.sin(a)), rel=1e-15
        )
    assert Wedge(30).beverloo_coefficient(V, "small-angle") == pytest.approx(V, rel=1e-15)
    # the two forms agree as alpha -> 0
    w = Wedge(0.01)
    assert w.beverloo_coefficient(V, "exact") == pytest.approx(
        w.beverloo_coefficient(V, "small-angle"), rel=1e-8
    )


def test_wedge_discharge_rate_closed_form_and_beverloo_consistency():
    V, rho, phi, B, L, deg, g = 2.5, 2500.0, 0.6, 0.05, 0.8, 20.0, 9.81
    a = math.radians(deg)
    r0 = B / (2 * math.sin(a))
    per_length = 2 * a * rho * phi * V * math.sqrt(g * r0**3)
    w = Wedge(deg, length=L)
    W = hf.discharge_rate(V, rho, phi, g=g, geometry=w, outlet_width=B)
    assert W == pytest.approx(per_length * L, rel=1e-14)
    W1 = hf.discharge_rate(V, rho, phi, g=g, geometry=Wedge(deg), outlet_width=B, per_length=True)
    assert W1 == pytest.approx(per_length, rel=1e-14)
    C = hf.beverloo_coefficient(V, geometry=w, form="exact")
    W_bev = hf.beverloo_rate(rho, phi, C=C, g=g, geometry=w, outlet_width=B)
    assert W_bev == pytest.approx(W, rel=1e-14)
    # W scales as B^(3/2) for a slot, as D^(5/2) for a cone
    assert hf.discharge_rate(V, rho, phi, g=g, geometry=w, outlet_width=4 * B) == pytest.approx(
        8 * W
    )


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: hf.discharge_rate(1.5, 2500, 0.6, 0.1, geometry=Wedge(30, length=1)), "wedge"),
        (
            lambda: hf.discharge_rate(1.5, 2500, 0.6, geometry=Cone(30), outlet_width=0.1),
            "outlet width does not apply to a cone",
        ),
        (lambda: hf.discharge_rate(1.5, 2500, 0.6, geometry=Wedge(30)), "needs its outlet width"),
        (
            lambda: hf.discharge_rate(1.5, 2500, 0.6, geometry=Wedge(30), outlet_width=0.1),
            "slot length",
        ),
        (
            lambda: hf.discharge_rate(1.5, 2500, 0.6, 0.1, geometry=Cone(30), per_length=True),
            "per_length applies to a wedge",
        ),
        (lambda: hf.beverloo_coefficient(1.5, 40.0, geometry=Cone(30)), "contradicts"),
        (lambda: hf.flow_rate(0.3, geometry="slot"), "unknown geometry 'slot'"),
        (lambda: hf.flow_rate(0.3, geometry=3), "geometry must be"),
    ],
)
def test_bad_geometry_input(call, needle):
    with pytest.raises(InputError, match=needle):
        call()


def test_resolve_defaults_to_the_30_degree_cone():
    assert resolve() == Cone(30.0)
    assert resolve("wedge", 20.0) == Wedge(20.0)
    assert resolve(None, 45.0) == Cone(45.0)


def test_bulk_friction_inverts_the_stress_ratio():
    K = np.linspace(1.0, 5.0, 9)
    mb = Cone().bulk_friction(K)
    assert np.allclose((1 + mb / 3) / (1 - 2 * mb / 3), K, rtol=1e-14)
    s = Wedge().bulk_friction(K)  # sin(delta) of K = (1 + sin d)/(1 - sin d)
    assert np.allclose((1 + s) / (1 - s), K, rtol=1e-14)
