import json
import math

import numpy as np
import pytest

from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.stress_field import _shooting
from hopperflow.stress_field import jenike as J


@pytest.fixture(scope="module")
def cone_field():
    return J.field(40.0, 20.0, 22.0, "cone", n=401)


@pytest.fixture(scope="module")
def wedge_field():
    return J.field(40.0, 20.0, 22.0, "wedge", n=401)


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_wall_condition(geometry):
    for delta, phi_w, alpha in ((30, 19, 20), (50, 20, 20), (45, 30, 10)):
        f = J.field(delta, phi_w, alpha, geometry)
        assert f.wall_shear_stress / f.wall_normal_stress == pytest.approx(
            math.tan(math.radians(phi_w)), rel=1e-9
        )
        # the passive wall root, and the axis: symmetry, psi = 90 deg, s' = 0
        k = math.sin(math.radians(delta))
        omega = math.asin(math.sin(math.radians(phi_w)) / k)
        assert f.psi[-1] == pytest.approx(math.pi / 2 + (math.radians(phi_w) + omega) / 2, abs=1e-9)
        assert f.psi[0] == pytest.approx(math.pi / 2, abs=1e-12)
        assert abs(f.s_rth[0]) < 1e-9


def _equilibrium_residual(fld, axisymmetric: bool):
    """Rebuild sigma in cylindrical (rho, z) or Cartesian (x, z) components from the field
    and check div sigma = rho_b g (0, -1) (units rho_b g = 1) by central differences."""
    alpha = math.radians(fld.alpha_deg)
    h = 1e-4
    worst = 0.0
    for r in (0.6, 1.0, 1.7):
        for frac in (0.15, 0.4, 0.65, 0.9):
            th = frac * alpha
            x0, z0 = r * math.sin(th), r * math.cos(th)

            def sig(x, z):
                rr = math.hypot(x, z)
                t = math.atan2(x, z)
                srr, stt, srt, spp = fld.at(t)
                c, s = math.cos(t), math.sin(t)
                sxx = srr * s * s + 2 * srt * s * c + stt * c * c
                szz = srr * c * c - 2 * srt * s * c + stt * s * s
                sxz = (srr - stt) * s * c + srt * (c * c - s * s)
                return rr * np.array([sxx, szz, sxz, spp if spp is not None else 0.0])

            dx = (sig(x0 + h, z0) - sig(x0 - h, z0)) / (2 * h)
            dz = (sig(x0, z0 + h) - sig(x0, z0 - h)) / (2 * h)
            here = sig(x0, z0)
            res_x = dx[0] + dz[2]
            res_z = dx[2] + dz[1] + 1.0  # d sxz/dx + d szz/dz = -rho_b g
            if axisymmetric:
                res_x += (here[0] - here[3]) / x0
                res_z += here[2] / x0
            worst = max(worst, abs(res_x), abs(res_z))
    return worst


def test_cone_field_satisfies_equilibrium_in_cylindrical_components(cone_field):
    assert _equilibrium_residual(cone_field, True) < 1e-6


def test_wedge_field_satisfies_equilibrium_in_cartesian_components(wedge_field):
    assert _equilibrium_residual(wedge_field, False) < 1e-6


def test_field_converged_in_the_tolerance(monkeypatch):
    base = J.field(30.0, 19.0, 27.5)
    monkeypatch.setattr(_shooting, "RTOL", 1e-13)
    monkeypatch.setattr(_shooting, "ATOL", 1e-15)
    tight = J.field(30.0, 19.0, 27.5)
    assert base.s_axis == pytest.approx(tight.s_axis, rel=1e-9)
    assert base.s_wall == pytest.approx(tight.s_wall, rel=1e-9)
    lim = J.mass_flow_limit(40.0, 20.0)
    monkeypatch.setattr(_shooting, "RTOL", 1e-11)
    monkeypatch.setattr(_shooting, "ATOL", 1e-13)
    assert lim.exact_deg == pytest.approx(J.mass_flow_limit(40.0, 20.0).exact_deg, abs=1e-6)


