"""A silo (a bin above the hopper): the domain object, case files, options, and its
volumes and masses against independent quadratures."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from hopperflow import Hopper, InputError, Material, silo
from hopperflow.case import load_case, to_case, to_toml
from hopperflow.cli import main

CONE = Hopper.cone(30.0, outlet_diameter=0.032, bin_diameter=0.2, bin_height=0.3)
WEDGE = Hopper.wedge(20.0, outlet_width=0.05, slot_length=0.5, bin_width=0.3, bin_height=0.4)
BEADS = Material(particle_diameter=0.004, particle_density=2500.0, solids_fraction=0.6)


def test_the_transition_is_where_the_hopper_wall_meets_the_bin():
    for s in (CONE, WEDGE):
        # the top's r1 (at the wall, over r0) is the bin over the outlet
        r1 = (s.transition_height + s.apex_depth) / (s.r0 * math.cos(s.alpha))
        assert r1 == pytest.approx(s.bin / s.outlet, rel=1e-14)
        half = s.outlet / 2 + s.transition_height * math.tan(s.alpha)
        assert half == pytest.approx(s.bin / 2, rel=1e-14)
        assert s.silo_height == pytest.approx(s.transition_height + s.bin_height)
    assert CONE.bin_diameter == 0.2 and CONE.bin_width is None
    assert WEDGE.bin_width == 0.3 and WEDGE.bin_diameter is None


@pytest.mark.parametrize("s", [CONE, WEDGE], ids=["cone", "wedge"])
def test_volume_is_the_integral_of_the_section(s):
    for h in (
        0.01,
        s.transition_height,
        0.5 * (s.transition_height + s.silo_height),
        s.silo_height,
    ):
        exact, _ = quad(lambda z: float(silo.area(s, z)), 0.0, h, points=[s.transition_height],
                        epsabs=0, epsrel=1e-13)  # fmt: skip
        assert float(silo.volume(s, h)) == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("s", [CONE, WEDGE], ids=["cone", "wedge"])
def test_height_and_volume_are_inverse(s):
    h = np.linspace(0.0, s.silo_height, 41)
    assert np.allclose(silo.height_of_volume(s, silo.volume(s, h)), h, rtol=0, atol=1e-14)
    M = silo.mass(s, BEADS, h)
    assert np.allclose(silo.height_of_mass(s, BEADS, M), h, rtol=0, atol=1e-14)
    assert silo.capacity(s, BEADS) == pytest.approx(float(M[-1]), rel=1e-14)


def test_a_cone_section_is_a_frustum():
    R_o, R_b, t = 0.016, 0.1, CONE.transition_height
    frustum = math.pi * t / 3 * (R_o**2 + R_o * R_b + R_b**2)
    assert float(silo.volume(CONE, t)) == pytest.approx(frustum, rel=1e-14)
    cylinder = math.pi * R_b**2 * CONE.bin_height
    assert float(silo.volume(CONE, CONE.silo_height)) == pytest.approx(frustum + cylinder)


def test_a_wedge_volume_is_for_its_slot_length():
    per_metre = Hopper.wedge(20.0, outlet_width=0.05, bin_width=0.3, bin_height=0.4)
    assert float(silo.volume(WEDGE, 0.3)) == pytest.approx(0.5 * float(silo.volume(per_metre, 0.3)))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(bin_diameter=0.02, bin_height=1.0), "not wider than the hopper's outlet"),
        (dict(bin_diameter=0.2), "needs bin_height"),
        (dict(bin_height=0.2), "needs bin_diameter"),
        (dict(bin_diameter=0.2, bin_height=-1.0), "bin height"),
        (dict(bin_diameter=0.2, bin_height=0.3, fill_height=1.0), "more than the silo holds"),
        (dict(bin_diameter=1e5, bin_height=0.3), "allowed: r1 up to 1e"),
    ],
)
def test_bad_bins_are_refused_in_one_line(kwargs, words):
    with pytest.raises(InputError, match=words) as err:
        Hopper.cone(30.0, outlet_diameter=0.032, **kwargs)
    assert "\n" not in str(err.value)


def test_bad_fills_are_refused_in_one_line():
    cap = silo.capacity(CONE, BEADS)
    for call, words in [
        (lambda: silo.height_of_mass(CONE, BEADS, 1.01 * cap), "more than the silo holds"),
        (lambda: silo.height_of_mass(CONE, Material(particle_diameter=0.004), 1.0),
         "needs the bulk density"),
        (lambda: silo.height_of_mass(CONE, BEADS, -1.0), "fill mass must be >= 0"),
        (lambda: silo.volume(CONE, 1.0), "more than the silo holds"),
        (lambda: silo.capacity(Hopper.cone(30.0, outlet_diameter=0.03), BEADS), "needs its bin"),
    ]:  # fmt: skip
        with pytest.raises(InputError, match=words) as err:
            call()
        assert "\n" not in str(err.value)


def test_case_file_round_trip(tmp_path):
    for s in (CONE, WEDGE):
        path = tmp_path / f"{s.name}.toml"
        path.write_text(to_toml(to_case(s, BEADS)))
        hopper, _, _ = load_case(path)
        assert (hopper.bin, hopper.bin_height) == (s.bin, s.bin_height)
        key = "bin_diameter_m" if s.geometry.axisymmetric else "bin_width_m"
        assert key in path.read_text()


def test_a_case_file_bin_of_the_wrong_shape_is_refused(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[hopper]\ngeometry = "wedge"\noutlet_width_m = 0.05\nslot_length_m = 1.0\n'
                    "bin_diameter_m = 0.3\nbin_height_m = 0.2\n[material]\n")  # fmt: skip
    with pytest.raises(InputError, match=r"\[hopper\] bin_diameter_m .*is a cone's bin"):
        load_case(path)


def test_every_rate_command_takes_the_bin(capsys):
    argv = [
        "--mu",
        "0.3",
        "--alpha",
        "30",
        "--outlet-diameter",
        "0.032",
        "--particle-diameter",
        "0.004",
        "--particle-density",
        "2500",
        "--json",
    ]
    for cmd in ("compare", "discharge"):
        code = main([cmd, *argv, "--bin-diameter", "0.2", "--bin-height", "0.3"])
        out, _ = capsys.readouterr()
        assert code == 0 and json.loads(out)
        code = main([cmd, *argv, "--bin-diameter", "0.01", "--bin-height", "0.3"])
        _, err = capsys.readouterr()
        assert code == 2 and err.count("\n") == 1 and "--bin-diameter" in err


def test_dem_run_drains_a_silo_and_refuses_to_refill_it(tmp_path, capsys, monkeypatch):
    # a silo is drained to the end: the rain and periodic protocols would put the
    # discharged grains back at a hopper's free surface, not a bin's
    monkeypatch.chdir(tmp_path)
    case = tmp_path / "silo.toml"
    mat = BEADS.replace(particle_friction=0.3)
    case.write_text(to_toml(to_case(CONE.replace(fill_height=0.1), mat)))
    for protocol in ("rain", "periodic"):
        code = main(["dem", "run", "--case", str(case), "--protocol", protocol, "--out", "r"])
        _, err = capsys.readouterr()
        assert code == 2 and "a silo is drained" in err and err.count("\n") == 1
        assert not (tmp_path / "r").exists()


def test_compare_says_when_the_fill_stands_in_the_bin():
    from hopperflow.compare import compare

    mat = BEADS.replace(particle_friction=0.3)
    above = compare(CONE.replace(fill_height=0.3), mat, theories=["nsd", "beverloo"])
    assert any("stands in the bin" in c for c in above.theories["nsd"].cautions)
    assert not any("bin" in c for c in above.theories["beverloo"].cautions)
    below = compare(CONE.replace(fill_height=0.1), mat, theories=["nsd"])
    assert not any("bin" in c for c in below.theories["nsd"].cautions)


DISCHARGE = ["discharge", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
             "--particle-density", "2500", "--particle-diameter", "0.004", "--bin-diameter",
             "0.2", "--bin-height", "0.3"]  # fmt: skip


@pytest.mark.parametrize("r1, cautioned", [(None, True), ("10", True), ("4", False)])
def test_discharge_says_when_the_fill_stands_in_the_bin(capsys, r1, cautioned):
    """The default r1 = 10 is 0.25 m above the outlet, in the bin (its bottom at 0.1455 m);
    r1 = 4 is in the hopper. As compare does, each radial rate says so; Beverloo not."""
    argv = DISCHARGE + ([] if r1 is None else ["--r1", r1])
    assert main([*argv, "--json"]) == 0
    models = json.loads(capsys.readouterr().out)["models"]
    assert set(models) == {"nsd", "no-nsd", "hgt"}
    for m in models.values():
        assert any("stands in the bin" in n for n in m["notes"]) is cautioned
    assert main(argv) == 0
    rows = capsys.readouterr().out.splitlines()[2:]
    assert ["stands in the bin" in row for row in rows] == [cautioned] * 3 + [False]


def test_an_empty_silo_stands_at_zero_height_not_below_it():
    for s in (CONE, WEDGE):
        assert silo.height_of_mass(s, BEADS, 0.0) == 0.0
        assert silo.height_of_volume(s, 0.0) == 0.0
        assert (np.asarray(silo.height_of_mass(s, BEADS, [0.0, 1e-30, 1e-12])) >= 0).all()


def test_the_limit_is_shown_with_the_digits_that_tell_it_from_the_fill():
    cap = silo.capacity(CONE, BEADS)
    typed = cap + 1e-5  # above the capacity, the same to 6 digits
    assert f"{typed:.6g}" == f"{cap:.6g}"
    with pytest.raises(InputError) as err:
        silo.height_of_mass(CONE, BEADS, typed)
    shown, limit = str(err.value).split(" = ")[1].split(" kg is more than the silo holds (")
    assert float(shown) > float(limit.split(" kg")[0]) and shown != limit
    assert silo.beyond(2.0, 1.0) == ("2", "1")
    assert silo.beyond(1.0000001, 1.0) == ("1.0000001", "1")
    with pytest.raises(InputError, match=r"its top is 0\.445492 m above the outlet"):
        CONE.replace(fill_height=0.4455)


@pytest.mark.parametrize(
    ("fill", "extra", "words"),
    [
        (0.3, [], "needs the wall friction (--wall-friction), or give --surcharge"),
        (0.3, ["--wall-friction", "0.3"], "needs --delta (Jaky's K) or --janssen-k"),
        (0.1, ["--janssen-k", "0.5"], "--janssen-k applies with the fill in a silo's bin"),
    ],
)
def test_continuum_on_a_silo_needs_the_bins_stress_in_one_line(tmp_path, capsys, fill, extra,
                                                              words):  # fmt: skip
    """A fill in the bin: the hopper section is solved under Janssen's stress at the
    transition, which needs the wall friction and K (refused before any solve, on any
    Python)."""
    case = tmp_path / "silo.toml"
    case.write_text(to_toml(to_case(CONE.replace(fill_height=fill), BEADS)))
    out = tmp_path / "c"
    code = main(["continuum", "--case", str(case), "--out", str(out), *extra])
    _, err = capsys.readouterr()
    assert code == 2 and words in err and err.count("\n") == 1 and not out.exists()
