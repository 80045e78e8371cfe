"""The microstructural model in the 2-D continuum hopper (the continuum extra; CI makes
that environment so these run): the fabric transport alone against a manufactured
solution and the closed-form radial fabric, the UFL model against
hopperflow.constitutive, the reduction to constant-friction mu(I), W converged in eps and
mesh, ranks, and the command line."""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

from hopperflow import constitutive, sun_sundaresan_parameters
from hopperflow.cli import main
from hopperflow.continuum import ContinuumInputs, fabric_in_radial_flow, solve
from hopperflow.continuum._engine import modules
from hopperflow.continuum.fabric import (
    ModelConstants,
    fabric_source,
    fabric_tensor,
    in_plane,
    model_stress,
    spin_tensor,
    transport_residual,
)
from hopperflow.materials.mu_i import JOP_2006_GLASS_BEADS

dolfinx, ufl, basix_ufl, gmsh, MPI, PETSc = modules()
fem = dolfinx.fem

#: The coarse CI hopper: a 30-degree cone, D_o = 20 d, walls 50 mm high, h = R/8.
COARSE = dict(alpha_deg=30.0, outlet=0.02, height=0.05, particle_diameter=0.001)
H_COARSE = 0.01 / 8


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    """PETSc and the JIT do their own floating point (see test_continuum_fem.py)."""
    old = np.seterr(all="warn")
    yield
    np.seterr(**old)


# ------------------------------------------------------------------ the transport alone
def _manufactured_error(n: int, axisymmetric: bool) -> float:
    """L2 error of the DG1 fabric on an n x n mesh of [0.5, 1.5] x [0, 1] (away from the
    axis) for a smooth exact fabric, the source made from it, the exact fabric given on
    the inflow boundary; the flow enters through z = 1 and x = 0.5 with a spin."""
    msh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[0.5, 0.0], [1.5, 1.0]], [n, n])
    V = fem.functionspace(msh, basix_ufl.element("DG", msh.basix_cell(), 1, shape=(3,)))
    a, psi = fem.Function(V), ufl.TestFunction(V)
    x = ufl.SpatialCoordinate(msh)
    u = ufl.as_vector([0.3 + 0.2 * x[1], -1.0 - 0.3 * x[0] ** 2])
    e = ufl.sym(ufl.grad(u))
    hoop = u[0] / x[0] if axisymmetric else 0
    D = ufl.as_tensor([[e[0, 0], e[0, 1], 0], [e[1, 0], e[1, 1], 0], [0, 0, hoop]])
    k = ModelConstants.of(sun_sundaresan_parameters(0.3), nsd=False)
    exact = ufl.as_vector(
        [
            -0.04 * ufl.sin(2 * x[0]) * ufl.cos(x[1]),
            0.02 * ufl.cos(3 * x[1] + x[0]),
            0.05 * ufl.sin(x[0] + 2 * x[1]),
        ]
    )

    def operator(f):
        src = in_plane(ufl, fabric_source(ufl, fabric_tensor(ufl, f), D, spin_tensor(ufl, u), k))
        return ufl.dot(ufl.grad(f), u) - src

    r = x[0] if axisymmetric else 1.0
    n_ = ufl.FacetNormal(msh)
    source = in_plane(ufl, fabric_source(ufl, fabric_tensor(ufl, a), D, spin_tensor(ufl, u), k))
    F = transport_residual(
        ufl, a, psi, u, source + operator(exact), r, n_, ufl.dx, ufl.dS, ufl.ds, exact
    )
    from dolfinx.fem.petsc import NonlinearProblem

    opts = {"snes_rtol": 1e-12, "snes_atol": 1e-14, "ksp_type": "preonly", "pc_type": "lu"}
    prob = NonlinearProblem(F, a, petsc_options_prefix=f"mms{n}{int(axisymmetric)}_",
                            petsc_options=opts)  # fmt: skip
    prob.solve()
    assert prob.solver.getConvergedReason() > 0
    err = fem.form(ufl.inner(a - exact, a - exact) * ufl.dx(metadata={"quadrature_degree": 8}))
    return math.sqrt(MPI.COMM_WORLD.allreduce(fem.assemble_scalar(err), op=MPI.SUM))


