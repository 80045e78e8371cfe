"""The continuum solver's inputs, well-posedness window and results, without FEniCSx.

(The finite-element tests are in test_continuum_fem.py and need the continuum extra.)
"""

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs, available, install_hint, well_posed_window
from hopperflow.continuum.result import ContinuumResult, axis_profiles, barker_q
from hopperflow.materials.mu_i import JOP_2006_GLASS_BEADS as GB

BASE = dict(alpha_deg=30.0, outlet=0.02, height=0.1, particle_diameter=0.001)


def test_defaults_and_derived_numbers():
    p = ContinuumInputs(**BASE)
    assert p.half == 0.01 and p.r0 == pytest.approx(0.02) and p.rho_b == pytest.approx(1500)
    assert p.h_outlet == pytest.approx(0.01 / 24)
    assert ContinuumInputs.from_dict(p.to_dict()).to_dict() == p.to_dict()
    assert (p.mu_s, p.mu_2, p.I0) == (GB.mu_s, GB.mu_2, GB.I0)


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"outlet": 0.004}, "grains wide"),
        ({"outlet": -0.02}, "outlet"),
        ({"height": 0.0}, "height"),
        ({"particle_diameter": float("nan")}, "particle diameter"),
        ({"density": -1.0}, "density"),
        ({"phi": 1.2}, "phi"),
        ({"wall": "glue"}, "wall"),
        ({"wall": "coulomb"}, "needs its friction"),
        ({"wall": "coulomb", "wall_friction": -0.1}, "wall friction"),
        ({"wall_friction": 0.3}, "Coulomb wall"),
        ({"mesh_size": 0.005}, "too coarse to resolve the outlet"),
        ({"alpha_deg": 0.0}, "half-angle"),
        ({"surcharge": -5.0}, "surcharge"),
        ({"eps": (0.1, 0.3)}, "decrease"),
        ({"geometry": "sphere"}, "geometry"),
        ({"model": "bingham"}, "unknown model"),
        ({"mu": 0.3}, "mu is an input of the microstructural model"),
        ({"params": {"b1": 0.1}}, "params is an input of the microstructural model"),
        ({"model": "nsd"}, "needs mu"),
        ({"model": "nsd", "mu": -0.2}, "mu (particle friction coefficient) must be >= 0"),
        ({"model": "nsd", "mu": 0.3, "mu_s": 0.4}, "mu_s is a mu(I) constant"),
        ({"model": "nsd", "mu": 0.3, "params": {"q9": 1.0}}, "unknown material parameter"),
        ({"model": "nsd", "mu": 0.3, "params": {"mu": 0.2}}, "cannot override mu"),
        ({"model": "nsd", "mu": 0.3, "mesh_study": (1.0,)}, "distinct numbers in (1, 8]"),
        ({"model": "nsd", "mu": 0.3, "mesh_study": (6.0,)}, "would not resolve the outlet"),
        ({"predictor": "yes"}, "predictor must be true or false"),
        ({"pseudo_transient": 1}, "pseudo_transient must be true or false"),
        ({"top_layer": None}, "top_layer must be true or false"),
        ({"rtol": 0.5}, "rtol must lie in (0, 0.1)"),
        ({"rtol": float("nan")}, "rtol"),
        ({"nonlocal_amplitude": 0.0}, "(the nonlocal amplitude A) must be > 0"),
        ({"nonlocal_amplitude": -0.5}, "(the nonlocal amplitude A) must be > 0"),
        ({"nonlocal_amplitude": float("nan")}, "nonlocal amplitude A"),
        ({"nonlocal_amplitude": 0.48, "xi_max": 0.0}, "xi_max"),
        ({"xi_max": 0.05}, "xi_max is an input of the nonlocal fluidity"),
        ({"fluidity_outlet": "local"}, "fluidity_outlet is an input of the nonlocal"),
        ({"nonlocal_amplitude": 0.48, "fluidity_outlet": "sink"}, "fluidity outlet"),
        ({"nonlocal_amplitude": 0.48, "fluidity_law": "bagnold"}, "local law of the fluidity"),
        ({"fluidity_law": "jop"}, "fluidity_law is an input of the nonlocal"),
        ({"model": "nsd", "mu": 0.3, "nonlocal_amplitude": 0.48}, "no local fluidity"),
        ({"delta_phi": -0.1}, "(phi(I)'s slope delta_phi) must lie in [0, 1)"),
        ({"delta_phi": float("inf")}, "phi(I)'s slope delta_phi"),
        ({"delta_phi": 0.14, "phi_min": 0.7}, "below the solids fraction at rest"),
        ({"delta_phi": 0.14, "phi_min": 0.0}, "(the floor on phi(I)) must lie in (0, 0.6)"),
        ({"phi_min": 0.3}, "phi_min is an input of the dilatancy"),
        ({"model": "nsd", "mu": 0.3, "delta_phi": 0.14}, "its own state variable"),
        ({"delta_phi": 0.14, "nonlocal_amplitude": 0.48}, "one at a time"),
    ],
)
def test_bad_inputs_are_refused_with_the_reason(change, needle):
    with pytest.raises(InputError, match=re.escape(needle)):
        ContinuumInputs(**{**BASE, **change})


