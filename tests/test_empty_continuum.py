"""The continuum's quasi-steady sequence in ``empty`` (the continuum extra, Python >= 3.12;
coarse meshes): where it solves, what it puts on the hopper's top in the bin, how W(h) is
interpolated and integrated, and that the warm start changes the cost, not the rate."""

import itertools
import json
import os

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

from hopperflow import Hopper, Material
from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs
from hopperflow.continuum.sequence import SequenceSolve, solve_sequence
from hopperflow.empty import MAX_CONTINUUM_SOLVES, empty, rate_between
from hopperflow.stress_field.janssen import jaky_K, janssen

SILO = Hopper.cone(30.0, outlet_diameter=0.032, bin_diameter=0.2, bin_height=0.3,
                   wall_friction=0.3)  # fmt: skip
#: 16 grains across the outlet (a continuum's rate; 4 mm beads would be 8)
BEADS = Material(particle_diameter=0.002, particle_density=2500.0, particle_friction=0.3,
                 internal_friction_angle_deg=30.0)  # fmt: skip
COARSE = {"mesh_size": 0.004}  # 4 elements across the outlet's half-width


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    """PETSc and the JIT do their own floating point (as in test_continuum_fem)."""
    old = np.seterr(all="warn")
    yield
    np.seterr(**old)


@pytest.fixture(scope="module")
def emptying():
    old = np.seterr(all="warn")
    try:
        return empty(SILO, BEADS, fill_mass=12.0, theories=["continuum", "beverloo"],
                     continuum=True, continuum_options=COARSE)  # fmt: skip
    finally:
        np.seterr(**old)


def test_the_sequence_solves_at_most_8_fills_from_the_top_down(emptying):
    d = emptying.theories["continuum"]
    fills = [s["fill_height_m"] for s in d.solves]
    assert len(fills) == MAX_CONTINUUM_SOLVES == 8
    assert fills[0] == pytest.approx(emptying.fill_height) and np.all(np.diff(fills) < 0)
    assert all(s["converged"] for s in d.solves)
    # one solve from the Stokes guess, the transition's (stress-free); every other from
    # an earlier one's field: the bin's with the surcharge raised, the hopper's downwards
    cold = [s for s in d.solves if not s["warm"]]
    assert len(cold) == 1 and cold[0]["fill_height_m"] == pytest.approx(SILO.transition_height)
    assert cold[0]["surcharge_pa"] == 0.0
    assert sum(s["stages"] for s in d.solves if s["warm"]) < 7 * cold[0]["stages"]


def test_in_the_bin_the_top_carries_janssens_stress_at_the_transition(emptying):
    top = SILO.transition_height
    rho_b = emptying.material.bulk_density  # (phi the material's default at mu)
    K = float(jaky_K(30.0))
    for s in emptying.theories["continuum"].solves:
        if s["fill_height_m"] > top * (1 + 1e-12):  # the hopper section under the bin's fill
            z = s["fill_height_m"] - top
            want = float(janssen(z, rho_b, SILO.bin, 0.3, K, True, SILO.g).vertical)
            assert s["height_m"] == pytest.approx(top) and s["surcharge_pa"] > 0
            assert s["surcharge_pa"] == pytest.approx(want, rel=1e-12)
            assert s["surcharge_pa"] < rho_b * SILO.g * z  # the walls carry some of the fill
        else:  # the domain up to the surface, stress-free
            assert s["height_m"] == pytest.approx(s["fill_height_m"])
            assert s["surcharge_pa"] == 0.0


def test_w_between_two_solves_stays_between_their_rates(emptying):
    """PCHIP: monotone between the nodes, no overshoot; the integrated rate is it."""
    d = emptying.theories["continuum"]
    nodes = sorted((s["fill_height_m"], s["W"]) for s in d.solves)
    W_of = rate_between(*zip(*nodes, strict=True))
    assert np.allclose(d.rate, W_of(d.fill_height), rtol=1e-12, atol=0)
    for (h_a, W_a), (h_b, W_b) in itertools.pairwise(nodes):
        W = W_of(np.linspace(h_a, h_b, 401))
        assert W[0] == pytest.approx(W_a) and W[-1] == pytest.approx(W_b)
        assert np.all(W >= min(W_a, W_b) - 1e-12) and np.all(W <= max(W_a, W_b) + 1e-12)
        assert np.all(np.diff(W) * np.sign(W_b - W_a) >= -1e-12)  # the nodes' direction
    assert W_of(0.0) == pytest.approx(nodes[0][1])  # held below the lowest solve


def test_the_time_to_empty_lies_between_the_fill_over_the_largest_and_smallest_rate(emptying):
    d = emptying.theories["continuum"]
    W = [s["W"] for s in d.solves]
    M0 = emptying.fill_mass
    assert M0 / max(W) <= d.time_to_empty <= M0 / min(W)
    assert d.mass[-1] == 0 and np.all(np.diff(d.mass) <= 0)
    assert d.initial_rate == pytest.approx(d.solves[0]["W"], rel=1e-12)