@pytest.mark.parametrize("axisymmetric", [False, True], ids=["planar", "axisymmetric"])
def test_the_transport_alone_converges_at_second_order(axisymmetric):
    # upwind DG1 on a smooth solution: order 2 in L2 (k + 1 for k = 1; at least k + 1/2
    # in general, Johnson & Pitkaranta 1986)
    e = [_manufactured_error(n, axisymmetric) for n in (8, 16, 32)]
    orders = [math.log2(e[i] / e[i + 1]) for i in range(2)]
    assert orders[-1] == pytest.approx(2.0, abs=0.25), orders


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_the_transport_along_a_radial_flow_is_the_closed_form(geometry):
    # Sun & Sundaresan (2012): from an isotropic top the fabric of the radial flow is
    # A_rr(r) of the Riccati closed form, with A_33 = -A_rr/2 (cone) or 0 (wedge)
    coarse = fabric_in_radial_flow(geometry, 30, 10.0, 0.3, mesh_size=0.1)
    fine = fabric_in_radial_flow(geometry, 30, 10.0, 0.3, mesh_size=0.05)
    assert fine.error_l2 < 0.6 * coarse.error_l2 and fine.error_l2 < 1e-2  # converging
    assert math.log2(coarse.error_l2 / fine.error_l2) > 1.4
    out = fine.r_hat < 5  # below the top's layer: to the discretisation's accuracy
    scale = np.max(np.abs(fine.A_rr_closed_form))
    np.testing.assert_allclose(fine.A_rr[out], fine.A_rr_closed_form[out], atol=2e-3 * scale)
    np.testing.assert_allclose(fine.A_33[out], fine.A_33_closed_form[out], atol=2e-3 * scale)
    # and in the top's layer, where the fabric grows from the isotropic inflow, within 2 %
    # everywhere on the axis at the default mesh (the refined layer)
    assert fine.error_axis < 0.02
    np.testing.assert_allclose(fine.A_33, fine.A_33_closed_form, atol=0.02 * scale)
    assert fine.r_hat[0] == 1.0 and fine.r_hat[-1] == 10.0


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
@pytest.mark.parametrize(("alpha", "r1", "mu"), [(30, 3.0, 0.3), (15, 10.0, 1.0), (45, 40.0, 0.1)])
def test_the_axis_fabric_meets_the_closed_form_to_2_percent_at_the_default_mesh(
    geometry, alpha, r1, mu
):
    # the top's layer is refined in units of r1 (a strain from the top), so the same
    # accuracy holds for short and tall sectors, narrow and wide, every friction
    res = fabric_in_radial_flow(geometry, alpha, r1, mu)
    assert res.mesh_size == 0.05
    assert res.error_axis < 0.02, res.error_axis


def test_the_prescribed_flow_check_refuses_bad_input():
    from hopperflow import InputError

    with pytest.raises(InputError, match="geometry"):
        fabric_in_radial_flow("sphere", 30, 10.0, 0.3)
    for bad in (dict(r1=1.0), dict(r1=float("nan")), dict(mesh_size=2.0), dict(mu=-0.1)):
        args = {"geometry": "cone", "alpha_deg": 30, "r1": 10.0, "mu": 0.3, **bad}
        with pytest.raises(InputError):
            fabric_in_radial_flow(**args)


# ------------------------------------------------------------------ the model in UFL
class _AtAPoint:
    """``expr_of(*constants)`` compiled once, evaluated at a point for any tensors (the
    constants' values changed in place)."""

    def __init__(self, expr_of, shapes):
        msh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
        self.msh = msh
        self.consts = [fem.Constant(msh, np.zeros(s)) for s in shapes]
        self.ex = fem.Expression(expr_of(*self.consts), np.array([[0.3, 0.3]]))

    def __call__(self, *values):
        for c, v in zip(self.consts, values, strict=True):
            c.value = np.asarray(v, dtype=float)
        return self.ex.eval(self.msh, np.array([0], dtype=np.int32)).reshape(3, 3)


def _random_state(rng, in_plane_only):
    A = rng.normal(scale=0.05, size=(3, 3))
    A = (A + A.T) / 2
    L = rng.normal(size=(3, 3))
    if in_plane_only:  # the solver's tensors: no coupling of the plane to the 33 direction
        A[0, 2] = A[2, 0] = A[1, 2] = A[2, 1] = 0
        L[0, 2] = L[2, 0] = L[1, 2] = L[2, 1] = 0
    A -= np.trace(A) / 3 * np.eye(3)
    return A, L


