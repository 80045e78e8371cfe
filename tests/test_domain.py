"""Hopper and Material: checked once, both forms of a quantity consistent, no physics."""

import math

import pytest

from hopperflow import Cone, Hopper, InputError, Material, Wedge
from hopperflow._names import given_as


def test_r1_and_the_fill_height_are_one_quantity_measured_at_the_wall():
    h = Hopper.cone(30.0, outlet_diameter=0.032, r1=10.0)
    r0 = 0.016 / math.sin(math.radians(30.0))
    # the flat top meets the wall at r1 r0 from the apex; the outlet rim is at r0
    assert h.r0 == pytest.approx(r0, rel=1e-15)
    assert h.fill_height == pytest.approx((10.0 - 1.0) * r0 * math.cos(math.radians(30.0)))
    assert h.r1_axis == pytest.approx(10.0 * math.cos(math.radians(30.0)), rel=1e-15)
    back = Hopper.cone(30.0, 0.032, fill_height=h.fill_height)
    assert back.r1 == pytest.approx(10.0, rel=1e-14)
    # the axis: the top crosses it (fill height + apex depth) above the apex
    assert back.r1_axis * r0 == pytest.approx(h.fill_height + h.apex_depth, rel=1e-14)
    # the same in a wedge (cylindrical radii)
    w = Hopper.wedge(20.0, 0.1, 1.0, fill_height=0.5)
    assert w.r1 == pytest.approx((0.5 + w.apex_depth) / (w.r0 * math.cos(math.radians(20))))


def test_both_forms_may_be_given_if_they_agree():
    h = Hopper.cone(30.0, 0.032, r1=10.0)
    assert Hopper.cone(30.0, 0.032, r1=10.0, fill_height=h.fill_height).r1 == 10.0
    with pytest.raises(InputError, match="disagree"):
        Hopper.cone(30.0, 0.032, r1=10.0, fill_height=0.1)
    assert Hopper(wall_friction_angle_deg=19.0).wall_friction == math.tan(math.radians(19.0))
    assert Hopper(wall_friction=0.3).wall_friction_angle_deg == pytest.approx(16.69924423)
    with pytest.raises(InputError, match="disagree"):
        Hopper(wall_friction=0.3, wall_friction_angle_deg=19.0)


def test_the_densities_give_each_other():
    m = Material(particle_density=2500.0, solids_fraction=0.6)
    assert m.bulk_density == 1500.0
    assert Material(bulk_density=1500.0, particle_density=2500.0).solids_fraction == 0.6
    assert Material(bulk_density=1500.0, solids_fraction=0.6).particle_density == 2500.0
    with pytest.raises(InputError, match="disagrees"):
        Material(particle_density=2500.0, solids_fraction=0.6, bulk_density=1400.0)
    with pytest.raises(InputError, match="not below"):
        Material(particle_density=1000.0, bulk_density=1500.0)
    # a change of one replaces what was computed from it
    assert m.replace(solids_fraction=0.5).bulk_density == 1250.0
    assert m.replace(bulk_density=1000.0).solids_fraction == pytest.approx(0.4)
    assert Material(bulk_density=900.0).replace(solids_fraction=0.6).bulk_density == 900.0


def test_the_slot_length_is_the_wedges_once():
    w = Hopper.wedge(30.0, 0.1, slot_length=2.0)
    assert w.geometry == Wedge(30.0, length=2.0) and w.slot_length == 2.0
    assert Hopper(Wedge(30.0, length=2.0), 0.1).slot_length == 2.0
    with pytest.raises(InputError, match="disagrees"):
        Hopper(Wedge(30.0, length=2.0), 0.1, slot_length=1.0)
    with pytest.raises(InputError, match="a cone has none"):
        Hopper.cone(30.0, 0.1, slot_length=1.0)
    assert w.replace(geometry=Cone(30.0)).slot_length is None
    assert w.replace(geometry=Wedge(20.0)).geometry.length == 2.0


def test_replace_keeps_r1_and_moves_the_fill_height():
    h = Hopper.cone(30.0, 0.032, r1=10.0)
    wider = h.replace(outlet=0.064)
    assert wider.r1 == 10.0 and wider.fill_height == pytest.approx(2 * h.fill_height)
    assert h.replace(fill_height=0.1).r1 < 10.0
    assert h.replace(wall_friction=0.2).wall_friction_angle_deg == pytest.approx(11.30993247)


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda: Hopper.cone(95.0, 0.032), "alpha (hopper half-angle) must lie in (0, 90)"),
        (lambda: Hopper.cone(30.0, -0.032), "outlet diameter must be > 0 m"),
        (lambda: Hopper.wedge(30.0, 0.0), "outlet width must be > 0 m"),
        (lambda: Hopper.cone(30.0, 0.032, r1=1.0), "r1 (top radius / arch radius) must lie in"),
        (lambda: Hopper.cone(30.0, 0.032, fill_height=1e9), "allowed: r1 in (1, 1e+06]"),
        (lambda: Hopper(wall_friction=-0.1), "tan(phi_w) (wall friction) must be >= 0"),
        (lambda: Hopper(wall_friction_angle_deg=90.0), "must lie in [0, 90) deg"),
        (lambda: Hopper(g=0.0), "gravity must be > 0"),
        (lambda: Hopper("sphere"), "unknown geometry 'sphere'"),
        (lambda: Hopper(wall_friction=True), "must be a number"),
        (lambda: Hopper(wall_friction=[0.1, 0.2]), "must be one number"),
        (lambda: Material(particle_diameter=0.0), "particle diameter must be > 0 m"),
        (lambda: Material(solids_fraction=1.0), "phi (solids volume fraction) must lie in (0, 1)"),
        (lambda: Material(particle_friction=-1.0), "mu (particle friction coefficient) must be"),
        (lambda: Material(internal_friction_angle_deg=90.0), "delta (effective angle"),
        (lambda: Material(particle_density=float("nan")), "finite"),
        (lambda: Material(beverloo_k=5.0), "Beverloo k must lie in [0, 5)"),
        (lambda: Material(flow_function=(1, 2)), "jenike.FlowFunction"),
    ],
)
def test_bad_input_is_refused_on_construction_naming_it(make, needle):
    with pytest.raises(InputError) as info:
        make()
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_messages_name_the_input_as_the_caller_gave_it():
    with given_as({"half_angle_deg": "--alpha"}), pytest.raises(InputError) as info:
        Hopper.cone(95.0, 0.032)
    assert str(info.value) == "--alpha (hopper half-angle) must lie in (0, 90) deg; got 95.0"
    with pytest.raises(InputError, match=r"^alpha \(hopper half-angle\)"):
        Hopper.cone(95.0, 0.032)  # outside the block: the Python name again


def test_the_objects_are_immutable_values():
    h = Hopper.cone(30.0, 0.032)
    with pytest.raises(AttributeError):
        h.outlet = 0.1
    assert h == Hopper.cone(30.0, 0.032) and hash(h) == hash(Hopper.cone(30.0, 0.032))
    m = Material(particle_friction=0.3)
    assert m.mu == 0.3 and m.delta_deg is None and m.bulk_density is None
