"""The continuum solve's measured errors (numpy only: runs without the continuum extra):
the observed order and Richardson's estimate of a mesh study, the eps and eta_min
changes, their budget, and the axis-fabric comparison where the flow is radial."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hopperflow.continuum import ContinuumInputs
from hopperflow.continuum.comparisons import fabric_axis
from hopperflow.continuum.uncertainty import (
    SAFETY_THREE,
    SAFETY_TWO,
    budget,
    describe,
    eps_error,
    mesh_error,
    observed_order,
)


@pytest.fixture(autouse=True)
def _raise_on_nan():
    old = np.seterr(all="raise")
    yield
    np.seterr(**old)


def _rows(h, W, converged=None):
    converged = converged or [True] * len(h)
    return [{"mesh_size": a, "W": b, "C": None if b is None else b / 10, "converged": c}
            for a, b, c in zip(h, W, converged, strict=True)]  # fmt: skip


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0, 3.0])
@pytest.mark.parametrize("ratios", [(1.5, 1.5), (1.3, 1.7), (2.0, 1.5)])
def test_order_and_richardson_recover_a_power_law(p, ratios):
    # W(h) = W0 + c h^p exactly: the observed order is p at any refinement ratios, and
    # Richardson's W at h = 0 is W0 (Celik et al. 2008, eqs. 3-6)
    h = [0.01, 0.01 * ratios[0], 0.01 * ratios[0] * ratios[1]]
    W0, c = 2.0, 30.0
    W = [W0 + c * x**p for x in h]
    assert observed_order(h, W) == pytest.approx(p, rel=1e-8)
    m = mesh_error(_rows(h[::-1], W[::-1]))  # any order of rows
    assert m["order"] == pytest.approx(p, rel=1e-8)
    assert m["W_richardson"] == pytest.approx(W0, rel=1e-9)
    assert m["C_richardson"] == pytest.approx(W0 / 10, rel=1e-9)
    # the grid convergence index: 1.25 times the error Richardson's estimate gives
    assert m["relative"] == pytest.approx(SAFETY_THREE * abs(W[0] - W0) / W[0], rel=1e-8)


def test_non_monotone_study_has_no_order():
    h, W = [1.0, 1.5, 2.25], [1.00, 1.02, 0.99]
    assert observed_order(h, W) is None
    m = mesh_error(_rows(h, W))
    assert m["order"] is None and m["W_richardson"] is None
    assert m["relative"] == pytest.approx(SAFETY_TWO * 0.03 / 1.00)
    assert "not monotone" in m["method"]


def test_order_outside_the_asymptotic_range_is_said():
    h = [1.0, 1.5, 2.25]
    W = [1.0 + 0.01 * x**6 for x in h]  # order 6: not in the asymptotic range
    m = mesh_error(_rows(h, W))
    assert m["order"] == pytest.approx(6.0) and m["W_richardson"] is None
    assert "outside" in m["method"]


def test_two_meshes_and_unconverged_rows():
    m = mesh_error(_rows([1.0, 2.0, 3.0], [1.0, 1.01, 2.0], [True, True, False]))
    assert m["meshes"] == 2 and m["order"] is None
    assert m["relative"] == pytest.approx(SAFETY_TWO * 0.01)
    assert mesh_error([])["relative"] is None and mesh_error([])["method"] == "no mesh study"
    m = mesh_error(_rows([1.0, 2.0], [1.0, 1.0], [True, False]))
    assert m["relative"] is None and "fewer than two meshes" in m["method"]


def test_a_study_whose_changes_grow_or_vanish_has_no_order():
    h = [1.0, 1.5, 2.25]
    grows = mesh_error(_rows(h, [1.0, 0.99, 0.985]))  # the finer pair changes more
    assert grows["order"] is None and "grows under refinement" in grows["method"]
    assert grows["relative"] == pytest.approx(SAFETY_TWO * 0.01)
    same = mesh_error(_rows(h, [1.0, 1.0, 1.0]))
    assert same["order"] is None and same["relative"] == 0.0
    assert "the same on all three" in same["method"]


def test_rows_that_cannot_count_are_left_out_not_raised_on():
    h = [1.0, 1.5, 2.25]
    for bad in (0.0, -1.0, float("nan"), float("inf"), None):
        m = mesh_error(_rows(h, [1.0, 1.01, bad]))
        assert m["meshes"] == 2 and m["relative"] == pytest.approx(SAFETY_TWO * 0.01)
    # a coarse solve whose eta_min halvings stopped short is at another floor
    rows = _rows(h, [1.0, 1.01, 1.015])
    for r, f, floor in zip(rows, (1.0, 1.5, 2.25), (0.00125, 0.00125, 0.005), strict=True):
        r.update(factor=f, eta_min=floor)
    assert mesh_error(rows)["meshes"] == 2
    # ... and one whose eps schedule settled at another eps (a cold solve's own
    # schedule), at its floor or extrapolated to eta_min = 0 alike
    rows = _rows(h, [1.0, 1.01, 1.015])
    for r, f, eps in zip(rows, (1.0, 1.5, 2.25), (0.01, 0.01, 0.005), strict=True):
        r.update(factor=f, eta_min=0.00125, eps_last=eps, W_eta_min_0=r["W"] + 0.1)
    assert mesh_error(rows)["meshes"] == 2
    rows[1]["eta_min"] = rows[2]["eta_min"] = 0.0025
    m = mesh_error(rows)
    assert m["meshes"] == 2 and "extrapolated to eta_min = 0" in m["method"]


def test_meshes_at_different_floors_are_compared_at_eta_min_zero():
    """Where the coarse meshes' halvings stopped at other floors than the solve's (fewer
    than two at its floor), each mesh's W extrapolated to eta_min = 0 is compared."""
    h = [1.0, 1.5, 2.25]
    W0, c = 2.0, 0.3
    rows = _rows(h, [2.5, 2.6, 2.7])  # at their own floors: not comparable
    for r, f, floor, x in zip(rows, (1.0, 1.5, 2.25), (0.00125, 0.0025, 0.0025), h,
                              strict=True):  # fmt: skip
        r.update(factor=f, eta_min=floor, W_eta_min_0=W0 + c * x**2, C_eta_min_0=None)
    m = mesh_error(rows)
    assert m["meshes"] == 3 and m["order"] == pytest.approx(2.0)
    assert m["W_richardson"] == pytest.approx(W0) and "extrapolated to eta_min = 0" in m["method"]