NAMES = ("b1", "b2", "a3", "a4", "c1", "c2", "c3")


def _constants_of(values):
    return ModelConstants(**dict(zip(NAMES, values, strict=True)))


def test_the_ufl_stress_is_hopperflows_general_stress():
    rng = np.random.default_rng(19)
    at = _AtAPoint(
        lambda p, A, D, *k: model_stress(ufl, p, A, D, _constants_of(k)),
        [(), (3, 3), (3, 3)] + [()] * 7,
    )
    for mu in (0.1, 0.3, 1.0):
        params = sun_sundaresan_parameters(mu)
        for nsd in (True, False):
            k = ModelConstants.of(params, nsd)
            for trial in range(4):
                A, L = _random_state(rng, in_plane_only=trial % 2 == 0)
                D = (L + L.T) / 2
                p = rng.uniform(0.5, 3.0)
                got = at(p, A, D, *(getattr(k, n) for n in NAMES))
                want = constitutive.stress(p, A, D, params, nsd=nsd)
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_the_ufl_fabric_law_is_hopperflows_fabric_rate():
    rng = np.random.default_rng(23)
    params = sun_sundaresan_parameters(0.3)
    k = ModelConstants.of(params, nsd=True)
    at = _AtAPoint(lambda A, D, W: fabric_source(ufl, A, D, W, k), [(3, 3)] * 3)
    for trial in range(6):
        A, L = _random_state(rng, in_plane_only=trial % 2 == 0)
        D, W = (L + L.T) / 2, (L - L.T) / 2
        np.testing.assert_allclose(at(A, D, W), constitutive.fabric_rate(A, L, params), atol=1e-12)


# ------------------------------------------------------------------ the hopper
@pytest.fixture(scope="module")
def coarse_nsd(tmp_path_factory):
    out = tmp_path_factory.mktemp("fabric") / "nsd"
    res = solve(ContinuumInputs(**COARSE, model="nsd", mu=0.3, mesh_size=H_COARSE), out)
    return res, out


def test_the_coarse_cone_converges_and_reports_its_regularisations(coarse_nsd):
    res, out = coarse_nsd
    assert res.converged and res.status == "converged"
    assert res.W > 0 and 0.5 < res.C < 2.0
    data = json.loads((out / "result.json").read_text())
    assert data["model"] == "nsd" and data["inputs"]["mu"] == 0.3
    rf = data["rigid_fraction"]
    assert 0 <= rf["fraction"] <= 1 and rf["eps"] in res.inputs.eps
    # the mesh study: the solve's own mesh and the default's factors that still resolve
    # the outlet at this coarse mesh (1.5; 2.25 would leave under 4 elements across R)
    study = data["mesh_study"]
    assert [row["factor"] for row in study] == [1.0, 1.5] and study[0]["W"] == res.W
    assert study[1]["dofs"] < 0.7 * study[0]["dofs"]  # (1/1.5)^2 = 0.44 in the bulk
    assert abs(study[1]["W"] / study[0]["W"] - 1) < 0.05
    u = data["uncertainty"]
    assert u["mesh_study"]["meshes"] == 2 and u["mesh_study"]["order"] is None
    assert u["mesh"] == pytest.approx(3 * abs(study[1]["W"] / study[0]["W"] - 1))
    # the axis fabric against the closed form where the solved flow is radial
    # (None in this short hopper's coarse solve if no stretch of the axis is radial)
    fa = u["fabric_axis"]
    if fa is not None:
        lo, hi = fa["r_hat_range"]
        assert 0 <= fa["max_rel_difference"] < 0.5 and lo <= fa["at_r_hat"] <= hi
    prof = data["axis_profiles"]
    for key in ("A_rr", "A_33", "eta", "K", "f", "sigma_rr_hat", "r_hat"):
        assert len(prof[key]) == len(prof["r_hat"]) > 100
    assert set(data["radial_models"]) == {"nsd", "no-nsd"}
    for m in data["radial_models"].values():
        assert m["r1"] == pytest.approx(prof["r_hat"][-1], rel=0.01)
    names = sorted(p.name for p in out.iterdir())
    assert names == ["axis_profiles.csv", "axis_profiles.png", "field_grid.csv", "fields.bp",
                     "fields.png", "hopperflow.json", "result.json"]  # fmt: skip
    assert continuum.load(out).to_json() == data