def test_the_microstructural_models_inputs():
    from hopperflow import ExtrapolationWarning, sun_sundaresan_parameters
    from hopperflow.continuum.inputs import EPS_FABRIC, EPS_MU_I

    p = ContinuumInputs(**BASE, model="nsd", mu=0.3, params={"c3": 90})
    assert p.nsd and p.mesh_study == (1.5, 2.25) and p.eps == EPS_FABRIC and p.rtol == 5e-3
    assert p.h_outlet == pytest.approx(0.01 / 16)  # the fabric triples the unknowns
    assert p.fabric_parameters() == sun_sundaresan_parameters(0.3, c3=90.0)
    d = p.to_dict()
    assert "mu_s" not in d and d["params"] == {"c3": 90.0} and d["model"] == "nsd"
    assert ContinuumInputs.from_dict(d).to_dict() == d
    mi = ContinuumInputs(**BASE)
    # every model's default mesh study: three meshes at a constant ratio
    assert mi.model == "mu-i" and mi.mesh_study == (1.5, 2.25) and mi.eps == EPS_MU_I
    assert mi.rtol == 1e-3
    # a coarse mesh keeps the default factors that still resolve the outlet (>= 4 elements
    # across its half-width); given factors are checked instead
    coarse = ContinuumInputs(**BASE, mesh_size=0.01 / 8)
    assert coarse.mesh_study == (1.5,)
    with pytest.raises(InputError, match="would not resolve the outlet"):
        ContinuumInputs(**BASE, mesh_size=0.01 / 8, mesh_study=(2.25,))
    assert mi.fabric_parameters() is None and mi.h_outlet == pytest.approx(0.01 / 24)
    with pytest.warns(ExtrapolationWarning, match="outside the fitted range"):
        ContinuumInputs(**BASE, model="no-nsd", mu=1.5)


def test_a_rate_dependence_from_grains_of_another_friction_is_said():
    # the stored sets say the particle friction of the grains their mu(I) was measured on
    from hopperflow.continuum.inputs import other_grains

    said = other_grains("dem-hertz-mu0.1", 0.3)
    assert "dem-hertz-mu0.1, measured on grains of particle friction 0.1" in said
    assert said.endswith("the model is at mu = 0.3: two materials")
    assert other_grains("dem-hertz-mu0.3", 0.3) is None
    # a material's mu(I) name: the set and how it was measured
    from hopperflow.materials.sets import load

    named = load("dem-hertz-mu0.1").mu_i.name
    assert named.startswith("dem-hertz-mu0.1 (") and other_grains(named, 0.3) == said
    assert other_grains("", 0.3) is None  # the glass beads' literature fit: no set
    assert other_grains("not-a-stored-set", 0.3) is None