def test_closed_form_reached_as_s0_goes_to_zero():
    # psi(alpha; s0 -> 0) = psi_w + theta_c - alpha: the branch theta_c belongs to
    for delta, phi_w in ((40.0, 20.0), (50.0, 10.0)):
        prob = J._problem(delta, phi_w, "cone")
        theta_c = math.radians(J.closed_form_limit(delta, phi_w))
        for alpha in (0.6 * theta_c, 0.9 * theta_c, 1.02 * theta_c):
            F = prob.F(alpha, [1e-4, 3e-4])
            assert F == pytest.approx([theta_c - alpha] * 2, abs=1e-6)


def test_closed_form_matches_the_formula():
    d, w = math.radians(35.0), math.radians(15.0)
    expected = 90 - 0.5 * math.degrees(math.acos((1 - math.sin(d)) / (2 * math.sin(d))))
    expected -= 0.5 * (15.0 + math.degrees(math.asin(math.sin(w) / math.sin(d))))
    assert J.closed_form_limit(35.0, 15.0) == pytest.approx(expected, rel=1e-15)


def test_exact_limit_is_a_fold_past_the_closed_form():
    lim = J.mass_flow_limit(30.0, 19.0)
    # past theta_c by about 1 deg at delta = 30 (and by less than 0.25 deg from 40 up)
    assert 0.5 < lim.exact_deg - lim.closed_form_deg < 1.5
    for d, w in ((40.0, 20.0), (50.0, 20.0), (60.0, 10.0)):
        lim2 = J.mass_flow_limit(d, w)
        assert 0 <= lim2.exact_deg - lim2.closed_form_deg < 0.25
    # a field just below the limit, none just above, two roots between the limits
    below = J.field(30.0, 19.0, lim.exact_deg - 1e-4)
    assert below.other_s_axis is not None
    assert below.s_axis > below.other_s_axis
    with pytest.raises(InputError, match=r"beyond the mass-flow limit \(31\.3067 deg\)"):
        J.field(30.0, 19.0, lim.exact_deg + 1e-3)
    # at the fold F = 0 and dF/ds0 = 0
    prob = J._problem(30.0, 19.0, "cone")
    vals = prob.F(math.radians(lim.exact_deg), _shooting.stencil(lim.s_axis_at_limit))
    F_s, F_ss = _shooting.differences(vals, lim.s_axis_at_limit)
    assert abs(vals[1]) < 1e-12 and abs(F_s * lim.s_axis_at_limit) < 1e-9 and F_ss < 0


def test_default_branch_is_continuous_from_small_alpha():
    # following the root by Newton continuation from small alpha lands on the root field()
    # reports everywhere, also in the two-root window, where it lies above the fold's s0
    prob = J._problem(30.0, 19.0, "cone")
    lim = J.mass_flow_limit(30.0, 19.0)
    s0 = J.field(30.0, 19.0, 5.0).s_axis
    for a in np.linspace(5.5, lim.exact_deg - 0.05, 15):
        s0 = prob.root_near(math.radians(a), s0)
        f = J.field(30.0, 19.0, a)
        assert f.s_axis == pytest.approx(s0, rel=1e-9)
        if a > lim.closed_form_deg:
            assert f.other_s_axis < lim.s_axis_at_limit < f.s_axis


def test_published_design_example():
    # Rhodes (2008, ch. 10), reading Jenike's charts: delta = 30, phi_w = 19 deg gives a
    # cone mass-flow limit of about 30.5 deg and ff ~ 1.8 at alpha = 27.5 deg (chart
    # precision: about a degree and 0.1)
    lim = J.mass_flow_limit(30.0, 19.0)
    assert lim.closed_form_deg == pytest.approx(30.5, abs=1.0)
    assert lim.exact_deg == pytest.approx(30.5, abs=1.0)
    assert J.flow_factor(J.field(30.0, 19.0, 27.5)) == pytest.approx(1.8, abs=0.1)