def test_the_axis_fabric_is_the_radial_fabric_where_the_flow_is_radial(coarse_nsd):
    # between the outlet's free fall and the top's layer the axis flow is close to
    # radial: A_rr there relaxes to the same fixed point as the closed form (chi/sqrt3)
    res, _ = coarse_nsd
    prof = res.axis_profiles
    mid = (prof["r_hat"] > 1.5) & (prof["r_hat"] < prof["r_hat"].max() - 0.5)
    A_fixed = sun_sundaresan_parameters(0.3).chi / math.sqrt(3)
    np.testing.assert_allclose(prof["A_rr"][mid], A_fixed, rtol=0.05)
    np.testing.assert_allclose(prof["A_33"][mid], -A_fixed / 2, rtol=0.1)


def _reduction_pair(mu_2=0.38):
    base = dict(COARSE, mesh_size=H_COARSE, eps=(1.0, 0.3, 0.1, 0.03), rtol=1e-9)
    # the same mesh as mu(I)'s: without the fabric's finer top layer; mu_2 > b1: the
    # rate-dependent part of mu(I) added to the quasi-static model's friction b1
    rate = {} if mu_2 == 0.38 else {"rate_dependence": True, "mu_s": 0.38, "mu_2": mu_2}
    fab = solve(ContinuumInputs(**base, model="no-nsd", mu=0.3, params={"b1": 0.38, "b2": 0.0},
                                mesh_study=(), top_layer=False, **rate))  # fmt: skip
    mui = solve(ContinuumInputs(**base, mu_s=0.38, mu_2=mu_2))
    assert fab.status == mui.status == "eps not converged"  # rtol 1e-9: every eps stage run
    pairs = []
    for kinds in (("fabric", "eps"), ("eta_min",)):
        a = [s["W"] for s in fab.stages if s["kind"] in kinds]
        b = [s["W"] for s in mui.stages if s["kind"] in kinds[-1:]]
        assert len(a) == len(b) > 0
        pairs.append((a, b))
    return pairs


def test_without_b2_a3_a4_the_model_is_constant_friction_mu_i(monkeypatch):
    # sigma = p I - p b1 S_hat is the mu(I) solver's stress with mu_s = mu_2 = b1, the
    # same regularisation (|D|_eps = |gamma|_eps / 2): the same W stage by stage (the
    # microstructural model's first eps stage is the one that switches the fabric on).
    # The one difference is S = D - tr(D)/3 I against the mu(I) solver's D: Taylor-Hood's
    # velocity is divergence-free only weakly, so tr D is a discretisation error at a
    # point. With the rate direction taken as D / |D|_eps the two solvers agree to
    # round-off (measured 1e-13): every other term is the same.
    from hopperflow.continuum import fabric_solver

    monkeypatch.setattr(fabric_solver, "rate_direction", lambda ufl, D, mag: D / mag)
    for a, b in _reduction_pair():
        np.testing.assert_allclose(a, b, rtol=1e-10)
    # with the deviator (the model): within 7e-4, measured alike at h = R/8 and R/16
    monkeypatch.undo()
    for a, b in _reduction_pair():
        np.testing.assert_allclose(a, b, rtol=1e-3)


def test_the_rate_dependent_model_without_b2_a3_a4_is_mu_i(monkeypatch):
    # b1 + (mu_2 - mu_s) I/(I0 + I) at b1 = mu_s is Jop's mu(I), regularised as the mu(I)
    # solver regularises it: the same W stage by stage (the rate direction D/|D|_eps, as
    # above), here where the rate-dependent part is 0.26 at large I. The two forms are
    # equal algebraically (|D|_eps cancels), not operation by operation, so the two
    # Newtons stop at iterates within their tolerance of each other: measured 3e-9
    from hopperflow.continuum import fabric_solver

    monkeypatch.setattr(fabric_solver, "rate_direction", lambda ufl, D, mag: D / mag)
    for a, b in _reduction_pair(mu_2=0.64):
        np.testing.assert_allclose(a, b, rtol=1e-7)


