"""mu(I) with the nonlocal granular fluidity (Kamrin & Koval 2012; Henann & Kamrin 2013)
on FEniCSx (the continuum extra, Python >= 3.12): its local limit is the local law it is
built on, the fluidity is what the local law says where the flow is locally driven, the
length is capped, and the outlet's condition is the one asked for."""

import os

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs, solve
from hopperflow.materials.mu_i import JOP_2006_GLASS_BEADS as GB

# the DEM runs' hopper: a 30-degree cone, D_o = 8 d, d = 4 mm, smooth walls
HOPPER = dict(alpha_deg=30.0, outlet=0.032, height=0.036, particle_diameter=0.004, phi=0.56,
              wall="coulomb", wall_friction=0.0, mesh_study=())  # fmt: skip
B = (GB.mu_2 - GB.mu_s) / GB.I0  # Henann & Kamrin's b: the Jop constants' initial slope


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    """PETSc and the JIT do their own floating point (as in test_continuum_fem)."""
    old = np.seterr(all="warn")
    yield
    np.seterr(**old)


@pytest.fixture(scope="module")
def local_limit():
    """A = 0.01 (the length a hundredth of a grain) and the local linear mu(I) it must
    reduce to: mu = mu_s + b I is Jop's law with I0 -> infinity at the slope b."""
    big = 1e3
    linear = solve(ContinuumInputs(**HOPPER, I0=big, mu_2=GB.mu_s + B * big))
    nonlocal_ = solve(ContinuumInputs(**HOPPER, nonlocal_amplitude=0.01), fields=False)
    return linear, nonlocal_


@pytest.fixture(scope="module")
def nonlocal_glass(tmp_path_factory):
    out = tmp_path_factory.mktemp("ngf") / "ngf"
    return solve(ContinuumInputs(**HOPPER, nonlocal_amplitude=0.48), out), out


def test_a_vanishing_amplitude_is_the_local_linear_mu_of_I(local_limit):
    """Henann & Kamrin (2013), eqs. 1-3: g = g_loc where xi -> 0, g_loc the inverse of
    mu = mu_s + b I: the solve's W is the local law's (measured 1e-4 apart; the two
    regularisations differ at O(eps))."""
    linear, ngf = local_limit
    assert linear.converged and ngf.converged
    assert ngf.W == pytest.approx(linear.W, rel=2e-3)


def test_on_jops_law_a_vanishing_amplitude_is_the_local_mu_of_I():
    """``--fluidity-law jop``: the local law inverted is Jop's own, so that A -> 0 is the
    mu(I) solver's solve (measured 0.12 % apart at A = 0.05 with the DEM grains' law; the
    inverse's regularisation near mu_2 and the amplitude's remainder)."""
    local = solve(ContinuumInputs(**HOPPER), fields=False)
    ngf = solve(ContinuumInputs(**HOPPER, nonlocal_amplitude=0.05, fluidity_law="jop"),
                fields=False)  # fmt: skip
    assert local.converged and ngf.converged
    assert ngf.W == pytest.approx(local.W, rel=3e-3)


def test_the_fluidity_is_the_local_laws_in_the_core_and_creeps_below_yield_at_the_top(
    nonlocal_glass,
):
    """Along the axis at A = 0.48: in the middle of the hopper, where the flow varies over
    lengths long against xi, ``mu = |gamma| / g`` (the stress ratio the solve uses) is the
    local law's ``mu_s + b I`` (measured 0.2-2.8 % above it); near the free top, where
    the local law has a plug, the fluidity spread from below makes it creep below yield,
    ``mu < mu_s`` (Henann & Kamrin's nonlocal creep, absent from any local law); the
    length is capped."""
    res, _ = nonlocal_glass
    assert res.converged, res.status
    prof = res.axis_profiles
    z, H = prof["z"], res.inputs.height
    mu = prof["gamma"] / prof["fluidity"]
    mu_local = GB.mu_s + B * prof["I"]
    middle = (z > 0.3 * H) & (z < 0.7 * H)
    assert middle.sum() > 50 and np.all(np.abs(mu[middle] / mu_local[middle] - 1) < 0.03)
    top = z > 0.97 * H
    assert top.sum() > 3 and np.all(mu[top] < GB.mu_s)
    cap = res.inputs.xi_cap
    assert np.all(prof["xi"] <= cap * (1 + 1e-6)) and np.all(prof["xi"] > 0)


def test_a_stored_nonlocal_result_reads_back_and_one_without_its_length_is_refused(
    nonlocal_glass, tmp_path
):
    import json

    from hopperflow import InputError
    from hopperflow.continuum.validate import check_result

    res, out = nonlocal_glass
    back = continuum.load(out)
    assert back.inputs.to_dict() == res.inputs.to_dict()
    assert back.inputs.to_dict()["xi_max"] is None  # the default cap, recorded as such
    data = json.loads((out / "result.json").read_text())
    del data["axis_profiles"]["xi"]
    with pytest.raises(InputError, match=r"axis_profiles\.xi"):
        check_result(data, tmp_path / "result.json")


def test_nonlocality_lowers_the_rate_of_the_local_law(local_limit, nonlocal_glass):
    """At D_o = 8 d the cooperative length (A d = 1.9 mm against R = 16 mm) spreads the
    fluidity of the fast core into the slow rim: W falls (measured 3.5 % at A = 0.48)."""
    linear, _ = local_limit
    res, _ = nonlocal_glass
    assert res.W < linear.W
    assert res.W > 0.8 * linear.W


def test_the_outlet_condition_is_an_input_and_both_solve():
    """The fluidity's outlet condition (open in the literature): no flux solves too, and
    the two differ by what the result reports (its inputs record which)."""
    P = ContinuumInputs(**HOPPER, nonlocal_amplitude=0.25, fluidity_outlet="zero-flux")
    res = solve(P, fields=False)
    assert res.converged and res.inputs.fluidity_outlet == "zero-flux"


def test_the_command_line_solves_with_the_nonlocal_fluidity(tmp_path, capsys):
    argv = ["continuum", "--alpha", "30", "--outlet-diameter", "0.032", "--fill-height",
            "0.036", "--particle-diameter", "0.004", "--solids-fraction", "0.56",
            "--wall", "coulomb", "--wall-friction", "0", "--mesh-study", "none",
            "--nonlocal", "--json"]  # fmt: skip
    assert main(argv) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert data["inputs"]["nonlocal_amplitude"] == 0.48
    assert data["converged"] and data["C"] > 0


def test_the_local_flows_first_guess_and_the_stokes_one_give_one_solve(monkeypatch):
    """The first guess by the local mu(I) flow at the first eps stage and, where that
    fails, by the Stokes flow lead to the same solve (W to Newton's tolerance at the last
    stage); from the local flow the first coupled stage takes fewer Newton iterations."""
    from hopperflow.continuum.nonlocal_solver import NonlocalSolver

    P = ContinuumInputs(**HOPPER, nonlocal_amplitude=0.48, mesh_size=0.016 / 8)
    local = NonlocalSolver(P).solve()
    monkeypatch.setattr(NonlocalSolver, "local_flow", lambda self: (False, 0))
    stokes = NonlocalSolver(P).solve()
    assert local.stages[-1].W == pytest.approx(stokes.stages[-1].W, rel=1e-8)
    assert local.stages[1].newton_iterations < stokes.stages[1].newton_iterations
