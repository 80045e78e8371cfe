import json
import math

import numpy as np
import pytest

import hopperflow as hf
from hopperflow import InputError, point
from hopperflow.cli import main
from hopperflow.stress_field import rough_wall as R


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_fixed_point_table(geometry):
    T = R.fixed_point_table(0.3, "nsd", geometry)
    mid = T.tau.size // 2
    P = hf.sun_sundaresan_parameters(0.3)
    # A*(0) is the smooth-wall fixed point (chi/2) S_hat, and K(0) the smooth outlet K
    S = np.diag(hf.Cone().S_hat_diag if geometry == "cone" else hf.Wedge().S_hat_diag)
    assert np.allclose(T.A[mid], P.chi / 2 * S, atol=1e-12)
    assert 1 / T.kappa[mid] == pytest.approx(hf.solve(0.3, geometry=geometry).K_bottom, rel=1e-10)
    assert np.all(T.growth < 0)  # a stable node everywhere
    assert np.allclose(T.rho, -T.rho[::-1], atol=1e-12)  # odd in t
    assert np.all(np.diff(T.rho) > 0)  # monotone
    assert T.cap == pytest.approx(abs(T.rho[0])) and T.cap == R.wall_friction_cap(
        0.3, "nsd", geometry
    )


def test_driver_relaxes_to_the_fixed_point():
    T = R.fixed_point_table(0.3, "nsd", "wedge")
    for i in (100, 250, 500):
        L = R._L_hat(T.tau[i], hf.Wedge())
        res = point.simulate(L, 40.0, 0.3, n_out=3)
        assert np.allclose(res.A[-1], T.A[i], atol=1e-8)


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_smooth_wall_field_with_radial_gravity(geometry):
    T = R.fixed_point_table(0.3, "nsd", geometry)
    k0, k3 = T.kappa[T.tau.size // 2], T.kappa3[T.tau.size // 2]
    f = R.field(0.3, 30.0, 0.0, "nsd", geometry, "radial")
    expected = 1 / (1 - 2 * k0) if geometry == "wedge" else 1 / (1 + k3 - 3 * k0)
    assert f.Y_thth_axis == pytest.approx(expected, rel=1e-9)
    assert np.allclose(f.f, 1.0, atol=1e-9)


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_wall_condition_and_velocity(geometry):
    f = R.field(0.3, 25.0, 0.2, "nsd", geometry)
    assert f.Y_rth[-1] / f.Y_thth[-1] == pytest.approx(-0.2, rel=1e-9)
    assert f.t_wall < 0 and 0 < f.wall_velocity_ratio < 1
    assert f.mean(f.f) == pytest.approx(1.0, rel=1e-12)


def test_wedge_field_satisfies_equilibrium():
    f = R.field(0.3, 25.0, 0.2, "nsd", "wedge")
    T = f.table
    h = 1e-4

    def sig(x, z):
        r, th = math.hypot(x, z), math.atan2(x, z)
        Yrt, Ytt, _ = f._sol(th)
        _, k, _ = T.closure3(np.array([Yrt / Ytt]))
        Yrr = float(k[0]) * Ytt
        c, s = math.cos(th), math.sin(th)
        sxx = Yrr * s * s + 2 * Yrt * s * c + Ytt * c * c
        szz = Yrr * c * c - 2 * Yrt * s * c + Ytt * s * s
        sxz = (Yrr - Ytt) * s * c + Yrt * (c * c - s * s)
        return r * np.array([sxx, szz, sxz])

    alpha = math.radians(25.0)
    for r in (0.7, 1.3):
        for frac in (0.2, 0.5, 0.8):
            x0, z0 = r * math.sin(frac * alpha), r * math.cos(frac * alpha)
            dx = (sig(x0 + h, z0) - sig(x0 - h, z0)) / (2 * h)
            dz = (sig(x0, z0 + h) - sig(x0, z0 - h)) / (2 * h)
            assert abs(dx[0] + dz[2]) < 1e-6
            assert abs(dx[2] + dz[1] + 1.0) < 1e-6


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
@pytest.mark.parametrize("model", ["nsd", "no-nsd"])
def test_smooth_limits_of_both_rate_methods(geometry, model):
    geo = hf.Cone(30.0) if geometry == "cone" else hf.Wedge(30.0)
    f = R.field(0.3, 30.0, 0.0, model, geometry, "radial")
    # (b), the slice balance, is the paper's equation itself
    assert R.slice_rate(f, 10.0) == pytest.approx(hf.flow_rate(0.3, model, geometry=geo), rel=1e-12)
    # (a), the perturbation, is HGT with the outlet K
    K = hf.solve(0.3, model, geometry=geo).K_bottom
    V, lam = R.perturbation_rate(f, 10.0)
    assert V == pytest.approx(hf.hgt_flow_rate(K, 10.0, geo), rel=1e-9)
    assert lam == pytest.approx(geo.m * (K - 1), rel=1e-9)


def test_wall_friction_lowers_both_rates():
    Va, Vb = [], []
    for tw in (0.0, 0.1, 0.2):
        f = R.field(0.3, 30.0, tw, "nsd", "wedge")
        Va.append(R.perturbation_rate(f, 10.0)[0])
        Vb.append(R.slice_rate(f, 10.0))
    assert np.all(np.diff(Va) < 0) and np.all(np.diff(Vb) < 0)


@pytest.mark.parametrize(
    "args, needle",
    [
        ((0.3, 30.0, 0.5), "cap"),
        ((0.3, 30.0, -0.1), ">= 0"),
        ((0.3, 95.0, 0.1), "half-angle"),
        ((-0.3, 30.0, 0.1), "mu"),
    ],
)
def test_bad_input(args, needle):
    with pytest.raises(InputError, match=needle):
        R.field(*args)


def test_cli_json_contract(capsys):
    code = main(
        [
            "rough",
            "--mu",
            "0.3",
            "--alpha",
            "30",
            "--phi-w",
            "10",
            "--geometry",
            "wedge",
            "--model",
            "nsd",
            "--json",
        ]
    )
    out, _ = capsys.readouterr()
    assert code == 0
    m = json.loads(out)["models"]["nsd"]
    for key in ("wall_friction_cap", "t_wall", "wall_velocity_ratio"):
        assert key in m
    for meth in ("perturbation", "slice"):
        assert {"V_hat", "C_exact", "C_small_angle"} <= set(m["methods"][meth])


def test_sweep_rows_and_charts(tmp_path, capsys):
    rows = R.sweep(0.3, [20.0, 30.0], [0.0, 0.1, 0.9], models=("nsd",), geometry="wedge")
    assert len(rows) == 6
    bad = [r for r in rows if "error" in r]
    assert len(bad) == 2 and all("cap" in r["error"] for r in bad)  # 0.9 is above the cap
    good = [r for r in rows if "error" not in r]
    assert all(r["C_exact_perturbation"] > 0 and r["C_exact_slice"] > 0 for r in good)
    code = main(
        [
            "rough-chart",
            "--points",
            "3",
            "--out",
            str(tmp_path),
            "--format",
            "png",
            "--geometry",
            "wedge",
        ]
    )
    capsys.readouterr()
    assert code == 0 and sorted(p.name for p in tmp_path.iterdir()) == [
        "hopperflow.json",
        "rough_C.png",
        "rough_field.png",
    ]


def test_cli_sweep_over_alpha_and_wall_friction(tmp_path, capsys):
    out = tmp_path / "rows.csv"
    code = main(
        [
            "rough",
            "--mu",
            "0.3",
            "--alpha",
            "20,30",
            "--wall-friction",
            "0:0.2:2",
            "--geometry",
            "wedge",
            "--model",
            "nsd",
            "--out",
            str(out),
        ]
    )
    capsys.readouterr()
    lines = out.read_text().splitlines()
    assert code == 0 and len(lines) == 5 and lines[0].startswith("model,alpha_deg,tan_phi_w")
    code = main(["rough", "--mu", "0.3", "--alpha", "20,30", "--wall-friction", "0.1", "--json"])
    _, err = capsys.readouterr()
    assert code == 2 and "--json is for one case" in err


def test_no_field_names_the_largest_angle_that_has_one(monkeypatch):
    # fields exist at every angle tried (to 89.9 deg); the message's bisection is checked
    # on a bracket that fails above 37 deg
    real = R._bracket

    def limited(prob, alpha, rho_w, T):
        return (None, None) if alpha > math.radians(37.0) else real(prob, alpha, rho_w, T)

    monkeypatch.setattr(R, "_bracket", limited)
    needle = r"no radial stress field .*largest half-angle with one is 37"
    with pytest.raises(InputError, match=needle):
        R.field(0.3, 45.0, 0.1, "nsd", "wedge")


def test_the_field_figure_says_which_model_friction_and_wall_it_shows():
    from hopperflow.plotting import rough_field_figure

    cap = R.wall_friction_cap(0.3, "no-nsd", "wedge")
    fields = [R.field(0.3, a, 0.5 * cap, "no-nsd", "wedge") for a in (15.0, 30.0)]
    title = rough_field_figure(fields).get_suptitle()
    assert "wedge: no-NSD" in title and r"$\mu$ = 0.3" in title
    assert rf"$\tan\phi_w$ = {0.5 * cap:.3g}" in title and "gravity vertical" in title
    mixed = [R.field(mu, 30.0, 0.1, "nsd", "cone") for mu in (0.3, 1.0)]
    assert r"$\mu$ = 0.3, 1" in rough_field_figure(mixed).get_suptitle()


def test_no_field_just_below_the_cap_is_said_in_the_users_terms():
    # 0.3439 is 0.035 % below mu = 0.3's cap, 0.344019: the shooting finds no field there,
    # which was said only as "the shooting on Y_thth(0) found no field below the root"
    from hopperflow.errors import SolverError
    from hopperflow.stress_field import rough_wall

    with pytest.raises(SolverError, match=r"tan\(phi_w\) = 0\.3439, within 0\.035 % of its cap"):
        rough_wall.field(0.3, 30.0, 0.3439)