def test_the_rate_dependence_slows_the_discharge_and_is_stored(coarse_nsd, tmp_path):
    # the friction only grows with I: at the same quasi-static model a lower W, the more
    # so the larger mu_2 - mu_s; the inputs (the mu(I) set named) in result.json
    res, _ = coarse_nsd
    out = tmp_path / "rate"
    rated = solve(ContinuumInputs(**COARSE, model="nsd", mu=0.3, mesh_size=H_COARSE,
                                  rate_dependence=True, mesh_study=()), out)  # fmt: skip
    assert rated.converged and rated.W < res.W
    data = json.loads((out / "result.json").read_text())
    P = data["inputs"]
    jop = JOP_2006_GLASS_BEADS  # the default set
    assert P["rate_dependence"] is True and P["mu_i_name"] == jop.name
    assert (P["mu_s"], P["mu_2"], P["I0"]) == (jop.mu_s, jop.mu_2, jop.I0)
    assert continuum.load(out).to_json() == data
    assert "rate_dependence" not in res.inputs.to_dict()  # a quasi-static solve: as before


def test_the_mesh_studys_coarser_mesh_is_its_own_cold_solve_at_the_same_regularisation(
    coarse_nsd,
):
    # started from the solve's field interpolated, at its last eps and eta_min: the W the
    # coarser mesh's own solve from the Stokes guess gives there (its eps schedule run to
    # the same eps, every stage: rtol 1e-9)
    res, _ = coarse_nsd
    row = res.mesh_study[1]
    assert "failure" not in row and row["eps_last"] == res.eps_final
    assert row["eta_min"] == res.mesh_study[0]["eta_min"]
    eps = tuple(e for e in res.inputs.eps if e >= row["eps_last"])
    at = dict(eps=eps, rtol=1e-9, eta_min=row["eta_min"], mesh_study=())
    cold = solve(ContinuumInputs(**COARSE, model="nsd", mu=0.3, mesh_size=row["mesh_size"], **at))
    assert cold.stages[-1]["eps"] == row["eps_last"] and cold.stages[-1]["converged"]
    assert cold.W == pytest.approx(row["W"], rel=1e-7)


def test_W_is_converged_in_eps_below_the_converged_stage(coarse_nsd):
    res, _ = coarse_nsd
    eps = [s["eps"] for s in res.stages if s["kind"] == "eps"]
    smaller = ContinuumInputs(**COARSE, model="nsd", mu=0.3, mesh_size=H_COARSE,
                              eps=(1.0, *eps, eps[-1] / 2), rtol=1e-9, mesh_study=())  # fmt: skip
    res2 = solve(smaller)
    assert abs(res2.W / res.W - 1) < 2e-3