def test_flow_factor_definition_and_H():
    f = J.field(50.0, 20.0, 20.0)
    k = math.sin(math.radians(50.0))
    H = 2 + 20 / 60
    assert J.H_cone(20.0) == pytest.approx(H)
    expected = (1 + k) * f.s_wall * H / (2 * math.sin(math.radians(20.0)))
    assert J.flow_factor(f) == pytest.approx(expected, rel=1e-15)
    w = J.field(50.0, 20.0, 20.0, "wedge")
    assert J.flow_factor(w) is None  # plane-flow H not built in
    assert J.flow_factor(w, H=1.1) == pytest.approx(
        (1 + k) * w.s_wall * 1.1 / (2 * math.sin(math.radians(20.0)))
    )


def test_wedge_field_exists_at_steep_walls():
    for alpha in (30.0, 50.0, 70.0):
        f = J.field(50.0, 20.0, alpha, "wedge")
        assert f.s_wall > 0


def test_flow_factor_table_matches_single_fields():
    ff, exact, _ = J.flow_factor_table(40.0, [10.0, 20.0], [10.0, 20.0])
    for i, w in enumerate((10.0, 20.0)):
        for j, a in enumerate((10.0, 20.0)):
            assert ff[i, j] == pytest.approx(J.flow_factor(J.field(40.0, w, a)), rel=1e-8)
        assert exact[i] == pytest.approx(J.mass_flow_limit(40.0, w).exact_deg, abs=1e-7)


def test_critical_outlet_of_a_linear_flow_function():
    # sigma_c = a sigma_1 + b meets sigma_1/ff at sigma_1 = b/(1/ff - a)
    ff, a, b, rho, H, g = 1.4, 0.2, 800.0, 1500.0, 2.4, 9.81
    out = J.critical_outlet(J.FlowFunction.line(a, b), ff, rho, H, g)
    s1 = b / (1 / ff - a)
    assert out.arches and out.critical_stress == pytest.approx(s1 / ff, rel=1e-12)
    assert out.B_min == pytest.approx(H * (s1 / ff) / (rho * g), rel=1e-12)
    free = J.critical_outlet(J.FlowFunction.line(0.3, 0.0), ff, rho, H, g)
    assert not free.arches and free.B_min == 0.0 and "does not arch" in free.note
    always = J.critical_outlet(J.FlowFunction.line(0.9, 100.0), ff, rho, H, g)
    assert always.arches and always.B_min is None and "any outlet" in always.note


def test_critical_outlet_of_a_table(tmp_path):
    f = tmp_path / "ff.toml"
    f.write_text("sigma1 = [1000.0, 3000.0, 6000.0]\nsigma_c = [900.0, 1500.0, 2100.0]\n")
    fn = J.FlowFunction.from_toml(f)
    pairs = tmp_path / "pairs.toml"
    pairs.write_text("points = [[1000.0, 900.0], [3000.0, 1500.0], [6000.0, 2100.0]]\n")
    assert J.FlowFunction.from_toml(pairs) == fn
    out = J.critical_outlet(fn, 1.5, 1200.0, 2.3)
    # by hand: h = sigma_c - sigma_1/1.5 is +233.3 at 1000, -500 at 3000 Pa: crossing at
    # 1000 + 2000 * 233.3/733.3 = 1636.4 Pa, where sigma_c = 1090.9 Pa
    assert out.critical_stress == pytest.approx(1090.909, rel=1e-5)
    assert out.B_min == pytest.approx(2.3 * 1090.909 / (1200 * 9.80665), rel=1e-5)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("sigma1 = [1, 2]\nsigma_c = [5, 3]\n", "non-monotone"),
        ("sigma1 = [2, 1]\nsigma_c = [1, 2]\n", "increase strictly"),
        ("sigma1 = [1, 2]\n", "must hold sigma1"),
        ("a = -1\nb = 3\n", "slope a must be >= 0"),
        ("a = 0.4\nb = -120.0\n", "intercept b must be >= 0 Pa"),  # a table's < 0 is refused
        ("sigma1 = [", "not valid TOML"),
    ],
)
def test_bad_flow_functions(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=needle):
        J.FlowFunction.from_toml(f)


