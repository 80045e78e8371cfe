"""The continuum solver's inputs, well-posedness window and results, without FEniCSx.

(The finite-element tests are in test_continuum_fem.py and need the continuum extra.)
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs, available, well_posed_window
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
    ],
)
def test_bad_inputs_are_refused_with_the_reason(change, needle):
    with pytest.raises(InputError, match=needle):
        ContinuumInputs(**{**BASE, **change})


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
    assert "Python >= 3.12" in err and 'pip install "hopperflow[continuum]"' in err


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
