"""Emptying a silo: the mass balance integrated per theory, against closed forms and
independent quadratures; the command line's output and its refusals."""

import json
import time
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from hopperflow import Hopper, InputError, Material, PlausibilityWarning, silo
from hopperflow.cli import main
from hopperflow.compare import compare
from hopperflow.continuum import available as continuum_available
from hopperflow.empty import empty
from hopperflow.radial import flow_rate

SILO = Hopper.cone(30.0, outlet_diameter=0.032, bin_diameter=0.2, bin_height=0.3,
                   wall_friction=0.3)  # fmt: skip
HOPPER = Hopper.cone(30.0, outlet_diameter=0.032)
BEADS = Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3,
                 internal_friction_angle_deg=30.0)  # fmt: skip
FAST = ["nsd", "no-nsd", "hgt", "hgt-delta", "beverloo", "rose-tanaka", "brown-richards"]


def test_a_constant_rate_empties_in_M_over_W():
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["beverloo", "brown-richards"])
    for d in e.theories.values():
        assert d.time_to_empty == pytest.approx(12.0 / d.initial_rate, rel=1e-12)
        assert d.mean_rate == pytest.approx(d.initial_rate, rel=1e-12)
        # M(t) falls on the straight line M0 - W t
        assert np.allclose(d.mass, 12.0 - d.initial_rate * d.time, rtol=0, atol=1e-10)
        assert d.time[0] == 0 and (np.diff(d.time) > 0).all() and d.mass[-1] == 0


@pytest.mark.parametrize("model", ["nsd", "hgt"])
def test_the_radial_time_to_empty_is_the_quadrature_of_dM_over_W(model):
    """In the hopper alone: t = int rho_b A(h) / W(h) dh with W from V_hat(r1(h)) point
    by point (scipy quad, an independent adaptive rule)."""
    h0 = 0.2
    e = empty(HOPPER, BEADS, fill_height=h0, theories=[model], rtol=1e-9)
    ref = compare(HOPPER.replace(fill_height=h0), BEADS, theories=[model]).theories[model]
    scale = ref.W / ref.values["V_hat"]  # W = rho_b F sqrt(g r0^5) V_hat
    r0, cos, apex = HOPPER.r0, np.cos(HOPPER.alpha), HOPPER.apex_depth
    rho_b = e.material.bulk_density

    def dt_dh(h):
        V = float(flow_rate(0.3, model, r1=(h + apex) / (r0 * cos)))
        return rho_b * float(silo.area(HOPPER, h)) / (scale * V)

    exact, _ = quad(dt_dh, 0.0, h0, epsabs=0, epsrel=1e-11, limit=200)
    assert e.theories[model].time_to_empty == pytest.approx(exact, rel=1e-8)
    assert e.theories[model].initial_rate == pytest.approx(ref.W, rel=1e-12)


def test_initial_rates_are_the_comparisons_at_the_same_fill():
    h0 = 0.12  # in the hopper: the rates are the stress-free top's
    e = empty(HOPPER, BEADS, fill_height=h0)
    c = compare(HOPPER.replace(fill_height=h0), BEADS)
    for name, d in e.theories.items():
        assert d.initial_rate == pytest.approx(c.theories[name].W, rel=1e-10), name


def test_the_bin_raises_the_radial_rate_and_joins_it_at_the_transition():
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["nsd", "mu-i"])
    top = SILO.transition_height
    nsd = e.theories["nsd"]
    W_top = float(np.interp(top, nsd.fill_height[::-1], nsd.rate[::-1]))
    ref = compare(SILO.replace(fill_height=top), BEADS, theories=["nsd"]).theories["nsd"].W
    assert W_top == pytest.approx(ref, rel=1e-6)  # no stress on the top at the transition
    assert nsd.initial_rate > ref  # Janssen's stress on the top pushes the flow
    # mu(I) in the bin: the transition's rate (a named approximation)
    mu_i = e.theories["mu-i"]
    in_bin = mu_i.fill_height > top
    assert np.allclose(mu_i.rate[in_bin], mu_i.rate[in_bin][-1], rtol=1e-12)
    assert any("approximation" in n for n in mu_i.notes)


def test_smooth_bin_walls_give_the_hydrostatic_surcharge():
    smooth = SILO.replace(wall_friction=0.0)
    rough = empty(SILO, BEADS, fill_mass=12.0, theories=["nsd"]).theories["nsd"]
    glass = empty(smooth, BEADS, fill_mass=12.0, theories=["nsd"]).theories["nsd"]
    assert glass.initial_rate > rough.initial_rate  # the walls carry none of the weight


