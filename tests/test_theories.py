"""The theory table: every entry takes the same Hopper and Material, its prediction agrees
with the library function it wraps, its C forms are the documented reductions, and the
comparison, its report, its figure, --cite and the README's theory list all read it."""

import dataclasses
import json
import math
import re
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

import hopperflow as hf
from hopperflow import Hopper, Material
from hopperflow.citations import ENTRIES
from hopperflow.cli import main
from hopperflow.compare import compare
from hopperflow.theories import THEORIES, Basis, Prediction, Theory, markdown

CONE = Hopper.cone(30.0, outlet_diameter=0.032, r1=10.0)
WEDGE = Hopper.wedge(30.0, outlet_width=0.032, slot_length=0.5, r1=10.0)
GRAINS = Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3)
README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_entry_is_complete():
    fields = {f.name for f in dataclasses.fields(Hopper)} | {
        f.name for f in dataclasses.fields(Material)
    }
    for name, t in THEORIES.items():
        assert t.name == name and t.label and t.description
        assert t.references and all(k in ENTRIES for k in t.references), name
        assert set(t.needs) <= fields, name


@pytest.mark.parametrize("hopper", [CONE, WEDGE], ids=["cone", "wedge"])
@pytest.mark.parametrize("model", ["nsd", "no-nsd", "hgt"])
def test_a_radial_entry_is_the_radial_model_and_its_C_the_exact_beverloo_form(hopper, model):
    p = THEORIES[model].predict(hopper, GRAINS)
    phi = hf.sun_sundaresan_parameters(0.3).phi_c  # the documented default
    V = hf.flow_rate(0.3, model, r1=10.0, geometry=hopper.geometry)
    W = hf.discharge_rate(V, 2500.0, phi, geometry=hopper.geometry,
                          **{hopper.geometry.outlet_option: 0.032})  # fmt: skip
    assert p.W == pytest.approx(W, rel=1e-14) and p.values["V_hat"] == V
    # with k = 0, W / (rho_b sqrt(g) D^(m+1/2) L) is the geometry's exact C of V_hat
    exact = hopper.geometry.beverloo_coefficient(V, "exact")
    assert p.C_no_annulus == pytest.approx(exact, rel=1e-13)
    # with the empty annulus, the same W over the smaller effective outlet
    m = hopper.geometry.m
    assert p.C == pytest.approx(p.C_no_annulus * (0.032 / (0.032 - 0.006)) ** (m + 0.5))


def test_the_correlations_give_their_own_C():
    for name in ("beverloo", "rose-tanaka", "brown-richards"):
        p = THEORIES[name].predict(CONE, GRAINS)
        assert p.W > 0 and math.isfinite(p.C)
    assert THEORIES["beverloo"].predict(CONE, GRAINS).C == pytest.approx(0.58, rel=1e-14)
    slot = THEORIES["beverloo"].predict(WEDGE, GRAINS)
    assert slot.C == pytest.approx(0.58, rel=1e-14) and "slot form" in slot.assumptions[0]
    # Rose & Tanaka: Beverloo times (tan alpha tan beta_d)^-0.35, beta_d = 45 deg by default
    rt = THEORIES["rose-tanaka"].predict(CONE, GRAINS)
    assert rt.C == pytest.approx(0.58 * math.tan(math.radians(30.0)) ** -0.35, rel=1e-13)
    wider = THEORIES["rose-tanaka"].predict(CONE, GRAINS.replace(stagnant_zone_angle_deg=60.0))
    assert wider.C < rt.C


def test_each_entry_says_why_it_does_not_apply():
    assert THEORIES["rough-nsd"].reason(CONE, GRAINS) == "needs the wall friction (wall_friction)"
    assert "cap" in THEORIES["rough-nsd"].reason(CONE.replace(wall_friction=0.5), GRAINS)
    assert "effective angle" in THEORIES["hgt-delta"].reason(CONE, GRAINS)
    assert "conical" in THEORIES["rose-tanaka"].reason(WEDGE, GRAINS)
    assert (
        THEORIES["nsd"]
        .reason(CONE, Material(particle_diameter=0.004))
        .startswith("needs the particle friction coefficient")
    )
    assert THEORIES["dem"].reason(CONE, GRAINS) == "no DEM run given (dem=[DEMResult, ...])"
    jen = THEORIES["jenike"]
    steep = CONE.replace(wall_friction_angle_deg=40.0)
    assert "below delta" in jen.reason(steep, GRAINS.replace(internal_friction_angle_deg=30.0))


