import math
import warnings

import numpy as np
import pytest

from hopperflow import ExtrapolationWarning, InputError, sun_sundaresan_parameters
from hopperflow.materials.sun_sundaresan import (
    FRICTION_FITS,
    PARAMETER_NAMES,
    friction_fit,
    load_parameter_file,
)


def test_fits_follow_the_table_form():
    # spec §1: x(mu) = x1 exp(x2 mu) + x3, e.g. b1(0.3) = -0.16 e^-1.8 + 0.16
    p = sun_sundaresan_parameters(0.3)
    assert p.b1 == pytest.approx(-0.16 * math.exp(-1.8) + 0.16, rel=1e-15)
    assert p.a3 == pytest.approx(1.57 * math.exp(-1.35) - 1.7, rel=1e-15)
    assert p.phi_c == pytest.approx(0.058 * math.exp(-1.5) + 0.582, rel=1e-15)
    assert (p.c1, p.c2, p.c3, p.alpha) == (-0.52, -2.8, 100.0, 2.0)


def test_limits_of_the_fits():
    # at mu = 0: x1 + x3; for mu -> infinity (x2 < 0 for all): x3
    p0 = sun_sundaresan_parameters(0.0)
    for name, (x1, _, x3) in FRICTION_FITS.items():
        assert getattr(p0, name) == pytest.approx(x1 + x3)
    assert p0.b1 == pytest.approx(0.0, abs=1e-15)  # frictionless: no top-surface friction


def test_arrays_are_elementwise():
    mu = np.linspace(0, 1, 7)
    p = sun_sundaresan_parameters(mu)
    for name in FRICTION_FITS:
        assert np.allclose(getattr(p, name), [friction_fit(name, m) for m in mu], rtol=1e-15)
    assert p.c3 == 100.0


def test_overrides_field_by_field_and_frozen():
    p = sun_sundaresan_parameters(0.3, c3=90.0, b1=0.1)
    assert p.c3 == 90.0 and p.b1 == 0.1 and p.b2 == sun_sundaresan_parameters(0.3).b2
    assert p.replace(a3=0.0).a3 == 0.0
    with pytest.raises(AttributeError):
        p.c3 = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "x", None])
def test_bad_mu(bad):
    with pytest.raises(InputError, match="mu"):
        sun_sundaresan_parameters(bad)


def test_extrapolation_warning():
    with pytest.warns(ExtrapolationWarning, match="outside the fitted range"):
        sun_sundaresan_parameters(1.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sun_sundaresan_parameters(1.0)
        sun_sundaresan_parameters(0.0)


def test_unknown_override_is_refused():
    with pytest.raises(InputError, match="unknown material parameter 'c4'"):
        sun_sundaresan_parameters(0.3, c4=1.0)
    with pytest.raises(InputError, match="finite"):
        sun_sundaresan_parameters(0.3, c3=float("nan"))


def test_chi_closed_form():
    p = sun_sundaresan_parameters(0.3)
    chi = -(p.c2 + math.sqrt(p.c2**2 - 8 * p.c1 * p.c3)) / (2 * p.c3)
    assert p.chi == pytest.approx(chi)
    # chi solves the steady simple-shear fabric balance c3 chi^2 + c2 chi + 2 c1 = 0
    assert p.c3 * chi**2 + p.c2 * chi + 2 * p.c1 == pytest.approx(0, abs=1e-12)


def test_parameter_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("c3 = 90\nb1 = 0.12 # comment\n")
    assert load_parameter_file(f) == {"c3": 90.0, "b1": 0.12}
    assert set(PARAMETER_NAMES) >= {"c3", "b1", "Zc", "phi_c"}


@pytest.mark.parametrize(
    "text, match",
    [
        ("c3 = ", "not valid TOML"),
        ("c9 = 1", "unknown material parameter"),
        ('c3 = "big"', "must be a finite number"),
        ("c3 = nan", "must be a finite number"),
        ("c3 = true", "must be a finite number"),
    ],
)
def test_bad_parameter_file(tmp_path, text, match):
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        load_parameter_file(f)


def test_missing_parameter_file(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_parameter_file(tmp_path / "nope.toml")