def test_the_last_phase_rule_of_the_correlations():
    const = empty(SILO, BEADS, fill_mass=12.0, theories=["beverloo"]).theories["beverloo"]
    radial = empty(SILO, BEADS, fill_mass=12.0, theories=["beverloo"], last_phase="radial")
    radial = radial.theories["beverloo"]
    top = SILO.transition_height
    in_bin = const.fill_height >= top
    assert np.allclose(radial.time[in_bin], const.time[in_bin], rtol=1e-12)
    assert radial.time_to_empty > const.time_to_empty  # V_hat falls as the surface does


def test_theories_that_do_not_apply_are_left_out_with_the_reason():
    low = BEADS.replace(internal_friction_angle_deg=10.0)  # K(delta) < 3/2: unbounded
    e = empty(SILO, low, fill_mass=5.0, theories=["hgt-delta", "jenike", "dem"])
    assert "unbounded" in e.left_out["hgt-delta"]
    assert "no rate" in e.left_out["jenike"] and "DEM" in e.left_out["dem"]
    steep = Hopper.cone(60.0, outlet_diameter=0.032, wall_friction=0.5)
    e = empty(steep, BEADS, fill_height=0.05, theories=["nsd", "beverloo"])
    assert "funnel" in e.left_out["nsd"] and "beverloo" in e.theories


def test_bad_input_is_refused_in_one_line():
    e = empty(SILO, BEADS, fill_mass=1.0, theories=["beverloo"])
    for call, words in [
        (lambda: e.theories["beverloo"].mass_at(-1.0), "time must be >= 0"),
        (lambda: empty(SILO, BEADS, fill_mass=1e3), "more than the silo holds"),
        (lambda: empty(SILO, BEADS, fill_height=0.3, fill_mass=1.0), "once"),
        (lambda: empty(SILO, BEADS), "empty needs the initial fill"),
        (lambda: empty(SILO, BEADS, fill_mass=1.0, last_phase="x"), "last phase"),
        (lambda: empty(SILO, BEADS, fill_mass=1.0, theories=["x"]), "unknown theory"),
    ]:
        with pytest.raises(InputError, match=words) as err:
            call()
        assert "\n" not in str(err.value)
    assert e.theories["beverloo"].mass_at([0.0, 1e9]) == pytest.approx([1.0, 0.0])


def test_the_analytic_theories_take_under_a_second():
    empty(SILO, BEADS, fill_mass=12.0, theories=FAST)  # imports and caches warm
    start = time.process_time()
    empty(SILO, BEADS, fill_mass=12.0, theories=FAST)
    assert time.process_time() - start < 1.0


CASE = """[hopper]
geometry = "cone"
half_angle_deg = 30.0
outlet_diameter_m = 0.032
wall_friction = 0.3
bin_diameter_m = 0.2
bin_height_m = 0.3

[material]
particle_diameter_m = 0.004
particle_density_kg_m3 = 2500.0
particle_friction = 0.3
internal_friction_angle_deg = 30.0
"""


def test_cli_json_and_figure(tmp_path, capsys):
    case = tmp_path / "silo.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    code = main(["empty", "--case", str(case), "--fill-mass", "12", "--at", "5", "--json",
                 "--out", str(out)])  # fmt: skip
    text, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(text)
    assert data["inputs"]["fill_mass_kg"] == pytest.approx(12.0)
    bev = data["theories"]["beverloo"]
    assert bev["time_to_empty_s"] == pytest.approx(12.0 / bev["initial_rate_kg_s"])
    assert bev["mass_at_kg"]["5"] == pytest.approx(12.0 - 5 * bev["initial_rate_kg_s"])
    assert data["janssen"]["K"] == pytest.approx(0.5)
    assert "jenike" in data["left_out"] and data["warnings"] == []
    assert {p.name for p in out.iterdir()} == {"empty_mass.png", "empty.json", "hopperflow.json"}
    assert json.loads((out / "hopperflow.json").read_text())["kind"] == "emptying"