def test_the_warm_start_changes_the_cost_not_the_rate():
    kw = dict(alpha_deg=30.0, outlet=0.032, particle_diameter=0.002, mesh_size=0.004)
    fills = [(0.1455, 1500.0), (0.1455, 0.0), (0.08, 0.0), (0.04, 0.0)]
    inputs = [ContinuumInputs(height=h, surcharge=s, **kw) for h, s in fills]
    warm = solve_sequence(inputs)
    cold = solve_sequence(inputs, warm=False)
    assert [r.warm for r in warm] == [False, True, True, True]
    assert not any(r.warm for r in cold)
    for a, b in zip(warm, cold, strict=True):
        assert a.converged and b.converged
        assert a.W == pytest.approx(b.W, rel=3e-3)  # within the eps test's rtol (1e-3) each
    assert sum(r.newton_iterations for r in warm[1:]) < sum(r.newton_iterations for r in cold[1:])


def test_an_unconverged_solve_is_left_out_and_too_few_leave_the_row_out(monkeypatch):
    import hopperflow.continuum.sequence as seq

    def fake(is_bad):
        def solve(inputs, warm=True, starts=None):
            out = []
            for i, P in enumerate(inputs):  # in the order solved
                bad = is_bad(i, P, max(p.surcharge for p in inputs))
                W = None if bad else 1.0 + P.height
                out.append(SequenceSolve(P.height, P.surcharge, W, not bad, False, 1, 1, 0.0,
                                         "Newton failed" * bad))  # fmt: skip
            return out

        return solve

    # the initial fill's solve (the largest surcharge) fails
    monkeypatch.setattr(seq, "solve_sequence", fake(lambda i, P, top: P.surcharge == top))
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["continuum"], continuum=True)
    d = e.theories["continuum"]
    assert any("not converged, left out: h = 0.345 m" in n for n in d.notes)
    first_good = d.solves[1]["W"]
    assert d.initial_rate == pytest.approx(first_good)  # held from the highest converged
    monkeypatch.setattr(seq, "solve_sequence", fake(lambda i, P, top: i > 0))
    e = empty(SILO, BEADS, fill_mass=12.0, theories=["continuum"], continuum=True)
    assert "1 of 8 continuum solves converged" in e.left_out["continuum"]
    assert "Newton failed" in e.left_out["continuum"] and "continuum" not in e.theories


def test_cli_json_gives_the_solves(capsys):
    argv = ["empty", "--alpha", "30", "--outlet-diameter", "0.032", "--particle-diameter",
            "0.002", "--particle-density", "2500", "--mu", "0.3", "--fill-height", "0.1",
            "--continuum", "--mesh-size", "0.004", "--json"]  # fmt: skip
    code = main(argv)
    out, _ = capsys.readouterr()
    assert code == 0
    data = json.loads(out)
    row = data["theories"]["continuum"]
    fills = [s["fill_height_m"] for s in row["solves"]]
    assert len(fills) == 8 and fills[0] == pytest.approx(0.1)  # no bin: the hopper alone
    assert all(s["surcharge_pa"] == 0.0 for s in row["solves"])
    M0 = data["inputs"]["fill_mass_kg"]
    W = [s["W"] for s in row["solves"]]
    assert M0 / max(W) <= row["time_to_empty_s"] <= M0 / min(W)


CONTINUUM_SILO = ["continuum", "--alpha", "30", "--outlet-diameter", "0.032",
                  "--particle-diameter", "0.002", "--bin-diameter", "0.2", "--bin-height", "0.3",
                  "--wall-friction", "0.3", "--mesh-size", "0.004", "--json"]  # fmt: skip


def test_continuum_on_a_silo_solves_the_hopper_section_under_janssens_stress(capsys):
    code = main([*CONTINUUM_SILO, "--fill-height", "0.3", "--delta", "30"])
    out, _ = capsys.readouterr()
    assert code == 0
    data = json.loads(out)
    P = data["inputs"]
    top = SILO.transition_height
    assert P["height"] == pytest.approx(top) and P["silo"]["fill_height_m"] == 0.3
    rho_b = P["phi"] * P["density"]
    want = janssen(0.3 - top, rho_b, SILO.bin, 0.3, float(jaky_K(30.0)), True, SILO.g).vertical
    assert P["surcharge"] == pytest.approx(float(want), rel=1e-12)
    assert "Janssen's vertical stress at the transition" in P["silo"]["note"]
    code = main([*CONTINUUM_SILO, "--fill-height", "0.3", "--surcharge", "100"])
    out, _ = capsys.readouterr()
    P = json.loads(out)["inputs"]
    assert code == 0 and P["surcharge"] == 100.0 and "--surcharge given" in P["silo"]["note"]
