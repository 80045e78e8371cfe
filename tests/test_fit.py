import numpy as np
import pytest

import hopperflow as hf
from hopperflow import InputError
from hopperflow.cli import main
from hopperflow.fit import fit_mu, fit_r1


@pytest.mark.parametrize("mu", [0.05, 0.3, 0.42, 0.8])
@pytest.mark.parametrize("model", ["nsd", "no-nsd"])
def test_fit_recovers_mu_from_C(mu, model):
    for form in ("small-angle", "exact"):
        C = hf.beverloo_coefficient(hf.flow_rate(mu, model), 30.0, form)
        res = fit_mu(C=C, model=model, form=form)
        assert res.value == pytest.approx(mu, abs=1e-8)
        assert res.predicted == pytest.approx(C, rel=1e-12)


def test_fit_recovers_mu_from_W():
    mu = 0.55
    W = hf.discharge_rate(
        hf.flow_rate(mu, "no-nsd"), 2500.0, hf.sun_sundaresan_parameters(mu).phi_c, 0.1, 30.0
    )
    res = fit_mu(W=W, density=2500.0, outlet_diameter=0.1, model="no-nsd")
    assert res.value == pytest.approx(mu, abs=1e-9) and res.target == "W"


def test_fit_recovers_r1():
    C = hf.beverloo_coefficient(hf.flow_rate(0.3, "nsd", r1=23.0), 45.0)
    assert fit_r1(C=C, alpha_deg=45.0).value == pytest.approx(23.0, rel=1e-9)


def test_no_value_in_range():
    # Beverloo's measured C = 0.58 lies below every mu in [0, 1] at r1 = 10
    with pytest.raises(InputError, match=r"no mu in \[0, 1\] fits C_small_angle = 0.58"):
        fit_mu(C=0.58)
    with pytest.raises(InputError, match="exactly one"):
        fit_mu(C=1.4, W=2.0)
    with pytest.raises(InputError, match="needs density and outlet diameter"):
        fit_mu(W=2.0)


def test_cli_fit(capsys):
    C = float(hf.beverloo_coefficient(hf.flow_rate(0.25, "nsd"), 30.0))
    assert main(["fit", "--C", repr(C), "--json"]) == 0
    import json

    assert json.loads(capsys.readouterr().out)["value"] == pytest.approx(0.25, abs=1e-8)
    assert main(["fit", "--C", "0.58"]) == 2
    assert "no mu" in capsys.readouterr().err
    assert main(["fit", "--C", "0.58", "--for", "r1"]) == 0
    assert np.isclose(float(capsys.readouterr().out.split()[2]), 1.0358, atol=1e-3)
