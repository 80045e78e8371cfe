"""The continuum solvers' Jacobians without DOLFINx's structural zeros
(hopperflow.continuum._sparsity; the continuum extra): at a converged state every entry
the compact matrix leaves out is zero in the full one and every entry it keeps is the
full one's, for the microstructural model's Newton problems (and the fallbacks'); the
models with cell integrals only keep DOLFINx's pattern; the pattern's random states
leave the solver as it was; and the solve's W is the same either way."""

import os

import numpy as np
import pytest

from hopperflow import continuum

if not continuum.available():
    if "continuum" in os.environ.get("HOPPERFLOW_REQUIRE_EXTRAS", "").split(","):
        raise RuntimeError("HOPPERFLOW_REQUIRE_EXTRAS names continuum, but it is not installed")
    pytest.skip("needs Python >= 3.12 and the continuum extra", allow_module_level=True)

import scipy.sparse as sp

from hopperflow._signals import Interrupts
from hopperflow.continuum import ContinuumInputs, _sparsity
from hopperflow.continuum._engine import modules
from hopperflow.continuum.run import make_solver

dolfinx, ufl, basix_ufl, gmsh, MPI, PETSc = modules()

#: The coarse CI hopper (a 30-degree cone, D_o = 20 d, walls 50 mm high, h = R/8) and
#: the DEM runs' hopper with smooth walls (D_o = 8 d), coarse.
COARSE = dict(alpha_deg=30.0, outlet=0.02, height=0.05, particle_diameter=0.001,
              mesh_size=0.01 / 8, mesh_study=())  # fmt: skip
SMOOTH_DEM = dict(alpha_deg=30.0, outlet=0.032, height=0.036, particle_diameter=0.004,
                  phi=0.56, wall="coulomb", wall_friction=0.0, mesh_size=0.016 / 8,
                  mesh_study=())  # fmt: skip
#: The models whose forms have interior-facet integrals (the fabric's upwind flux): the
#: ones whose Jacobian gets the compact pattern.
CASES = {
    "nsd, Coulomb wedge": dict(
        COARSE, geometry="wedge", model="nsd", mu=0.3, wall="coulomb", wall_friction=0.3
    ),
    "no-nsd, no-slip cone": dict(COARSE, model="no-nsd", mu=0.3),
}
#: Cell integrals only: DOLFINx's own pattern kept (its zeros do not pay for the search).
CELL_ONLY = {
    "mu-i, Coulomb walls": dict(COARSE, wall="coulomb", wall_friction=0.3),
    "nonlocal, smooth walls": dict(SMOOTH_DEM, nonlocal_amplitude=0.48),
    "dilatant, smooth walls": dict(SMOOTH_DEM, delta_phi=0.1385),
}


@pytest.fixture(autouse=True)
def _floating_point_as_usual():
    """PETSc and the JIT do their own floating point (as in test_continuum_fem)."""
    old = np.seterr(all="warn")
    yield
    np.seterr(**old)


def _solved(kwargs, monkeypatch):
    """A converged solver and the Newton problems it made on the way."""
    made = []
    real = _sparsity.drop_structural_zeros

    def recording(problem, form=None, cache=None):
        made.append(problem)
        return real(problem, form, cache)

    monkeypatch.setattr(_sparsity, "drop_structural_zeros", recording)
    intr = Interrupts(MPI.COMM_WORLD)
    with intr:
        solver = make_solver(ContinuumInputs(**kwargs), MPI.COMM_WORLD, None, intr)
        solver.solve()
    return solver, made


def _csr(M):
    ai, aj, av = M.getValuesCSR()
    n = M.getSize()
    return sp.csr_matrix((av, aj, ai), shape=n)


def _full_and_compact(problem):
    """The Jacobian at the iterate in DOLFINx's own pattern and in the problem's."""
    from dolfinx.fem.petsc import assemble_matrix, create_matrix

    bcs = problem.solver.getJacobian()[2][2]["bcs"]
    full = create_matrix(problem.J)
    for M in (full, problem.A):
        M.zeroEntries()
        assemble_matrix(M, problem.J, bcs=bcs, diag=1.0)
        M.assemble()
    out = _csr(full), _csr(problem.A)
    full.destroy()
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_the_compact_jacobian_is_the_full_one_without_its_zeros(case, monkeypatch):
    from hopperflow.continuum.robust import ptc_problem

    solver, made = _solved(CASES[case], monkeypatch)
    solver._picard()  # the fallbacks' own Jacobians too
    ptc_problem(solver)
    assert len(made) >= 3
    for problem in made:
        full, compact = _full_and_compact(problem)
        gap = (full - compact).tocsr()
        gap.eliminate_zeros()
        assert gap.nnz == 0, f"{case}: {gap.nnz} entries left out are not zero"
        # the fabric's facet blocks and the pressure's: most of DOLFINx's pattern
        assert compact.nnz < 0.5 * full.nnz