@pytest.mark.parametrize(
    "args, needle",
    [
        ((0.0, 10.0, 20.0), "delta"),
        ((90.0, 10.0, 20.0), "delta"),
        ((40.0, -1.0, 20.0), "phi_w"),
        ((40.0, 40.0, 20.0), "phi_w"),
        ((40.0, 10.0, 0.0), "half-angle"),
        ((40.0, 10.0, 95.0), "half-angle"),
        ((40.0, 10.0, float("nan")), "half-angle"),
    ],
)
def test_bad_field_input(args, needle):
    with pytest.raises(InputError, match=needle):
        J.field(*args)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_json_contract(capsys):
    code, out, _ = run(
        capsys, "jenike", "--delta", "50", "--phi-w", "20", "--alpha", "20", "--json"
    )
    assert code == 0
    data = json.loads(out)
    for key in ("inputs", "s_axis", "s_wall", "wall_normal_stress", "wall_shear_stress"):
        assert key in data
    assert data["flow_factor"] > 1
    assert data["mass_flow_limit_deg"]["exact"] > data["mass_flow_limit_deg"]["closed_form"]
    code, out, _ = run(
        capsys,
        "jenike",
        "--delta",
        "50",
        "--phi-w",
        "20",
        "--alpha",
        "20",
        "--geometry",
        "wedge",
        "--json",
    )
    data = json.loads(out)
    assert data["mass_flow_limit_deg"] == {"exact": None, "closed_form": None}
    assert any("no plane-flow mass-flow limit" in n for n in data["notes"])


def test_cli_flow_function(capsys, tmp_path):
    f = tmp_path / "ff.toml"
    f.write_text("a = 0.25\nb = 400.0\n")
    code, out, _ = run(
        capsys,
        "jenike",
        "--delta",
        "50",
        "--phi-w",
        "20",
        "--alpha",
        "20",
        "--flow-function",
        str(f),
        "--bulk-density",
        "1500",
        "--json",
    )
    data = json.loads(out)
    assert code == 0 and data["B_min"] > 0 and data["critical_stress"] > 0


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--delta", "0", "--phi-w", "10", "--alpha", "20"], "delta"),
        (["--delta", "40", "--phi-w", "45", "--alpha", "20"], "--phi-w (wall friction angle)"),
        (
            ["--delta", "40", "--wall-friction", "1", "--alpha", "20"],
            "--wall-friction (as the wall friction angle) must lie in [0, delta)",
        ),
        (["--delta", "40", "--phi-w", "10", "--alpha", "95"], "half-angle"),
        (["--delta", "40", "--phi-w", "10", "--alpha", "90"], "half-angle"),
        (["--delta", "40", "--phi-w", "40", "--alpha", "20"], "must lie in [0, delta)"),
        (["--delta", "30", "--phi-w", "19", "--bulk-density", "1500"], "--bulk-density applies"),
        (["--delta", "30", "--phi-w", "19", "--flow-function", "x.toml"], "does not exist"),
        (["--delta", "30", "--phi-w", "19", "--flow-function", "{ff}"], "needs --bulk-density"),
    ],
)
def test_cli_bad_input(capsys, tmp_path, argv, needle):
    ff = tmp_path / "ff.toml"
    ff.write_text("a = 0.4\nb = 120.0\n")
    argv = [a.replace("{ff}", str(ff)) for a in argv]
    code, out, err = run(capsys, "jenike", *argv)
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1


# ----------------------------------------------------------- verdict: mass or funnel flow
@pytest.mark.parametrize("offset", [-5.0, -0.1, 0.1, 5.0])
def test_flow_pattern_either_side_of_the_limit(offset):
    lim = J.mass_flow_limit(38.0, 19.3)
    v = J.flow_pattern(38.0, 19.3, lim.exact_deg + offset)
    assert v.pattern == ("mass" if offset < 0 else "funnel")
    assert v.exact_deg == lim.exact_deg and v.closed_form_deg == lim.closed_form_deg
    assert v.beyond_limit_deg == pytest.approx(offset, abs=1e-12)
    assert v.beyond_closed_form_deg == pytest.approx(
        lim.exact_deg + offset - lim.closed_form_deg, abs=1e-12
    )
    assert v.summary.startswith(f"{v.pattern} flow: ")
    # mass flow exactly where the field exists
    if v.pattern == "mass":
        assert J.field(38.0, 19.3, v.alpha_deg).s_axis > 0
    else:
        with pytest.raises(InputError, match="beyond the mass-flow limit"):
            J.field(38.0, 19.3, v.alpha_deg)


