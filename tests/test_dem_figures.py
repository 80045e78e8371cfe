"""Comparison figures that cannot mislead (issue #23, the DEM side), from the stored
reference runs (no LAMMPS): a DEM run is drawn on model curves only where the curves are
for its r1, walls and material, else left off and said so; one Beverloo form per axis,
named in the axis label and the legend, DEM and theories in the same form; the title and
caption state mu, the models, tan phi_w, r1 and the form."""

import math
import types

import pytest

from hopperflow import Hopper, Material
from hopperflow import compare as cmp_mod
from hopperflow.dem import load
from hopperflow.errors import InputError

SMOOTH = "reference:cone-n3000-mu0.3-w0-s1"  # tan phi_w = 0
ROUGH = "reference:cone-n3000-mu0.3-wsame-s1"  # tan phi_w = mu = 0.3
FAST = ["nsd", "beverloo", "dem"]


def _material(**kw):
    return Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3,
                    **kw)  # fmt: skip


def _compare(run, **hopper):
    h = Hopper.cone(30.0, outlet_diameter=0.032, **hopper)
    return cmp_mod.compare(h, _material(), dem=[run], theories=FAST)


def _legend_title(fig) -> str:
    return fig.legends[0].get_title().get_text()


# --- class 1: drawn only on curves of its own r1, walls and material ---------------------
def test_a_run_is_drawn_only_on_curves_at_its_own_r1_and_said_otherwise():
    run = load(SMOOTH)
    far = _compare(run)  # the curves at r1 = 10; the run's free surface at r1 ~ 2.3
    points, notes = cmp_mod.dem_points(far)
    assert points == {}
    assert len(notes) == 1 and "r1/r0 = 2.31" in notes[0] and "r1 = 10" in notes[0]
    assert notes[0] in cmp_mod.caption(far, notes)
    near = _compare(run, r1=run.r1_hat)
    points, notes = cmp_mod.dem_points(near)
    assert notes == []
    ((mu, C, err),) = points.values()
    # drawn at the run's own mu with its own C (k = 1.5, the material's form) and error
    assert mu == run.inputs.mu
    assert C == pytest.approx(run.C, rel=1e-5)
    assert err == pytest.approx(run.C * run.W_err / run.W, rel=1e-5)


def test_a_run_with_rough_walls_is_not_drawn_on_smooth_wall_curves():
    run = load(ROUGH)
    assert run.inputs.mu_wall == pytest.approx(0.3)
    smooth = _compare(run, r1=run.r1_hat)  # no wall friction given: the curves are smooth
    points, notes = cmp_mod.dem_points(smooth)
    assert points == {} and "tan φw = 0.3" in notes[0] and "curves' 0" in notes[0]
    rough = _compare(run, r1=run.r1_hat, wall_friction=0.3)
    points, notes = cmp_mod.dem_points(rough)
    assert len(points) == 1 and notes == []


@pytest.mark.parametrize(
    "hopper, material, word",
    [
        ({"wall_friction": 0.0}, {}, "wall friction"),
        ({}, {"particle_density": 2000.0}, "particle density"),
        ({"outlet_diameter": 0.04}, {}, "outlet"),
    ],
)
def test_a_run_of_another_hopper_or_material_is_refused(hopper, material, word):
    run = load(ROUGH)
    h = Hopper.cone(30.0, **{"outlet_diameter": 0.032, **hopper})
    m = Material(**{"particle_diameter": 0.004, "particle_density": 2500.0,
                    "particle_friction": 0.3, **material})  # fmt: skip
    with pytest.raises(InputError, match=word):
        cmp_mod.compare(h, m, dem=[run], theories=FAST)


