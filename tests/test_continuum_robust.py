"""The continuum solver converges where it is asked (the continuum extra, Python >= 3.12):
pseudo-transient continuation reaches the continuation's own solution from where Newton
fails, the secant predictor changes the path and not the solution, every result carries
its measured errors, and the standard cases converge at coarse meshes (the rest of the
matrix, and the default meshes, in ``benchmarks/continuum_matrix.py``)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs, solve
from hopperflow.continuum.robust import pseudo_transient
from hopperflow.continuum.solver import HopperSolver

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import continuum_matrix  # the benchmark's matrix: one definition of the cases

COARSE = dict(alpha_deg=30.0, outlet=0.02, height=0.05, particle_diameter=0.001,
              mesh_size=0.01 / 12, mesh_study=())  # fmt: skip


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    old = np.seterr(all="warn")  # PETSc and the JIT do their own floating point
    yield
    np.seterr(**old)


def test_pseudo_transient_reaches_the_continuations_solution_where_newton_fails():
    # the continuation's solution at eps = 0.03, eta_min = 1e-2 ...
    stop = dict(eps=(1.0, 0.3, 0.1, 0.03), rtol=1e-9, eta_min_start=1e-2, eta_min=1e-2)
    ref = solve(ContinuumInputs(**COARSE, **stop), fields=False)
    assert ref.status == "eps not converged" and ref.stages[-1]["eps"] == 0.03  # rtol 1e-9
    # ... from the Stokes guess directly: Newton fails there, Psi-tc gets the same W
    for use_ptc in (False, True):
        s = HopperSolver(ContinuumInputs(**COARSE))
        s.stokes()
        s.eps.value, s.eta_min.value = 0.03, 1e-2
        newton = s._newton(f"test_ptc_{use_ptc}_")
        ok, _ = pseudo_transient(s, newton) if use_ptc else s._solve_with(newton)
        assert ok is use_ptc
    W, _ = s.W_C(s.rates()["out"])
    assert W == pytest.approx(ref.W, rel=1e-9)


def test_a_newton_that_stops_on_a_small_step_away_from_a_solution_has_not_converged():
    # a trust region whose radius is tiny stops on a small step (PETSc's SNORM_RELATIVE)
    # at once, its residual that of the Stokes guess: not converged (as the collapsed
    # radius of a real stage, which stopped so at residuals of 2e-5..1e-4)
    from hopperflow.continuum.robust import residual_norm
    from hopperflow.continuum.solver import SMALL_STEP_RESIDUAL

    s = HopperSolver(ContinuumInputs(**COARSE))  # (it loads MPI before DOLFINx)
    from dolfinx.fem.petsc import NonlinearProblem
    from petsc4py import PETSc

    s.stokes()
    s.eps.value, s.eta_min.value = 0.3, 1e-2
    opts = {**s.newton_options(), "snes_type": "newtontr", "snes_tr_delta0": 1e-14}
    opts.pop("snes_linesearch_type")
    tiny = NonlinearProblem(s.F, s.w, bcs=s.bcs, petsc_options_prefix="test_tiny_tr_",
                            petsc_options=opts)  # fmt: skip
    ok, its = s._solve_with(tiny)
    small_step = PETSc.SNES.ConvergedReason.CONVERGED_SNORM_RELATIVE
    assert tiny.solver.getConvergedReason() == small_step and its == 1
    assert tiny.solver.getFunctionNorm() > 1e3 * SMALL_STEP_RESIDUAL
    assert not ok
    # the stage's own Newton from there converges, far below the bound
    ok, _ = s._solve_with(s._newton("test_tiny_then_ls_"))
    assert ok and residual_norm(s) < 1e-3 * SMALL_STEP_RESIDUAL


def test_the_predictor_changes_the_path_not_the_solution():
    on = solve(ContinuumInputs(**COARSE), fields=False)
    off = solve(ContinuumInputs(**COARSE, predictor=False), fields=False)
    assert "predictor" in {s["method"] for s in on.stages}
    assert "predictor" not in {s["method"] for s in off.stages}
    assert on.W == pytest.approx(off.W, rel=1e-7)
    assert [s["eps"] for s in on.stages] == [s["eps"] for s in off.stages]


def test_every_result_carries_its_measured_errors(capsys):
    # the default mesh study (1.5 h, 2.25 h) on a coarse mesh keeps the factors that
    # still resolve the outlet: here both
    P = ContinuumInputs(**{**COARSE, "mesh_study": None})
    assert P.mesh_study == (1.5, 2.25)
    res = solve(P, fields=False)
    u = res.uncertainty
    assert res.converged and len(res.mesh_study) == 3
    for key in ("eps", "eta_min", "mesh"):
        assert 0 <= u[key] < 0.1, key
    assert u["wall_leak"] == 0.0  # no-slip walls: the velocity is imposed there
    assert u["total"] == pytest.approx(np.sqrt(sum(u[k] ** 2 for k in ("eps", "eta_min", "mesh"))))
    assert u["mesh_study"]["meshes"] == 3
    assert u["mesh_study"]["method"]
    # the coarser meshes solved at the solve's last eps and eta_min (from its field)
    assert not any("failure" in r for r in res.mesh_study)
    assert {r["eps_last"] for r in res.mesh_study} == {res.eps_final}
    assert {r["eta_min"] for r in res.mesh_study} == {res.mesh_study[0]["eta_min"]}
    # the command line says them beside C
    args = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05",
            "--particle-diameter", "0.001", "--mesh-size", str(0.01 / 12)]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("numerical error:"))
    assert "eps" in line and "eta_min" in line and "mesh" in line and "wall leak" in line


def test_the_mesh_studys_coarser_meshes_are_their_own_solves_at_the_same_regularisation(
    monkeypatch,
):
    # each coarser mesh, started from the solve's field at its last eps and eta_min,
    # gives the W of its own solve from the Stokes guess there (the schedule run to that
    # eps, every stage: rtol 1e-9); where Newton fails at once, eta_min's halvings at that
    # eps from their start reach the same W; where they fail too, the row is unconverged
    # and says why, and the mesh error is from the other two meshes
    import dataclasses

    from hopperflow.continuum import solver as S

    P = ContinuumInputs(**{**COARSE, "mesh_study": None})
    res = solve(P, fields=False)
    for row in res.mesh_study[1:]:
        eps = tuple(e for e in P.eps if e >= row["eps_last"])
        at = dataclasses.replace(P, mesh_size=row["mesh_size"], mesh_study=(), eps=eps,
                                 rtol=1e-9, eta_min=row["eta_min"])  # fmt: skip
        cold = solve(at, fields=False)
        assert cold.stages[-1]["eps"] == row["eps_last"]
        assert cold.W == pytest.approx(row["W"], rel=1e-7)

    real = S.HopperSolver._step

    def at_once_fails(self, other):  # the direct attempt refused: the halvings' route
        self._refuse_direct = True
        return real_at(self, other)

    def step(self, problem, kind, eps, eta_min, last_resort=True):
        if getattr(self, "_refuse_direct", False) and eta_min < self.p.eta_min_start:
            self._refuse_direct = False
            return S.Stage(kind, eps, eta_min, False, 0, None, None, 0.0)
        return real(self, problem, kind, eps, eta_min, last_resort)

    real_at = S.HopperSolver.solve_at
    monkeypatch.setattr(S.HopperSolver, "solve_at", at_once_fails)
    monkeypatch.setattr(S.HopperSolver, "_step", step)
    halved = solve(P, fields=False)
    for a, b in zip(res.mesh_study, halved.mesh_study, strict=True):
        assert b["eta_min"] == a["eta_min"] and b["W"] == pytest.approx(a["W"], rel=1e-7)

    def refuse(self, other):
        raise S.NotConverged("Newton did not converge (made to fail by the test)", [])

    monkeypatch.setattr(S.HopperSolver, "solve_at", refuse)
    failed = solve(P, fields=False)
    assert failed.converged and failed.W == res.W
    assert [r["converged"] for r in failed.mesh_study] == [True, False, False]
    assert failed.mesh_study[1]["failure"] == "Newton did not converge (made to fail by the test)"
    assert failed.uncertainty["mesh_study"]["meshes"] == 1
    assert "fewer than two meshes" in failed.uncertainty["mesh_study"]["method"]


def _coarse_matrix():
    for key, case in continuum_matrix.cases(["dem"], ["cone", "wedge"], ["mu-i", "nsd", "no-nsd"]):
        if case[3] in (None, 0.3):  # mu(I) and mu = 0.3 here; the rest in the benchmark
            yield pytest.param(case, id=key)


@pytest.mark.parametrize("case", list(_coarse_matrix()))
def test_the_standard_cases_converge_at_a_coarse_mesh(case):
    # the DEM runs' hopper (30 degrees, D_o = B = 8 d), every model and wall at mu = 0.3,
    # at twice the default mesh size, without the mesh study (the benchmark has it)
    import dataclasses

    P = dataclasses.replace(continuum_matrix.inputs_of(*case, factor=2.0), mesh_study=())
    res = solve(P, fields=False)
    assert res.converged, res.status
    assert res.uncertainty["eps"] < P.rtol
    assert np.isfinite(res.C) and 0.3 < res.C < 3.0


def test_an_eps_stage_that_can_only_confirm_a_settled_W_stops_the_continuation(
    tmp_path, monkeypatch
):
    # this hopper's W moves 0.30 % from eps = 0.1 to 0.03 and 0.076 % to 0.01 (under
    # mu(I)'s rtol, 0.1 %, once): the stage to 0.003 can only confirm it. Made to fail,
    # it is tried whole and in two pieces without the slow fallbacks, and the solve stops
    # at 0.01 and says so; its eps error is still the larger of the last two changes
    from hopperflow.continuum import solver as S
    from hopperflow.continuum.uncertainty import eps_error

    real, tried = S.HopperSolver._step, []

    def failing_below(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        if kind == "eps" and eps < 0.009:
            tried.append((eps, last_resort))
            st.converged = False
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_below)
    res = solve(ContinuumInputs(**COARSE), tmp_path / "stopped", fields=False)
    assert res.converged, res.status
    assert res.status == "converged, eps stopped at 0.01"
    assert any(n.startswith("eps stopped at 0.01 (W changed by 0.076 %") for n in res.notes)
    assert res.eps_final == 0.01 and res.inputs.rtol == 1e-3
    assert tried == [(0.003, False), (pytest.approx(0.003**0.5 * 0.01**0.5), False)]
    floors = [s["eta_min"] for s in res.stages if s["kind"] == "eta_min" and s["converged"]]
    assert floors == [0.005, 0.0025, 0.00125]
    assert {s["eps"] for s in res.stages if s["kind"] == "eta_min"} == {0.01}
    assert res.uncertainty["eps"] == pytest.approx(eps_error(res.stages))
    assert 2e-3 < res.uncertainty["eps"] < 4e-3  # the 0.30 % from 0.1 to 0.03
    assert continuum.load(tmp_path / "stopped").to_json() == res.to_json()

    # where W has not settled over one stage, a failure is a failure
    def failing_from_0_03(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        st.converged = st.converged and not (kind == "eps" and eps < 0.05)
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_from_0_03)
    with pytest.raises(S.NotConverged, match=r"eps stage 0\.03"):
        S.HopperSolver(ContinuumInputs(**COARSE)).solve()


def test_eta_min_halvings_that_fail_stop_at_the_floor_reached_and_say_so(tmp_path, monkeypatch):
    from hopperflow.continuum import solver as S

    real = S.HopperSolver._step

    def failing_below(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        if kind == "eta_min" and eta_min < 0.004:  # 0.005 converges, 0.0025 does not
            st.converged = False
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_below)
    res = solve(ContinuumInputs(**COARSE), tmp_path / "short", fields=False)
    assert res.converged and res.status == "converged, eta_min stopped at 0.005 (target 0.00125)"
    assert any(n.startswith("eta_min stopped at 0.005") for n in res.notes)
    floors = [s["eta_min"] for s in res.stages if s["kind"] == "eta_min" and s["converged"]]
    assert floors == [0.005]
    # W extrapolated from the floors reached: the last eps stage's (0.01) and 0.005, linear
    ex = res.eta_min_extrapolated
    eps_last = [s for s in res.stages if s["kind"] == "eps"][-1]
    assert ex["method"] == "linear in eta_min through the last two"
    assert ex["W"] == pytest.approx(res.W + (res.W - eps_last["W"]), rel=1e-12)
    assert res.uncertainty["eta_min"] == pytest.approx(abs(ex["W"] / res.W - 1))
    # and it reads back as it was written (the status is a converged one)
    assert continuum.load(tmp_path / "short").to_json() == res.to_json()

    # where not even the first halving converges, the floors above the start: W is
    # reported at the start and extrapolated to eta_min = 0 from 0.04, 0.02 and 0.01; the
    # mesh study's coarser mesh stops at the same floor, so that its W counts
    def failing_below_start(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        if kind == "eta_min" and eta_min < 0.01 * (1 - 1e-9):
            st.converged = False
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_below_start)
    P = ContinuumInputs(**{**COARSE, "mesh_study": (1.5,)})
    up = solve(P, tmp_path / "up", fields=False)
    assert up.converged, up.status
    assert up.status == "converged, eta_min stopped at 0.01 (target 0.00125)"
    assert any("0.01 is its start, and the floors 0.02 and 0.04 above it" in n for n in up.notes)
    eta = [(s["eta_min"], s["W"]) for s in up.stages if s["kind"] == "eta_min" and s["converged"]]
    assert [e for e, _ in eta] == [0.02, 0.04, 0.01]
    eps_last = [s for s in up.stages if s["kind"] == "eps" and s["converged"]][-1]
    assert eta[-1][1] == pytest.approx(eps_last["W"], rel=1e-8)  # the start's own solution
    assert up.W == pytest.approx(eta[-1][1], rel=1e-12)
    (_, W4), (_, W2), (_, W1) = sorted(eta, key=lambda t: -t[0])[:3]
    ratio = (W1 - W2) / (W2 - W4)
    assert 0 < ratio < 0.9  # W linear-ish in eta_min: the differences halve
    ex = up.eta_min_extrapolated
    assert ex["method"].startswith("Aitken")
    assert ex["W"] == pytest.approx(W1 + (W1 - W2) * ratio / (1 - ratio), rel=1e-12)
    assert up.uncertainty["eta_min"] == pytest.approx(abs(ex["W"] / up.W - 1))
    study = up.uncertainty["mesh_study"]
    assert study["meshes"] == 2 and study["method"].startswith("two meshes")
    assert continuum.load(tmp_path / "up").to_json() == up.to_json()

    # where eta_min's stages fail either way at the last eps, they run at the eps stage
    # before it, solved again there: W's eps error is its change between the two
    e_last = eps_last["eps"]

    def failing_at_the_last_eps(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        st.converged = st.converged and not (kind == "eta_min" and eps == e_last)
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_at_the_last_eps)
    back = solve(ContinuumInputs(**COARSE), tmp_path / "back", fields=False)
    assert back.converged and back.status == "converged", back.status
    eps = [(s["eps"], s["W"]) for s in back.stages if s["kind"] == "eps" and s["converged"]]
    (e1, W1), (e2, W2), (e3, W3) = eps[-3:]
    assert e2 == e_last and e1 == e3 > e_last and back.eps_final == e3
    assert W3 == pytest.approx(W1, rel=1e-8)  # the stage before's own solution
    note = f"eta_min's stages at eps = {e3:g}, the eps stage before the last ({e_last:g})"
    assert any(n.startswith(note) for n in back.notes), back.notes
    floors = [s["eta_min"] for s in back.stages if s["kind"] == "eta_min" and s["converged"]]
    assert floors == [0.005, 0.0025, 0.00125]
    assert {s["eps"] for s in back.stages if s["kind"] == "eta_min" and s["converged"]} == {e3}
    assert back.uncertainty["eps"] == pytest.approx(max(abs(W2 / W1 - 1), abs(W3 / W2 - 1)))
    assert continuum.load(tmp_path / "back").to_json() == back.to_json()

    # a solve whose every halving fails is not converged
    def failing_all(self, problem, kind, eps, eta_min, last_resort=True):
        st = real(self, problem, kind, eps, eta_min, last_resort=False)
        st.converged = st.converged and kind != "eta_min"
        return st

    monkeypatch.setattr(S.HopperSolver, "_step", failing_all)
    with pytest.raises(S.NotConverged, match="eta_min stage"):
        solve(ContinuumInputs(**COARSE), fields=False)