def test_flow_pattern_against_the_published_chart():
    # Rhodes (2008, ch. 10), reading Jenike's cone chart: delta = 30, phi_w = 19 deg gives a
    # mass-flow limit of about 30.5 deg, and a cone of 27.5 deg is designed for mass flow;
    # one well past the chart's limit (its reading: about a degree) is funnel flow
    assert J.flow_pattern(30.0, 19.0, 27.5).pattern == "mass"
    assert J.flow_pattern(30.0, 19.0, 30.5 + 2.0).pattern == "funnel"
    # between the closed form and the exact limit: mass flow, said to have no margin
    lim = J.mass_flow_limit(30.0, 19.0)
    between = J.flow_pattern(30.0, 19.0, 0.5 * (lim.closed_form_deg + lim.exact_deg))
    assert between.pattern == "mass" and "no design margin" in between.summary


def test_flow_pattern_without_a_criterion_or_without_mass_flow():
    wedge = J.flow_pattern(38.0, 19.3, 40.0, "wedge")
    assert wedge.pattern is None and wedge.exact_deg is None
    assert "no plane-flow mass-flow limit" in wedge.summary
    # a wall so rough that the closed-form limit is negative: funnel flow in every cone
    rough = J.flow_pattern(60.0, 59.9, 5.0)
    assert rough.pattern == "funnel" and rough.exact_deg is None
    assert rough.closed_form_deg == J.closed_form_limit(60.0, 59.9) < 0
    assert "no cone gives mass flow" in rough.summary
    with pytest.raises(InputError, match="phi_w"):
        J.flow_pattern(38.0, 39.0, 20.0)
    with pytest.raises(InputError, match="half-angle"):
        J.flow_pattern(38.0, 19.3, 90.0)