def test_problems_of_the_same_jacobian_search_for_its_pattern_once(monkeypatch):
    searched = []
    real = _sparsity.nonzero_pattern

    def counting(form, A):
        searched.append(form.module.ffi.string(form.ufcx_form.signature).decode())
        return real(form, A)

    monkeypatch.setattr(_sparsity, "nonzero_pattern", counting)
    solver, made = _solved(CASES["nsd, Coulomb wedge"], monkeypatch)
    solver._trust_region()  # Newton's Jacobian again
    assert len(made) >= 2 and len(searched) == len(set(searched)) < len(made)
    patterns = [p.A.getValuesCSR()[:2] for p in made[:2]]
    assert all(np.array_equal(a, b) for a, b in zip(*patterns, strict=True))


@pytest.mark.parametrize("case", list(CELL_ONLY))
def test_a_model_without_facet_integrals_keeps_dolfinxs_pattern(case, monkeypatch):
    _, made = _solved(CELL_ONLY[case], monkeypatch)
    for problem in made:
        full, compact = _full_and_compact(problem)
        assert compact.nnz == full.nnz


def test_the_pattern_leaves_the_solver_as_it_was(monkeypatch):
    from dolfinx.fem.petsc import create_matrix

    _, made = _solved(CASES["nsd, Coulomb wedge"], monkeypatch)
    cpp = made[0].J._cpp_object
    consts = [np.array(c.value, copy=True) for c in cpp.constants]
    coefs = [f.x.array.copy() for f in cpp.coefficients]
    assert len(coefs) >= 1 and len(consts) >= 3  # the iterate; eps, eta_min, ...
    A = create_matrix(made[0].J)
    _sparsity.nonzero_pattern(made[0].J, A)
    A.destroy()
    assert all(np.array_equal(c.value, v) for c, v in zip(cpp.constants, consts, strict=True))
    assert all(np.array_equal(f.x.array, v) for f, v in zip(cpp.coefficients, coefs, strict=True))


def test_a_form_with_branches_keeps_dolfinxs_pattern():
    """The random states' argument needs forms without branches: a conditional (here in
    an upwind flux across facets) is found, and its problem keeps DOLFINx's matrix."""
    from dolfinx.fem.petsc import NonlinearProblem
    from dolfinx.mesh import create_unit_square

    msh = create_unit_square(MPI.COMM_WORLD, 4, 4)
    V = dolfinx.fem.functionspace(msh, ("DG", 1))
    a, psi = dolfinx.fem.Function(V), ufl.TestFunction(V)
    n = ufl.FacetNormal(msh)
    un = ufl.dot(ufl.as_vector([1.0, 0.5]), n("+"))
    smooth = (a**2 * psi * ufl.dx + (ufl.sqrt(un**2 + 0.01) - un) * ufl.jump(a) * psi("+")
              * ufl.dS)  # fmt: skip
    branchy = smooth + ufl.conditional(ufl.gt(un, 0), un, 0) * ufl.jump(a) * psi("-") * ufl.dS
    assert not _sparsity.has_branches(smooth) and _sparsity.has_branches(branchy)
    assert _sparsity.has_branches(abs(a) * psi * ufl.dx)
    assert _sparsity.has_branches(ufl.sign(a) * psi * ufl.dx)
    for F, compacted in ((smooth, True), (branchy, False)):
        prob = NonlinearProblem(F, a, petsc_options_prefix="test_sparsity_")
        full = prob.A.getInfo()["nz_allocated"]
        _sparsity.drop_structural_zeros(prob, form=F)
        assert (prob.A.getInfo()["nz_allocated"] < full) is compacted
    assert not _sparsity.has_branches(_fabric_residual())


def _fabric_residual():
    """The microstructural model's residual (the coarse Coulomb wedge's), unsolved."""
    intr = Interrupts(MPI.COMM_WORLD)
    with intr:
        return make_solver(
            ContinuumInputs(**CASES["nsd, Coulomb wedge"]), MPI.COMM_WORLD, None, intr
        ).F


def test_the_solve_is_the_same_with_either_pattern(monkeypatch):
    kwargs = CASES["nsd, Coulomb wedge"]
    compact = continuum.solve(ContinuumInputs(**kwargs), fields=False)
    monkeypatch.setattr(_sparsity, "ENABLED", False)
    full = continuum.solve(ContinuumInputs(**kwargs), fields=False)
    assert compact.converged and full.converged
    # the same iterates to round-off: the factorisations differ in their orderings only
    assert compact.W == pytest.approx(full.W, rel=1e-9)
    assert [(s["kind"], s["eps"], s["eta_min"], s["pieces"]) for s in compact.stages] == [
        (s["kind"], s["eps"], s["eta_min"], s["pieces"]) for s in full.stages
    ]