def test_the_nonlocal_fluiditys_inputs():
    """mu(I)'s nonlocal fluidity: its own eps stages, the length's cap by default the top's
    width, its inputs kept by the result's dict (and a local solve's dict as before)."""
    from hopperflow.continuum.inputs import A_GLASS_BEADS, EPS_NONLOCAL

    p = ContinuumInputs(**BASE, nonlocal_amplitude=A_GLASS_BEADS)
    assert p.eps == EPS_NONLOCAL and p.fluidity_outlet == "local" and p.rtol == 1e-3
    assert p.fluidity_law == "linear" and p.eta_min_start == 0.04
    top_width = 2 * (p.half + p.height * math.tan(p.alpha))
    assert p.xi_max is None and p.xi_cap == pytest.approx(top_width)
    d = p.to_dict()
    assert d["nonlocal_amplitude"] == 0.48 and d["fluidity_outlet"] == "local"
    assert ContinuumInputs.from_dict(d).to_dict() == d
    q = ContinuumInputs(**BASE, nonlocal_amplitude=1.0, xi_max=0.01, fluidity_outlet="zero-flux")
    assert q.xi_cap == 0.01 and ContinuumInputs.from_dict(q.to_dict()).to_dict() == q.to_dict()
    local = ContinuumInputs(**BASE).to_dict()
    assert not {"nonlocal_amplitude", "xi_max", "fluidity_outlet", "fluidity_law"} & set(local)
    assert ContinuumInputs(**BASE).eta_min_start == 0.01
    # a length of the grains larger than the hopper: the fluidity spread over all of it
    with pytest.warns(UserWarning, match="larger than the hopper"):
        ContinuumInputs(**BASE, nonlocal_amplitude=200.0)


def test_a_few_grains_across_warn_that_the_continuum_means_little():
    with pytest.warns(UserWarning, match="grains wide"):
        ContinuumInputs(**{**BASE, "outlet": 0.008})


def test_well_posed_window_of_mu_of_I():
    # Barker et al. (2015): ill posed as I -> 0 and I -> inf, well posed in between;
    # the window's ends are the roots of their criterion
    lo, hi = well_posed_window(GB.mu_s, GB.mu_2, GB.I0)
    assert 0 < lo < hi
    for end in (lo, hi):
        q = barker_q(np.array([end / 1.01, end * 1.01]), GB.mu_s, GB.mu_2, GB.I0)
        assert q[0] * q[1] < 0  # a sign change across each end
    inside = np.logspace(np.log10(lo) + 0.01, np.log10(hi) - 0.01, 50)
    assert np.all(barker_q(inside, GB.mu_s, GB.mu_2, GB.I0) < 0)
    assert (
        barker_q(1e-7, GB.mu_s, GB.mu_2, GB.I0) > 0 and barker_q(1e3, GB.mu_s, GB.mu_2, GB.I0) > 0
    )


def test_axis_profiles_are_the_radial_components():
    p = ContinuumInputs(**BASE)
    z = np.linspace(0.0, 0.1, 11)
    s = {
        "szz": np.linspace(-1.0, 100.0, 11),
        "sxx": np.full(11, 150.0),
        "I": np.full(11, 0.1),
        "uz": -np.ones(11),
        "p": np.full(11, 120.0),
    }
    prof = axis_profiles(s, z, p)
    assert len(prof["K"]) == 10  # the row with sigma_rr <= 0 carries no K
    np.testing.assert_allclose(prof["K"], 150.0 / s["szz"][1:])
    np.testing.assert_allclose(prof["r_hat"], (z[1:] + p.apex_depth) / p.r0)
    np.testing.assert_allclose(prof["sigma_rr_hat"], s["szz"][1:] / (2500 * 9.80665 * p.r0))
    K = prof["K"]
    np.testing.assert_allclose(prof["f"], (K - 1) / (2 * np.sqrt(K)))