def test_cli_table(capsys):
    code = main(
        [
            "empty",
            "--alpha",
            "30",
            "--outlet-diameter",
            "0.032",
            "--particle-diameter",
            "0.004",
            "--particle-density",
            "2500",
            "--mu",
            "0.3",
            "--fill-height",
            "0.1",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    rows = {line.split()[0]: line for line in out.splitlines()[2:] if line.strip()}
    assert "t_empty [s]" in out.splitlines()[1]
    assert "left out" in rows["jenike"] and float(rows["beverloo"].split()[1]) > 0


BASE = ["empty", "--alpha", "30", "--outlet-diameter", "0.032", "--particle-diameter", "0.004",
        "--particle-density", "2500", "--mu", "0.3", "--bin-diameter", "0.2",
        "--bin-height", "0.3"]  # fmt: skip


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--fill-mass", "1e4"], "--fill-mass (fill mass) = 10000 kg is more than the silo holds"),
        (["--fill-height", "2"], "more than the silo holds"),
        (["--fill-mass", "1", "--bin-diameter", "0.01"], "--bin-diameter"),
        (["--fill-mass", "1", "--bin-height", "-1"], "--bin-height"),
        (["--fill-mass", "1", "--at", "-1"], "--at -1"),
        (["--fill-mass", "1", "--janssen-k", "0"], "--janssen-k (Janssen's stress ratio) must"),
        (["--fill-mass", "-1"], "--fill-mass (fill mass) must be >= 0"),
        (["--fill-mass", "1", "--fill-height", "0.1"], "two initial fills"),
        ([], "empty needs the initial fill: give --fill-mass or --fill-height (or --r1)"),
        (["--fill-mass", "16.7047"], "more than the silo holds (16.70469 kg"),
        (["--fill-height", "0.4455"], "its top is 0.445492 m above the outlet"),
    ],
)
def test_cli_bad_input(tmp_path, capsys, extra, words):
    out = tmp_path / "out"
    code = main([*BASE, *extra, "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and words in err, err
    assert "Traceback" not in err and not out.exists()


def test_cli_bin_without_height_and_mass_without_density(capsys):
    code = main([*BASE[:-2], "--fill-mass", "1"])
    _, err = capsys.readouterr()
    assert code == 2 and "needs --bin-height" in err
    argv = [*BASE[:7], *BASE[11:]]  # neither --particle-density nor --mu
    assert "--particle-density" not in argv and "--bin-height" in argv
    code = main([*argv, "--fill-mass", "1"])
    _, err = capsys.readouterr()
    assert code == 2 and "needs the bulk density" in err and err.count("\n") == 1


def test_no_warnings_on_a_plain_silo():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        empty(SILO, BEADS, fill_mass=12.0, theories=FAST)


def test_a_slot_silo_empties_per_its_slot_length():
    """A wedge's volumes and rates are both over its slot length: the time to empty a
    given fill height does not depend on the length."""
    times = []
    for length in (0.5, 2.0):
        s = Hopper.wedge(20.0, outlet_width=0.05, slot_length=length, bin_width=0.3,
                         bin_height=0.4, wall_friction=0.3)  # fmt: skip
        e = empty(s, BEADS, fill_height=0.5, theories=["nsd", "beverloo"])
        assert e.fill_mass == pytest.approx(float(silo.mass(s, e.material, 0.5)))
        assert e.janssen.hydraulic_radius == pytest.approx(0.15)  # B_b / 2
        times.append({k: d.time_to_empty for k, d in e.theories.items()})
        c = compare(s.replace(fill_height=0.5), BEADS, theories=["beverloo"])
        assert e.theories["beverloo"].initial_rate == pytest.approx(c.theories["beverloo"].W)
        low = empty(s, BEADS, fill_height=0.2, theories=["nsd"]).theories["nsd"]  # in the hopper
        c = compare(s.replace(fill_height=0.2), BEADS, theories=["nsd"])
        assert low.initial_rate == pytest.approx(c.theories["nsd"].W, rel=1e-12)
    for k in times[0]:
        assert times[0][k] == pytest.approx(times[1][k], rel=1e-9)


def test_json_is_finite_with_smooth_bin_walls():
    e = empty(SILO.replace(wall_friction=0.0), BEADS, fill_mass=12.0, theories=["beverloo"])
    data = json.loads(json.dumps(e.to_dict(), allow_nan=False))
    assert data["janssen"]["asymptote_pa"] is None  # hydrostatic: no asymptote
    assert data["janssen"]["vertical_pa"][-1] == pytest.approx(
        e.material.bulk_density * SILO.g * (e.fill_height - SILO.transition_height)
    )


def test_the_radial_field_joins_janssen_at_the_transition():
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["nsd"])
    depth, sigma = e.radial_stress
    z_t = e.fill_height - SILO.transition_height
    assert depth[-1] == pytest.approx(z_t, rel=1e-12) and depth[0] > z_t
    assert sigma[-1] == pytest.approx(e.janssen.vertical[-1], rel=1e-7)  # Simpson, 2001 points
    assert sigma[0] == 0  # the free-fall arch


# ------------------------------------------------------------- the review's findings
def test_one_theory_may_be_named_as_a_string():
    e = empty(SILO, BEADS, fill_mass=12.0, theories="beverloo")
    assert list(e.theories) == ["beverloo"] and not e.left_out


@pytest.mark.parametrize("given", ["fill_mass", "fill_height"])
def test_an_array_of_fills_is_refused_in_one_line(given):
    with pytest.raises(InputError, match=r"must be one number .* shape \(2,\)") as err:
        empty(SILO, BEADS, **{given: np.array([0.1, 0.2])}, theories="beverloo")
    assert "\n" not in str(err.value)


def test_the_repr_is_a_few_lines_not_every_curve():
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["beverloo", "nsd", "jenike"])
    text = repr(e)
    assert len(text.splitlines()) == 3 and len(text) < 500
    assert "2 theories, 1 left out" in text and "nsd: Discharge(time_to_empty=" in text
    assert f"{e.theories['nsd'].time_to_empty:.6g} s" in text