def test_cli_beyond_the_limit_answers_funnel_flow(capsys):
    lim = J.mass_flow_limit(38.0, 19.3)
    code, out, err = run(capsys, "jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "40")
    assert code == 0 and err == ""
    assert "funnel flow: alpha = 40 deg" in out
    assert f"{40 - lim.exact_deg:.4g} deg beyond the mass-flow limit" in out
    assert f"exact {lim.exact_deg:.6f} deg, closed form {lim.closed_form_deg:.6f} deg" in out
    assert "stress field left out" in out and "s at the axis" not in out
    code, out, _ = run(
        capsys, "jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "40", "--json"
    )
    data = json.loads(out)
    assert code == 0 and data["flow_pattern"] == "funnel"
    assert data["beyond_limit_deg"]["exact"] == pytest.approx(40 - lim.exact_deg, rel=1e-9)
    assert data["beyond_limit_deg"]["closed_form"] == pytest.approx(40 - lim.closed_form_deg)
    assert data["s_axis"] is None and data["flow_factor"] is None
    assert data["verdict"].startswith("funnel flow")


def test_cli_below_the_limit_answers_mass_flow(capsys):
    lim = J.mass_flow_limit(38.0, 19.3)
    code, out, _ = run(capsys, "jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "20")
    assert code == 0 and f"mass flow: alpha = 20 deg is {lim.exact_deg - 20:.4g} deg below" in out
    code, out, _ = run(
        capsys, "jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "20", "--json"
    )
    data = json.loads(out)
    assert data["flow_pattern"] == "mass" and data["s_axis"] > 0 and data["flow_factor"] > 1
    assert data["beyond_limit_deg"]["exact"] == pytest.approx(20 - lim.exact_deg, rel=1e-9)
    # a wedge: no criterion, said as a note
    code, out, _ = run(
        capsys, "jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "40", "--geometry",
        "wedge", "--json",
    )  # fmt: skip
    data = json.loads(out)
    assert code == 0 and data["flow_pattern"] is None and data["s_axis"] > 0


def test_cli_funnel_flow_says_the_outlet_design_does_not_apply(capsys, tmp_path):
    ff = tmp_path / "ff.toml"
    ff.write_text("a = 0.4\nb = 120.0\n")
    argv = ["jenike", "--delta", "38", "--phi-w", "19.3", "--alpha", "40"]
    argv += ["--flow-function", str(ff), "--bulk-density", "1500"]
    code, out, _ = run(capsys, *argv)
    assert code == 0 and "B_min not computed" in out and "assume mass flow" in out
    data = json.loads(run(capsys, *argv, "--json")[1])
    assert data["B_min"] is None and data["critical_stress"] is None
    assert any("B_min not computed" in n for n in data["notes"])


def test_case_file_beyond_the_limit(capsys, tmp_path):
    case = tmp_path / "silo.toml"
    case.write_text(
        "[hopper]\nhalf_angle_deg = 40.0\noutlet_diameter_m = 0.2\n"
        "wall_friction_angle_deg = 19.3\n\n[material]\ninternal_friction_angle_deg = 38.0\n"
    )
    code, out, _ = run(capsys, "jenike", "--case", str(case), "--json")
    assert code == 0 and json.loads(out)["flow_pattern"] == "funnel"
    code, out, _ = run(capsys, "jenike", "--case", str(case), "--alpha", "20", "--json")
    assert code == 0 and json.loads(out)["flow_pattern"] == "mass"


def test_compare_row_gives_the_flow_pattern(capsys):
    lim = J.mass_flow_limit(38.0, 19.3)
    base = ["compare", "--mu", "0.3", "--outlet-diameter", "0.032", "--particle-diameter"]
    base += ["0.004", "--particle-density", "2500", "--delta", "38", "--phi-w", "19.3"]
    code, out, _ = run(capsys, *base, "--alpha", "40")
    row = next(line for line in out.splitlines() if line.startswith("jenike "))
    assert code == 0 and "funnel flow" in row and f"{lim.exact_deg:.4g} deg" in row
    for alpha, pattern in (("40", "funnel"), ("20", "mass")):
        code, out, _ = run(capsys, *base, "--alpha", alpha, "--json")
        jen = json.loads(out)["theories"]["jenike"]
        assert code == 0 and jen["flow_pattern"] == pattern
        assert jen["beyond_limit_deg"]["exact"] == pytest.approx(float(alpha) - lim.exact_deg)


def test_a_flat_fold_is_a_solver_failure_not_a_traceback(capsys):
    # phi_w close to delta: the fold's Newton step meets a singular matrix
    code, out, err = run(capsys, "jenike", "--delta", "30", "--phi-w", "29.9", "--alpha", "5")
    assert code == 3 and out == "" and "mass-flow limit" in err
    assert len(err.strip().splitlines()) == 1


def test_compares_radial_rates_say_when_jenike_answers_funnel_flow():
    # beyond the mass-flow limit the radial flow the radial theories assume may not form:
    # their rows say so; the correlations (no flow pattern assumed) do not
    from hopperflow import Hopper, Material
    from hopperflow.compare import RADIAL_FLOW, compare

    h = Hopper.cone(40.0, outlet_diameter=0.032, wall_friction=0.3)
    m = Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3,
                 internal_friction_angle_deg=38.0)  # fmt: skip
    funnel = compare(h, m).theories
    assert funnel["jenike"].values["flow_pattern"] == "funnel"
    radial = [n for n in RADIAL_FLOW if n in funnel]
    assert len(radial) >= 5
    for name in radial:
        assert any("funnel flow by Jenike's check" in c for c in funnel[name].cautions), name
    assert not any("funnel" in c for c in funnel["beverloo"].cautions)
    mass = compare(Hopper.cone(20.0, outlet_diameter=0.032, wall_friction=0.3), m).theories
    assert mass["jenike"].values["flow_pattern"] == "mass"
    assert not any("funnel" in c for n in radial for c in mass[n].cautions)
