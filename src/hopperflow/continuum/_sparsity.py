"""The Jacobian without its structural zeros: what each Newton iteration factorises.

DOLFINx builds a mixed space's matrix pattern from whole element blocks: every unknown of
a cell is coupled to every other of that cell, and through an interior-facet integral
(the microstructural model's upwind flux of the fabric) to every unknown of the
neighbouring cell. Most of those entries are zero whatever the state: the pressure with
itself and with the fabric, the fabric's three components with each other across a
facet, the velocity of one cell with the velocity and pressure of its neighbour. In the
microstructural model's tall cone at its default mesh (20 837 unknowns) the pattern
holds 1 859 891 entries of which 704 000 can be nonzero; MUMPS factorises the stored
pattern, explicit zeros included, so they cost time at every Newton iteration (there,
0.26 s a factorisation against 0.10 s without them).

:func:`drop_structural_zeros` gives such a problem a matrix with the entries that can be
nonzero only. They are found numerically, once a problem: its Jacobian is assembled at
two random states, every coefficient and constant of the form drawn uniformly in
[0.2, 0.8], and an entry is kept where either is nonzero (and on the diagonal, where
Dirichlet rows put their one). Every entry is a smooth function of those inputs (the
forms have no branch on the state: the upwinding, the positive part of the pressure and
the rate norms are smoothed, and the one conditional, the hoop rate on the axis, is on
the position), so an entry that is zero at a random point is zero everywhere with
probability one; one that vanishes for some constants' values only (a smooth wall's
zero friction, the fabric's transport switched off) is kept, because the constants are
drawn too. Assembly goes into the smaller matrix directly, PETSc told to ignore
insertions outside its pattern (``MAT_NEW_NONZERO_LOCATIONS`` false): those are the
structural zeros. The iterates are the same to round-off (the test suite compares the
two matrices at converged states entry by entry, and the solves' W). Forms with cell
integrals only (mu(I), its nonlocal and dilatant variants) keep DOLFINx's pattern: their
zeros are the pressure block's few, and finding them costs more than it saves (measured
in ``benchmarks/bench_jacobian_pattern.py``, with the saving where it pays).
"""

from __future__ import annotations

import numpy as np

#: Whether problems get the compact matrix (False: DOLFINx's own, for the benchmark's
#: side-by-side runs).
ENABLED = True
#: The random states the pattern is taken from, and the range their values are drawn in.
DRAWS = 2
DRAW_RANGE = (0.2, 0.8)


def nonzero_pattern(form, A, comm=None) -> tuple[np.ndarray, np.ndarray]:
    """The local rows' CSR pattern ``(row pointers, global columns)`` of the entries of
    ``form``'s matrix that are nonzero at :data:`DRAWS` random states (and the
    diagonal); ``A`` is a matrix of DOLFINx's pattern for it, overwritten. The form's
    coefficients and constants are put back as they were."""
    from dolfinx.fem.petsc import assemble_matrix

    cpp = form._cpp_object
    constants, coefficients = cpp.constants, cpp.coefficients
    kept_c = [np.array(c.value, copy=True) for c in constants]
    kept_f = [f.x.array.copy() for f in coefficients]
    rank = 0 if comm is None else comm.rank
    rng = np.random.default_rng([20111205, rank])
    lo, hi = DRAW_RANGE
    keep = None
    try:
        for _ in range(DRAWS):
            for c in constants:
                c.value[...] = rng.uniform(lo, hi, np.shape(c.value))
            for f in coefficients:
                f.x.array[:] = rng.uniform(lo, hi, f.x.array.size)
                f.x.scatter_forward()
            A.zeroEntries()
            assemble_matrix(A, form)
            A.assemble()
            ai, aj, av = A.getValuesCSR()
            keep = (av != 0) if keep is None else keep | (av != 0)
    finally:
        for c, v in zip(constants, kept_c, strict=True):
            c.value[...] = v
        for f, v in zip(coefficients, kept_f, strict=True):
            f.x.array[:] = v
            f.x.scatter_forward()
    rows = np.repeat(np.arange(ai.size - 1), np.diff(ai))
    keep |= aj == rows + A.getOwnershipRange()[0]
    counts = np.bincount(rows[keep], minlength=ai.size - 1)
    return np.concatenate([[0], np.cumsum(counts)]), aj[keep]


def drop_structural_zeros(problem, comm=None):
    """Give a DOLFINx ``NonlinearProblem`` the Jacobian matrix of
    :func:`nonzero_pattern` in place of its own (a no-op with :data:`ENABLED` false, or
    where the problem has a preconditioner matrix); returns the problem."""
    if not ENABLED or problem.P_mat is not None or not hasattr(problem, "_A"):
        return problem  # (``_A``: DOLFINx 0.11's own matrix, replaced here)
    from dolfinx.fem import IntegralType
    from petsc4py import PETSc

    if IntegralType.interior_facet not in problem.J.integral_types:
        return problem  # cell blocks only: too few zeros to pay for finding them

    snes, A = problem.solver, problem.A
    func, args, kargs = snes.getJacobian()[2]
    pi, pj = nonzero_pattern(problem.J, A, comm)
    P = PETSc.Mat().create(comm=A.comm)
    P.setSizes(A.getSizes())
    P.setType(PETSc.Mat.Type.AIJ)
    P.setPreallocationCSR((pi.astype(PETSc.IntType), pj.astype(PETSc.IntType), np.zeros(pj.size)))
    P.setLGMap(*A.getLGMap())
    # insertions outside the pattern (the structural zeros) are dropped, not added
    # (MAT_NEW_NONZERO_LOCATION_ERR must not be set after it: it would allow them again)
    P.setOption(PETSc.Mat.Option.NEW_NONZERO_LOCATIONS, False)
    P.setOptionsPrefix(A.getOptionsPrefix())
    P.assemble()
    snes.setJacobian(func, P, None, args=args, kargs=kargs)
    problem._A = P
    A.destroy()
    return problem