def test_the_fields_figure_scales_I_by_the_well_posed_window_not_the_free_surface():
    # issue #23: the I colour scale was set by the free-surface layer (I -> inf as p -> 0)
    # and did not mark the window of Barker et al. (2015)
    from matplotlib.colors import LogNorm

    from hopperflow.continuum.result import fields_figure

    p = ContinuumInputs(**BASE)
    x, z = np.meshgrid(np.linspace(1e-6, 0.06, 30), np.linspace(1e-6, 0.1, 40))
    inertial = 10.0 ** np.linspace(-4.0, 0.0, 40)[:, None] * np.ones_like(x)
    inertial[-2:] = 1e6  # the top's free surface: p -> 0
    grid = {"x": x, "z": z, "speed": np.abs(z - 0.05), "p": 1.0 + z, "I": inertial}
    fig = fields_figure(grid, p)
    lo, hi = well_posed_window(p.mu_s, p.mu_2, p.I0)
    (norm,) = [im.norm for ax in fig.axes for im in ax.images if isinstance(im.norm, LogNorm)]
    assert norm.vmin == pytest.approx(lo / 10) and norm.vmax == pytest.approx(hi * 10)
    bar = [ax for ax in fig.axes if "well posed" in ax.get_xlabel()]
    assert len(bar) == 1 and f"{lo:.2g} < I < {hi:.2g}" in bar[0].get_xlabel()
    ends = sorted(line.get_xdata()[0] for line in bar[0].lines)
    assert ends == pytest.approx([lo, hi])  # the window marked on the colour bar


def test_result_json_round_trip():
    p = ContinuumInputs(**BASE)
    res = ContinuumResult(
        p, 0.2, 0.78, True, {"W": 0.21, "C": 0.79, "method": "x"}, 1e-16, None, 100, 20, 1,
        [{"kind": "eps", "eps": 1.0}], {"r_hat": np.array([1.0, 2.0])}, {"window": [0.01, 0.8]},
        {"solve_s": 1.0}, {"dolfinx": "test"}, "converged",
    )  # fmt: skip
    data = json.loads(json.dumps(res.to_json(), allow_nan=False))
    back = ContinuumResult.from_json(data)
    assert back.to_json() == res.to_json()
    for key in ("inputs", "W", "C", "converged", "eta_min_extrapolated", "mass_balance_rel",
                "dofs", "stages", "axis_profiles"):  # fmt: skip
        assert key in data