# --- class 2: one Beverloo form per axis, named; DEM and theories alike -------------------
@pytest.mark.parametrize("k", [0.0, 1.5])
def test_one_beverloo_form_per_axis_named_in_label_and_legend(tmp_path, k):
    run = load(SMOOTH)
    h = Hopper.cone(30.0, outlet_diameter=0.032, r1=run.r1_hat)
    c = cmp_mod.compare(h, _material(beverloo_k=k), dem=[run], theories=FAST)
    # the DEM row in the form of the theories: k = 0 is the run's own k = 0 number
    assert c.theories["dem"].C == pytest.approx(run.C if k else run.C_no_annulus, rel=1e-5)
    # and the theories' C in the same form: W over the same k-dependent scale
    D, d = 0.032, 0.004
    ratio = ((D - k * d) / D) ** 2.5
    assert c.theories["nsd"].C * ratio == pytest.approx(c.theories["nsd"].C_no_annulus)
    points, _ = cmp_mod.dem_points(c)
    fig = cmp_mod.figure(cmp_mod.C_against_mu(c, [0.0, 0.3, 1.0]), 0.3, points, k=k,
                         geometry=h.geometry)  # fmt: skip
    ax = fig.axes[0]
    assert f"k = {k:g}" in ax.get_ylabel() and r"(D_o - k d)^{5/2}" in ax.get_ylabel()
    assert f"Beverloo's form with k = {k:g}" in _legend_title(fig)


def test_a_wedge_axis_names_the_slot_form():
    label = cmp_mod.beverloo_label(1.5, Hopper.wedge(30.0, 0.024, slot_length=1.0).geometry)
    assert r"L\,(B - k d)^{3/2}" in label and "k = 1.5" in label


def test_rough_chart_draws_dem_and_beverloo_in_the_one_form_asked_for():
    """rough-chart's form: the run's k = 0 C scaled to k = 1.5 is the run's own k = 1.5 C
    (the same W and bulk density), and Beverloo's 0.58 (a k = 1.5 number) is 0.58 there
    and smaller in the k = 0 form."""
    from hopperflow.cli.rough import _form

    run = load(SMOOTH)
    geo = run.inputs.hopper.geometry
    ratio = run.inputs.outlet / run.inputs.particle_diameter
    f15 = _form(types.SimpleNamespace(beverloo_k=1.5, outlet_grains=None), geo, ratio)
    assert f15.scale * run.C_no_annulus == pytest.approx(run.C, rel=1e-5)
    assert f15.measured == pytest.approx(0.58) and "k = 1.5" in f15.ylabel
    f0 = _form(types.SimpleNamespace(beverloo_k=None, outlet_grains=None), geo, ratio)
    assert f0.scale == 1.0 and "k = 0" in f0.ylabel and "k = 0" in f0.caption
    assert f0.measured == pytest.approx(0.58 * ((ratio - 1.5) / ratio) ** 2.5)
    assert "k = 1.5" in f0.measured_label  # the legend says where the number comes from
    with pytest.raises(InputError, match="outlet in particle diameters"):
        _form(types.SimpleNamespace(beverloo_k=1.5, outlet_grains=None), geo, None)


# --- class 3: the title and caption say what is drawn --------------------------------------
def test_title_and_caption_state_mu_models_walls_r1_and_form(tmp_path):
    run = load(ROUGH)
    h = Hopper.cone(30.0, outlet_diameter=0.032, r1=run.r1_hat, wall_friction=0.3)
    c = cmp_mod.compare(h, _material(), dem=[run], theories=FAST)
    paths = cmp_mod.write_report(c, tmp_path / "r", ("png",))
    md = (tmp_path / "r" / "compare.md").read_text(encoding="utf-8")
    html = (tmp_path / "r" / "compare.html").read_text(encoding="utf-8")
    text = cmp_mod.caption(c)
    for words in ("μ = 0.3", "tan φw = 0.3", f"r1 = {run.r1_hat:g}", "models: nsd, beverloo",
                  "Beverloo's form with k = 1.5"):  # fmt: skip
        assert words in text
    assert text in md and text.replace("'", "&#x27;") in html
    assert any(p.suffix == ".png" for p in paths)


def test_dem_compare_states_each_runs_walls_r1_and_the_form():
    from hopperflow.dem.compare import _title

    runs = [load(SMOOTH), load(ROUGH)]
    title = _title(runs)
    for r in runs:
        assert f"tan φw = {r.inputs.mu_wall:g}" in title
        assert f"r1/r0 = {r.r1_hat:.2f}" in title
    assert "k = 0" in title
    assert math.isfinite(runs[0].C_no_annulus)
