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

    def recording(problem, comm=None):
        made.append(problem)
        return real(problem, comm)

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


@pytest.mark.parametrize("case", list(CELL_ONLY))
def test_a_model_without_facet_integrals_keeps_dolfinxs_pattern(case, monkeypatch):
    _, made = _solved(CELL_ONLY[case], monkeypatch)
    for problem in made:
        full, compact = _full_and_compact(problem)
        assert compact.nnz == full.nnz


def test_the_pattern_leaves_the_solver_as_it_was(monkeypatch):
    from dolfinx.fem.petsc import create_matrix

    solver, made = _solved(CASES["nsd, Coulomb wedge"], monkeypatch)
    state = solver.w.x.array.copy()
    consts = [np.array(c.value, copy=True) for c in made[0].J._cpp_object.constants]
    A = create_matrix(made[0].J)
    _sparsity.nonzero_pattern(made[0].J, A, solver.comm)
    A.destroy()
    assert np.array_equal(solver.w.x.array, state)
    after = [np.array(c.value) for c in made[0].J._cpp_object.constants]
    assert all(np.array_equal(a, b) for a, b in zip(after, consts, strict=True))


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