@pytest.mark.parametrize("argv", [["--r1", "5"], ["--fill-height", "0.1"]])
def test_no_bin_stress_is_claimed_for_a_fill_below_the_bin(capsys, argv):
    """A fill that never reaches the bin (the hopper's top at 0.1455 m): no theory's rate
    is said to take Janssen's stress, and the notes do not name Janssen."""
    code = main([*BASE, "--delta", "30", "--wall-friction", "0.3", *argv])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    assert "in the bin" not in out and "Janssen" not in out
    e = empty(SILO, BEADS, fill_height=0.1, theories="nsd")
    assert e.janssen is None and e.radial_stress is None
    assert not any("Janssen" in n for n in e.notes)
    inside = empty(SILO, BEADS, fill_height=0.3, theories="nsd")  # in the bin: it is said
    assert any("Janssen" in n for n in inside.notes) and inside.janssen is not None


def test_a_fill_mass_outside_the_usual_heights_is_warned_about_by_its_own_name(capsys):
    argv = [*BASE[:-4], "--fill-mass", "1e12"]  # no bin: the fill stands 1244 m high
    code = main(argv)
    _, err = capsys.readouterr()
    assert code == 0 and err.count("\n") == 1, err
    assert "--fill-mass (fill mass) = 1e+12 kg puts the surface 1244.18 m above" in err
    assert "--fill-height" not in err and "did you mean" not in err
    code = main([*argv, "--strict"])
    _, err = capsys.readouterr()
    assert code == 2 and "--fill-mass" in err and "(refused: --strict)" in err


def test_a_fill_height_given_to_empty_is_checked_as_given():
    with pytest.warns(PlausibilityWarning, match="outlet = 300 m is above") as rec:
        empty(HOPPER, BEADS, fill_height=300.0, theories="beverloo")
    assert len(rec) == 1


def test_help_gives_no_default_fill(capsys):
    with pytest.raises(SystemExit):
        main(["empty", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default 10)" not in out and "no default" in out


def test_continuum_options_are_checked_in_one_line():
    for kw, words in [
        ({"continuum_options": {"mesh_size": 0.004}}, "apply with continuum=True"),
        ({"continuum": True, "continuum_options": {"solves": 9}}, r"whole number in \[2, 8\]"),
        ({"continuum": True, "continuum_options": {"solves": 1}}, r"whole number in \[2, 8\]"),
        ({"continuum": True, "continuum_options": {"mesh": 1}}, "unknown continuum option"),
    ]:
        with pytest.raises(InputError, match=words) as err:
            empty(SILO, BEADS, fill_mass=1.0, theories=["beverloo"], **kw)
        assert "\n" not in str(err.value)


def test_the_continuum_rows_are_opt_in(capsys):
    e = empty(SILO, BEADS, fill_mass=1.0, theories=["beverloo", "continuum", "continuum-nsd"])
    for row in ("continuum", "continuum-nsd"):
        assert e.left_out[row].startswith("not asked for") and "\n" not in e.left_out[row]
    code = main([*BASE, "--fill-mass", "1", "--continuum", "mu"])
    _, err = capsys.readouterr()
    assert code == 2 and "--continuum mu: unknown model; allowed: mu-i, nsd, no-nsd" in err
    code = main([*BASE, "--fill-mass", "1", "--mesh-size", "0.004"])
    _, err = capsys.readouterr()
    assert code == 2 and "--mesh-size applies with --continuum" in err and err.count("\n") == 1


@pytest.mark.skipif(continuum_available(), reason="the continuum extra is installed here")
def test_without_the_continuum_extra_its_rows_say_so_in_one_line(capsys):
    e = empty(SILO, BEADS, fill_mass=1.0, theories=["beverloo", "continuum"], continuum=True)
    why = e.left_out["continuum"]
    assert "needs Python >= 3.12 and the continuum extra" in why and "\n" not in why
    code = main([*BASE, "--fill-mass", "1", "--continuum", "nsd", "--mesh-size", "0.004"])
    out, err = capsys.readouterr()
    assert code == 0 and "Traceback" not in err
    row = next(line for line in out.splitlines() if line.startswith("continuum-nsd"))
    assert "left out: needs Python >= 3.12" in row
    assert not any(line.startswith("continuum ") for line in out.splitlines())  # not asked