def test_the_same_W_on_one_and_two_ranks(tmp_path, coarse_nsd):
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent))
    if mpiexec is None:
        pytest.skip("no mpiexec beside this Python")
    res, _ = coarse_nsd
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "hopperflow", "continuum", "--model", "nsd"]
    cmd += ["--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05"]
    cmd += ["--particle-diameter", "0.001", "--mesh-size", str(H_COARSE), "--mesh-study", "none"]
    cmd += ["--json", "--out", str(tmp_path / "mpi")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["ranks"] == 2 and data["W"] == pytest.approx(res.W, rel=1e-7)
    assert data["rigid_fraction"]["fraction"] == pytest.approx(
        res.rigid_fraction["fraction"], abs=1e-9
    )


def test_the_wedge_converges_with_coulomb_walls():
    res = solve(ContinuumInputs(**{**COARSE, "geometry": "wedge"}, model="no-nsd", mu=0.3,
                                mesh_size=H_COARSE, wall="coulomb", wall_friction=0.3,
                                mesh_study=()))  # fmt: skip
    assert res.converged and res.W_per_length == res.W
    assert abs(res.wall_flux_rel) < 0.02 and abs(res.mass_balance_rel) < 1e-10
    assert set(res.radial_models) == {"nsd", "no-nsd"}


# ------------------------------------------------------------------ the command line
@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--mu", "0.3"], "--mu belongs to the microstructural model"),
        (["--model", "nsd"], "needs --mu"),
        (["--model", "visco"], "unknown model"),
        (["--model", "nsd", "--mu", "0.3", "--mesh-study", "x"], "--mesh-study"),
        (["--mesh-study", "0.5"], "--mesh-study '0.5': give distinct coarsening factors"),
        (["--mesh-study", "1.5,1.5"], "--mesh-study '1.5,1.5': give distinct"),
        (["--mesh-study", "inf"], "--mesh-study 'inf'"),
        (["--model", "nsd", "--mu", "-0.1"], "mu (particle friction coefficient)"),
        (["--rate-dependence"], "mu(I) is rate-dependent already"),
    ],
)
def test_the_command_refuses_what_the_model_does_not_take(extra, needle, capsys, tmp_path):
    argv = ["continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05"]
    code = main([*argv, "--particle-diameter", "0.001", "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_a_materials_mu_i_constants_are_refused_by_the_microstructural_model(capsys, tmp_path):
    # a case file's [material.mu_i] is mu(I)'s: with --model nsd it would be dropped unsaid
    case = tmp_path / "c.toml"
    case.write_text("[hopper]\nhalf_angle_deg = 30.0\noutlet_diameter_m = 0.02\n"
                    "fill_height_m = 0.05\n[material]\nparticle_diameter_m = 0.001\n"
                    "[material.mu_i]\nmu_s = 0.4\nmu_2 = 0.6\ni0 = 0.3\n")  # fmt: skip
    out = tmp_path / "o"
    code = main(["continuum", "--case", str(case), "--model", "nsd", "--mu", "0.3",
                 "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "[material.mu_i]" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_compare_rows_are_entries_of_the_theory_table():
    # compare --continuum: continuum-nsd and continuum-no-nsd are entries of THEORIES that
    # solve the same ContinuumInputs (from_domain) as the continuum command
    from hopperflow import Hopper, Material
    from hopperflow.theories import THEORIES

    hopper = Hopper.cone(30.0, outlet_diameter=0.02, fill_height=0.05)
    material = Material(particle_diameter=0.001, particle_density=2500.0, solids_fraction=0.6,
                        particle_friction=0.3)  # fmt: skip
    row = THEORIES["continuum-nsd"].predict(hopper, material, mesh_size=H_COARSE)
    direct = solve(ContinuumInputs(**COARSE, model="nsd", mu=0.3, mesh_size=H_COARSE,
                                   mesh_study=()))  # fmt: skip
    assert row.W == pytest.approx(direct.W, rel=1e-9)
    assert "with NSD (mu = 0.3)" in row.assumptions[0] and THEORIES["continuum-nsd"].at_one_mu
    # the row's error is the solve's measured numerical error (with its mesh study)
    assert row.C_err is not None and 0 < row.C_err < 0.2 * row.C
    assert any(n.startswith("numerical error +- ") and "mesh" in n for n in row.notes)
    from hopperflow.compare import _c_cell

    assert _c_cell(row) == f"{row.C:.4f} ± {row.C_err:.2g}"
    assert THEORIES["continuum-no-nsd"].reason(hopper, material.replace(particle_friction=None))


# ------------------------------------------------------------- beside a DEM run's maps
def test_dem_compare_draws_the_continuum_maps_beside_the_dem_run(tmp_path, capsys):
    from hopperflow.continuum.result import load as load_continuum
    from hopperflow.continuum.result import load_grid
    from hopperflow.dem import load as load_dem
    from hopperflow.dem.plots import _continuum_maps, continuum_figure

    run = "reference:cone-n3000-mu0.3-wsame-s1"  # the DEM runs' hopper: 30 deg, 8 d, 4 mm
    out = tmp_path / "c"
    argv = ["continuum", "--model", "nsd", "--mu", "0.3", "--alpha", "30", "--outlet-diameter",
            "0.032", "--fill-height", "0.036", "--particle-diameter", "0.004",
            "--mesh-size", "0.003", "--mesh-study", "none", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    grid = load_grid(out)
    assert {"x", "z", "speed", "p", "A_xx", "A_xz", "A_zz"} <= set(grid)
    inside = np.isfinite(grid["speed"])
    assert inside.mean() > 0.3 and np.all(np.isfinite(grid["p"][inside]))
    # the map's A_rr (projected on the direction from the virtual apex) is A_zz on the
    # axis: there it is the axis profile's A_rr at the same height
    cres = load_continuum(out)
    dem = load_dem(run)
    maps = _continuum_maps(grid, dem.inputs.apex_depth)
    mid = maps["x"].shape[1] // 2
    z_axis, a_axis = maps["z"][:, mid] / 1e3, maps["A_rr"][:, mid]
    prof = cres.axis_profiles
    z_prof = np.asarray(prof["r_hat"]) * dem.inputs.r0 - dem.inputs.apex_depth
    # below the top's layer, where the fabric grows from isotropic over a few mm (the
    # mesh's finer layer reaches 26 mm down here): the map's column nearest the axis is
    # half a grid cell off it
    ok = np.isfinite(a_axis) & (z_axis > 0.004) & (z_axis < 0.022)
    np.testing.assert_allclose(
        a_axis[ok], np.interp(z_axis[ok], z_prof[::-1], np.asarray(prof["A_rr"])[::-1]),
        atol=2e-3,
    )  # fmt: skip
    fig = continuum_figure(dem, cres, grid)
    assert "continuum maps" in fig.get_suptitle() and "nsd" in fig.get_suptitle()
    png = tmp_path / "f.png"
    assert main(["dem", "compare", run, "--continuum", str(out), "--out", str(png)]) == 0
    assert png.stat().st_size > 0
    # a damaged field grid is refused in one line, nothing drawn
    (out / "field_grid.csv").write_text("x,z,speed\n0.1,0.2\n")
    capsys.readouterr()
    bad = tmp_path / "g.png"
    assert main(["dem", "compare", run, "--continuum", str(out), "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "field_grid.csv" in err and "damaged" in err and len(err.splitlines()) == 1
    assert not bad.exists()
    # the directory holds this nsd solve: a solve of other inputs does not replace it
    # unsaid; --force does
    other = [a if a != "nsd" else "no-nsd" for a in argv]
    assert main(other) == 2
    err = capsys.readouterr().err.strip()
    assert "holds a continuum solve of other inputs (model 'nsd' there" in err
    assert load_continuum(out).inputs.model == "nsd"
    assert main([*other, "--force"]) == 0
    assert load_continuum(out).inputs.model == "no-nsd"


def test_compares_grain_scale_row_solves_the_rate_dependent_model_at_the_materials_mu_i():
    # ``compare --grain-scale``'s ``continuum-nsd-mi``: the hopper's solve with NSD and the
    # material set's mu(I) as its rate dependence (here coarse, no mesh study), said so;
    # a plain quasi-static solve's dict has no rate_dependence (a stored solve's as before)
    from hopperflow import Hopper, Material
    from hopperflow.case import material_set_kwargs
    from hopperflow.compare import compare
    from hopperflow.materials.sets import load as load_set
    from hopperflow.theories import continuum as rows

    hopper = Hopper.cone(30.0, outlet_diameter=0.032, fill_height=0.036, wall_friction=0.0)
    grains = Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3,
                      **material_set_kwargs("dem-hertz-mu0.3", {}))  # fmt: skip
    row = rows.predict(hopper, grains, model="nsd-rate", mesh_size=0.016 / 8, mesh_study=())
    assert any(load_set("dem-hertz-mu0.3").mu_i.describe() in a for a in row.assumptions)
    assert any("rate dependence" in a and "with NSD" in a for a in row.assumptions)
    c = compare(hopper, grains, theories=["continuum-nsd-mi"])
    assert "not asked for (grain_scale=True" in c.left_out["continuum-nsd-mi"]


def test_a_rate_dependence_measured_on_other_grains_is_warned(capsys, tmp_path):
    # dem-hertz-mu0.1's mu(I) was measured on grains of particle friction 0.1: with the
    # model at --mu 0.3 it would mix two materials (under --strict: refused, nothing run)
    argv = ["continuum", "--alpha", "30", "--outlet-diameter", "0.032", "--fill-height", "0.036",
            "--particle-diameter", "0.004", "--model", "nsd", "--mu", "0.3", "--rate-dependence",
            "--material", "dem-hertz-mu0.1", "--strict", "--out", str(tmp_path / "o")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "measured on grains of particle friction 0.1" in err and "mu = 0.3" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()