def test_without_the_extra_the_command_says_what_it_needs(capsys):
    if available():
        pytest.skip("the continuum extra is installed here")
    argv = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.1"]
    code = main([*argv, "--particle-diameter", "0.001"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "Python >= 3.12" in err and install_hint() in err


class _Dist:
    def __init__(self, text):
        self.text = text

    def read_text(self, name):
        return self.text


@pytest.mark.parametrize(
    "direct_url, hint",
    [
        (None, 'pip install "hopperflow[continuum]"'),  # from the package index
        ('{"url": "https://example.org/hopperflow-0.1.tar.gz", "archive_info": {}}',
         'pip install "hopperflow[continuum]"'),
        ('{"url": "file:///home/me/hopperflow", "dir_info": {"editable": true}}',
         'pip install -e "/home/me/hopperflow[continuum]"'),
        ('{"url": "file:///src/hf%20copy", "dir_info": {}}',
         'pip install "/src/hf copy[continuum]"'),
    ],
)  # fmt: skip
def test_the_install_hint_works_from_a_checkout_and_from_a_package(monkeypatch, direct_url, hint):
    from importlib import metadata

    from hopperflow.continuum import _engine

    monkeypatch.setattr(metadata, "distribution", lambda name: _Dist(direct_url))
    assert _engine.install_hint().startswith(hint)


# ------------------------------------------------------------------ output directories
ARGV = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05",
        "--particle-diameter", "0.001"]  # fmt: skip


def _refused(capsys, out, needle):
    code = main([*ARGV, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_a_directory_of_a_users_files_is_refused_untouched(capsys, tmp_path):
    (tmp_path / "thesis.tex").write_text("precious")
    _refused(capsys, tmp_path, "holds files that are not a hopperflow continuum result")
    assert [p.name for p in tmp_path.iterdir()] == ["thesis.tex"]
    assert (tmp_path / "thesis.tex").read_text() == "precious"


def test_a_dem_run_directory_is_refused_untouched(capsys, tmp_path):
    for name in ("result.json", "timeseries.csv", "profiles.csv"):  # written before manifests
        (tmp_path / name).write_text("{}" if name.endswith("json") else "t\n")
    _refused(capsys, tmp_path, "holds a hopperflow dem-run result, not a continuum one")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "profiles.csv", "result.json", "timeseries.csv"
    ]  # fmt: skip


def test_an_impossible_out_is_refused_before_any_work(capsys, tmp_path):
    (tmp_path / "f").write_text("x")
    _refused(capsys, tmp_path / "f", "is a file")
    _refused(capsys, tmp_path / "f" / "sub", "is a file, not a directory")
    assert [p.name for p in tmp_path.iterdir()] == ["f"]


#: a mesh study's row as the solver writes it
ROW = {"factor": 1.5, "mesh_size": 0.0006, "eta_min": 0.00125, "dofs": 50, "cells": 10,
       "converged": True, "eps": 0.01, "eps_last": 0.01, "W": 0.2, "C": 0.78,
       "W_eta_min_0": None, "C_eta_min_0": None}  # fmt: skip


def _result(**changes):
    p = ContinuumInputs(**BASE)
    res = ContinuumResult(
        p, 0.2, 0.78, True, {"W": 0.21, "C": 0.79, "method": "x"}, 1e-16, None, 100, 20, 1,
        [{"kind": "eps", "eps": 1.0, "eta_min": 0.01, "converged": True, "W": 0.2, "C": 0.78,
          "newton_iterations": 4, "seconds": 0.1}],
        {"r_hat": np.array([1.0, 2.0]), "K": np.array([2.0, 1.9])}, {"window": [0.01, 0.8]},
        {"solve_s": 1.0}, {"dolfinx": "test"}, "converged",
    )  # fmt: skip
    data = res.to_json()
    data.update(changes)
    return data


def test_an_earlier_continuum_result_is_recognised_without_a_manifest(tmp_path):
    from hopperflow.continuum.run import claim

    (tmp_path / "result.json").write_text(json.dumps(_result()))
    (tmp_path / "fields.png").write_bytes(b"png")
    c = claim(tmp_path)
    assert c.holds["kind"] == "continuum"
    assert c.holds["entries"] == ["result.json", "fields.png"]


@pytest.mark.parametrize(
    "change, field",
    [
        ({"W": -0.2}, "field W must be > 0"),
        ({"W": float("nan")}, "field W must be finite"),
        ({"C": "0.78"}, "field C must be a number"),
        ({"converged": "yes"}, "field converged"),
        ({"status": "eps not converged"}, "field status"),
        ({"dofs": -1}, "field dofs"),
        ({"axis_profiles": {"r_hat": [1.0, 2.0], "K": [2.0]}}, "columns of different lengths"),
        ({"axis_profiles": {"r_hat": [1.0, "x"]}}, "field axis_profiles.r_hat[1]"),
        ({"stages": [{"kind": "boil"}]}, "field stages[0].kind"),
        ({"model": "nsd"}, "field model"),
        ({"inputs": {"alpha_deg": 30.0}}, "field inputs are not valid"),
        ({"rigid_fraction": {"fraction": 1.5}}, "field rigid_fraction.fraction"),
        # the mesh study's rows (every model's)
        ({"mesh_study": [{**ROW, "eps_last": "0.01"}]}, "field mesh_study[0].eps_last"),
        ({"mesh_study": [{**ROW, "failure": 3}]}, "field mesh_study[0].failure"),
        ({"mesh_study": [{**ROW, "converged": "yes"}]}, "field mesh_study[0].converged"),
        ({"mesh_study": [{**ROW, "eta_min": -1}]}, "field mesh_study[0].eta_min"),
        ({"mesh_study": [{**ROW, "factor": 0.5}]}, "field mesh_study[0].factor"),
        ({"status": "converged, eps stopped at x"}, "field status"),
    ],
)
def test_a_damaged_or_edited_result_is_refused_naming_the_field(tmp_path, change, field):
    from hopperflow.continuum import load

    (tmp_path / "result.json").write_text(json.dumps(_result(**change)))
    with pytest.raises(InputError, match="damaged or was edited") as err:
        load(tmp_path)
    assert field in str(err.value) and str(tmp_path / "result.json") in str(err.value)
    assert "\n" not in str(err.value)


def test_a_missing_key_and_bad_json_are_refused(tmp_path):
    from hopperflow.continuum import load

    data = _result()
    del data["stages"]
    (tmp_path / "result.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match="field stages is missing"):
        load(tmp_path)
    (tmp_path / "result.json").write_text("{not json")
    with pytest.raises(InputError, match="not a readable JSON file"):
        load(tmp_path)
    (tmp_path / "result.json").write_text(json.dumps(_result()))
    assert load(tmp_path).W == 0.2


def test_compare_without_the_extra_leaves_every_continuum_row_out_with_the_reason():
    if available():
        pytest.skip("the continuum extra is installed here")
    from hopperflow import Hopper, Material
    from hopperflow.compare import compare

    material = Material(particle_diameter=0.001, particle_density=2500.0, particle_friction=0.3)
    c = compare(Hopper.cone(30.0, outlet_diameter=0.02), material, continuum=True)
    for name in ("continuum", "continuum-nsd", "continuum-no-nsd"):
        assert name not in c.theories
        assert install_hint() in c.left_out[name] and "partial" not in c.left_out[name]


def test_compare_leaves_the_three_continuum_rows_out_unless_asked_for():
    from hopperflow import Hopper, Material
    from hopperflow.compare import C_against_mu, compare

    material = Material(particle_diameter=0.001, particle_density=2500.0, particle_friction=0.3)
    c = compare(Hopper.cone(30.0, outlet_diameter=0.02), material)
    for name in ("continuum", "continuum-nsd", "continuum-no-nsd"):
        assert c.left_out[name] == "not asked for (continuum=True: a 2-D finite-element solve)"
    assert not any(k.startswith("continuum") for k in C_against_mu(c))


def test_bad_input_is_refused_even_without_the_extra(capsys, tmp_path):
    argv = ["continuum", "--alpha", "30", "--outlet-diameter", "0.003", "--fill-height", "0.1"]
    code = main([*argv, "--particle-diameter", "0.001", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "grains wide" in err and not (tmp_path / "o").exists()


def test_nothing_outside_the_engine_imports_dolfinx():
    code = (
        "import sys, hopperflow, hopperflow.cli, hopperflow.continuum, "
        "hopperflow.continuum.result, hopperflow.continuum.inputs, hopperflow.compare; "
        "print(any(m.split('.')[0] in ('dolfinx', 'gmsh', 'petsc4py', 'ufl') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_inputs_from_a_geometry_object():
    from hopperflow.geometry import Cone, Wedge

    p = ContinuumInputs.for_geometry(Wedge(25), outlet=0.02, height=0.1, particle_diameter=0.001)
    assert (p.geometry, p.alpha_deg) == ("wedge", 25.0)
    assert ContinuumInputs(**{**BASE, "geometry": Cone(30)}).geometry == "cone"
    with pytest.raises(InputError, match="contradicts"):
        ContinuumInputs(**{**BASE, "geometry": Cone(40)})
    with pytest.raises(InputError, match="half domain"):
        ContinuumInputs(**BASE, half_domain=False)


def fake_dem_run(directory, outlet=0.02, d=0.001, mu=0.3, wall_friction=None):
    """A DEM run directory of a 30-degree cone (written by hopperflow.dem's own writer)."""
    from hopperflow.dem.inputs import DEMInputs
    from hopperflow.dem.result import PROFILES, TIMESERIES, DEMResult, _beverloo_C, save

    p = DEMInputs(mu=mu, alpha_deg=30.0, outlet=outlet, particle_diameter=d,
                  wall_friction=wall_friction)  # fmt: skip
    r = np.linspace(1.2, 3.0, 6)
    prof = {"r_over_r0": r}
    for k in PROFILES:
        prof[k] = np.full_like(r, {"K": 2.2, "A_rr": -0.08, "f": 0.3}.get(k, 0.5))
        prof[f"{k}_err"] = np.full_like(r, 0.01)
    C, C0 = (_beverloo_C(p, 0.4, 1400.0, k) for k in (p.beverloo_k, 0.0))  # as a run's
    res = DEMResult(
        inputs=p, W=0.4, W_err=0.004, C=C, C_err=0.01 * C, C_no_annulus=C0,
        steady_window_s=(0.05, 0.5), steady=True, trend_sigma=0.5, phi_bulk=0.56,
        bulk_density=1400.0, r1_hat=2.3, profiles=prof,
        timeseries={k: np.linspace(0, 1, 5) for k in TIMESERIES}, timings={},
        versions={}, complete=True, status="complete",
    )  # fmt: skip
    return save(res, directory)


def test_dem_runs_of_another_hopper_are_refused_before_any_work(capsys, tmp_path):
    run = fake_dem_run(tmp_path / "run", outlet=0.032, d=0.004)
    code = main([*ARGV, "--dem", str(run), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "another hopper or material (outlet 0.032 against 0.02" in err
    assert not (tmp_path / "o").exists()
    code = main([*ARGV, "--model", "nsd", "--mu", "0.1", "--dem", str(fake_dem_run(
        tmp_path / "run2")), "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "(mu 0.3 against 0.1 here)" in err and not (tmp_path / "o").exists()


def test_the_dilatancys_inputs():
    """phi(I) = phi - delta_phi I, floored at phi_min (default half of phi): I_max where
    the floor is reached; an incompressible solve's dict as before."""
    from hopperflow.continuum.inputs import PHI_MIN_FRACTION

    p = ContinuumInputs(**BASE, delta_phi=0.1385)
    assert p.phi_min == pytest.approx(PHI_MIN_FRACTION * p.phi)
    assert p.I_max == pytest.approx((p.phi - p.phi_min) / 0.1385)
    d = p.to_dict()
    assert d["delta_phi"] == 0.1385 and ContinuumInputs.from_dict(d).to_dict() == d
    assert ContinuumInputs(**BASE, delta_phi=0.0).I_max is None  # no dilatancy, no cap
    assert not {"delta_phi", "phi_min"} & set(ContinuumInputs(**BASE).to_dict())


def test_a_results_notes_carry_the_rate_dependence_from_other_grains():
    # the command line's warning is also in the result's notes (result.json keeps it)
    from hopperflow.continuum import comparisons
    from hopperflow.materials.sets import load

    mi = load("dem-hertz-mu0.1").mu_i
    kw = dict(alpha_deg=30.0, outlet=0.04, height=0.036, particle_diameter=0.004,
              model="nsd", mu=0.3, rate_dependence=True, mu_s=mi.mu_s, mu_2=mi.mu_2,
              I0=mi.I0, mu_i_name=mi.name)  # fmt: skip
    said = [n for n in comparisons.notes(ContinuumInputs(**kw), None, {}) if "two materials" in n]
    assert len(said) == 1 and said[0].startswith("the rate dependence is the mu(I) of")
    same = ContinuumInputs(**{**kw, "mu": 0.1})
    assert not [n for n in comparisons.notes(same, None, {}) if "two materials" in n]