def _stage(kind, W, converged=True):
    return {"kind": kind, "W": W, "converged": converged}


def test_budget_is_the_root_sum_of_squares_of_what_was_measured():
    stages = [_stage("stokes", 0.1), _stage("eps", 1.0), _stage("eps", 0.99),
              _stage("eps", None, False), _stage("eta_min", 0.98)]  # fmt: skip
    assert eps_error(stages) == pytest.approx(0.01)
    mesh = mesh_error(_rows([1.0, 2.0], [0.98, 0.99]))
    b = budget(stages, 0.98, 0.97, mesh, -0.002)
    assert b["eta_min"] == pytest.approx(0.01 / 0.98)
    assert b["wall_leak"] == pytest.approx(0.002)
    parts = [b["eps"], b["eta_min"], b["mesh"], b["wall_leak"]]
    assert b["total"] == pytest.approx(math.sqrt(sum(x * x for x in parts)))
    # what was not measured is None, left out of the total, and said so
    b = budget(stages[:2], 0.98, None, mesh_error([]), None)
    assert b["eps"] is None and b["total"] is None
    assert describe(b) == "numerical error not measured"
    b = budget(stages, 0.98, None, mesh_error([]), 0.001)
    assert "mesh not measured" in describe(b, C=0.9)
    assert describe(b, C=0.9).startswith("C = 0.9000 +- ")
    # what was left out is said beside the total, and flagged
    assert not b["complete"] and b["missing"] == ["eta_min", "mesh"]
    assert "(without the eta_min, mesh error: not measured)" in describe(b)
    full = budget(stages, 0.98, 0.97, mesh_error(_rows([1.0, 2.0], [0.98, 0.99])), 0.0)
    assert full["complete"] and full["missing"] == []
    # a NaN is not an error estimate: left out, never printed
    b = budget(stages, 0.98, float("nan"), mesh_error([]), float("nan"))
    assert b["eta_min"] is None and b["wall_leak"] is None and "nan" not in describe(b)


def _inputs(geometry="cone"):
    out = {"cone": "outlet", "wedge": "outlet"}[geometry]
    return ContinuumInputs(alpha_deg=30, particle_diameter=0.001, height=0.1,
                           geometry=geometry, model="nsd", mu=0.3, **{out: 0.02})  # fmt: skip


@pytest.mark.parametrize("geometry,m", [("cone", 2.0), ("wedge", 1.0)])
def test_fabric_axis_compares_only_where_the_flow_is_radial(geometry, m):
    r = np.linspace(1.2, 6.0, 60)
    uz = -(r**-m)
    uz[-10:] = uz[-11]  # a plug near the top: not radial there
    closed = 0.1 * (1 - np.exp(-(6.0 - r)))
    A = closed.copy()
    A[-10:] += 0.5  # a large difference where the flow is not radial: not counted
    A[20] += 0.004  # a small one where it is
    prof = {"r_hat": r, "u_z": uz, "A_rr": A}
    radial = {"nsd": {"json": {"r_hat": r, "A_rr": closed}}}
    out = fabric_axis(prof, radial, _inputs(geometry))
    assert out["max_rel_difference"] == pytest.approx(0.004 / closed.max())
    assert out["at_r_hat"] == pytest.approx(r[20])
    assert out["r_hat_range"][1] < r[-10]
    assert fabric_axis({"r_hat": r, "u_z": uz}, radial, _inputs(geometry)) is None


def test_fabric_axis_takes_the_longest_radial_stretch_not_a_passing_exponent():
    # the exponent passes through 2 near the top on its way from 2.6 to 0 (a flat top's
    # plug): those few points are not the radial stretch
    r = np.linspace(1.0, 6.0, 200)
    expo = np.where(r < 4.0, 2.0, np.where(r < 5.0, 2.6, 2.6 - 2.6 * (r - 5.0)))
    uz = -np.exp(-np.concatenate([[0], np.cumsum(expo[1:] * np.diff(np.log(r)))]))
    closed = np.full_like(r, -0.05)
    A = closed.copy()
    A[r > 5.0] = 0.0  # far off where the exponent passes 2 on its way down
    out = fabric_axis({"r_hat": r, "u_z": uz, "A_rr": A},
                      {"nsd": {"json": {"r_hat": r, "A_rr": closed}}}, _inputs())  # fmt: skip
    assert out["r_hat_range"][1] < 4.1 and out["max_rel_difference"] == pytest.approx(0.0)