def test_compare_is_a_loop_over_the_table():
    c = compare(CONE, GRAINS)
    order = list(THEORIES)
    assert list(c.theories) == [n for n in order if n in c.theories]  # the table's order
    assert list(c.left_out) == [n for n in order if n in c.left_out]
    assert set(c.theories) | set(c.left_out) == set(THEORIES)
    for name, p in c.theories.items():
        assert p == THEORIES[name].predict(*hf.theories.resolve(CONE, GRAINS))


def test_adding_a_theory_is_one_entry(monkeypatch, capsys, tmp_path):
    """A new entry is predicted by compare, reported, drawn in its style and cited."""

    def predict(hopper, material):
        b = Basis.of(hopper, material)
        return b.rate(0.5 * b.scale, ("half of C = 1",))

    extra = Theory("half", "C = 1/2", "#123456", ":", predict=predict,
                   references=("nedderman_1992",), description="a made-up constant C")  # fmt: skip
    table = MappingProxyType({**THEORIES, "half": extra})
    import hopperflow.cli.compare as cli_compare
    import hopperflow.compare as cmp_mod

    monkeypatch.setattr(cmp_mod, "THEORIES", table)
    monkeypatch.setattr("hopperflow.theories.THEORIES", table)
    c = compare(CONE, GRAINS)
    assert c.theories["half"].C == pytest.approx(0.5)
    curves = cmp_mod.C_against_mu(c, np.linspace(0, 1, 5))
    np.testing.assert_allclose(curves["half"], 0.5)
    fig = cmp_mod.figure(curves, 0.3)
    assert "C = 1/2" in [line.get_label() for line in fig.axes[0].lines]
    cmp_mod.write_report(c, tmp_path / "r", ("png",))
    assert "| half | " in (tmp_path / "r" / "compare.md").read_text()
    argv = ["--cite", "compare", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
            "--particle-diameter", "0.004", "--particle-density", "2500"]  # fmt: skip
    assert main(argv) == 0 and "@book{nedderman_1992" in capsys.readouterr().out
    assert cli_compare  # the command reads the same table


def test_cite_compare_is_what_the_evaluated_theories_cite(capsys):
    base = ["--cite", "compare", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
            "--particle-diameter", "0.004", "--particle-density", "2500"]  # fmt: skip
    main(base)
    plain = set(re.findall(r"@\w+\{(\w+),", capsys.readouterr().out))
    main([*base, "--wall-friction", "0.2", "--delta", "35"])
    more = set(re.findall(r"@\w+\{(\w+),", capsys.readouterr().out))
    assert "brennen_pearce_1978" not in plain and "brennen_pearce_1978" in more
    assert {"jenike_1961", "jenike_1964"} <= more - plain
    assert "lammps_2022" not in more and "dolfinx_2023" not in more  # not asked for


def test_the_readme_lists_the_theories_of_the_table():
    text = README.read_text()
    block = text.split("<!-- theories: start -->\n", 1)[1].split("\n<!-- theories: end -->")[0]
    assert block == markdown(), "README's theory list: paste hopperflow.theories.markdown()"


def test_the_comparison_json_keeps_its_keys_and_adds_both_C_forms(capsys):
    argv = ["compare", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
            "--particle-diameter", "0.004", "--particle-density", "2500", "--json"]  # fmt: skip
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    for t in data["theories"].values():
        assert {"W", "C", "C_no_annulus", "notes", "assumptions"} <= set(t)
        assert t["notes"][: len(t["assumptions"])] == t["assumptions"]
    assert {"r1", "r1_axis", "fill_height", "case"} <= set(data["inputs"])


def test_a_prediction_without_a_rate_is_reported_as_such():
    p = Prediction(None, None, notes=("mass flow",), values={"mass_flow": True})
    assert p.to_dict()["W"] is None and p.to_dict()["mass_flow"] is True
