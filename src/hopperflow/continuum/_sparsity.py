"""The Jacobian without its structural zeros: what each Newton iteration factorises.

DOLFINx builds a mixed space's matrix pattern from whole element blocks: every unknown of
a cell is coupled to every other of that cell, and through an interior-facet integral
(the microstructural model's upwind flux of the fabric) to every unknown of the
neighbouring cell. Most of those entries are zero whatever the state: the pressure with
itself and with the fabric, the fabric's three components with each other across a
facet, the velocity of one cell with the velocity and pressure of its neighbour. In the
microstructural model's tall cone at its default mesh (20 837 unknowns) the pattern
holds 1 859 891 entries of which 703 988 can be nonzero; MUMPS factorises the stored
pattern, explicit zeros included, so they cost time at every Newton iteration (there,
0.26 s a factorisation against 0.10 s without them).

:func:`drop_structural_zeros` gives such a problem a matrix with the entries that can be
nonzero only. They are found numerically, once a problem: its Jacobian is assembled at
two random states, every coefficient and constant of the form drawn uniformly in
[0.2, 0.8], and an entry is kept where either is nonzero (and on the diagonal, where
Dirichlet rows put their one). Every entry is then an analytic function of those inputs
(the upwinding and the positive part of the pressure are smoothed, and a rate norm
without regularisation is analytic away from a zero rate, a set of measure zero), so an
entry that is zero at a random point is zero everywhere with probability one; one that
vanishes for some constants' values only (the fabric's transport switched off, a
regularisation at zero) is kept, because the constants are drawn too. That argument
needs forms without branches: a form holding a conditional, an absolute value, a
maximum, a minimum or a sign (:func:`has_branches`) keeps DOLFINx's pattern. Assembly
goes into the smaller matrix directly, PETSc told to ignore insertions outside its
pattern (``MAT_NEW_NONZERO_LOCATIONS`` false): those are the structural zeros. The
iterates are the same to round-off (the test suite compares the two matrices at
converged states entry by entry, and the solves' W). Forms with cell integrals only
(mu(I), its nonlocal and dilatant variants) keep DOLFINx's pattern too: their
structural zeros are few or none (mu(I)'s default mesh: 145 869 of 149 291 entries can
be nonzero; the dilatant form, whose mass balance holds the pressure, has none), and
there is nothing to gain (``benchmarks/bench_jacobian_pattern.py`` times every model
with both patterns).
"""

from __future__ import annotations

import numpy as np

#: Whether problems get the compact matrix (False: DOLFINx's own, for the benchmark's
#: side-by-side runs).
ENABLED = True
#: The random states the pattern is taken from, and the range their values are drawn in.
DRAWS = 2
DRAW_RANGE = (0.2, 0.8)


def nonzero_pattern(form, A) -> tuple[np.ndarray, np.ndarray]:
    """The local rows' CSR pattern ``(row pointers, global columns)`` of the entries of
    ``form``'s matrix that are nonzero at :data:`DRAWS` random states (and the
    diagonal); ``A`` is a matrix of DOLFINx's pattern for it, overwritten. The form's
    coefficients and constants are put back as they were."""
    from dolfinx.fem.petsc import assemble_matrix

    cpp = form._cpp_object
    constants, coefficients = cpp.constants, cpp.coefficients
    kept_c = [np.array(c.value, copy=True) for c in constants]
    kept_f = [f.x.array.copy() for f in coefficients]
    rng = np.random.default_rng(20111205)  # the constants the same on every rank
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


def has_branches(form) -> bool:
    """Whether the UFL ``form`` holds a conditional, an absolute value, a maximum, a
    minimum or a sign (UFL's sign is a conditional): where an entry zero at a random
    state may be nonzero at another."""
    from ufl.classes import Abs, Conditional, MaxValue, MinValue
    from ufl.corealg.traversal import unique_pre_traversal

    kinds = (Abs, Conditional, MaxValue, MinValue)
    return any(
        isinstance(node, kinds)
        for integral in form.integrals()
        for node in unique_pre_traversal(integral.integrand())
    )


def drop_structural_zeros(problem, form=None, cache=None):
    """Give a DOLFINx ``NonlinearProblem`` the Jacobian matrix of
    :func:`nonzero_pattern` in place of its own; returns the problem. ``cache`` (a dict
    of one mesh's problems, e.g. a solver's) keeps each pattern by its compiled form's
    signature, so that problems of the same Jacobian (Newton's and the trust region's)
    search once. A no-op with
    :data:`ENABLED` false, for a form with cell integrals only, where ``form`` (the
    problem's UFL residual; without it nothing is dropped) :func:`has_branches`, and
    where the problem has a preconditioner matrix or DOLFINx's problem class is not the
    0.11 one this replaces the matrix of (``_A``)."""
    if not ENABLED or form is None or not hasattr(problem, "_A") or problem.P_mat is not None:
        return problem
    from dolfinx.fem import IntegralType
    from petsc4py import PETSc

    if IntegralType.interior_facet not in problem.J.integral_types:
        return problem  # cell blocks only: few zeros or none, nothing to gain
    if has_branches(form):
        return problem  # the random states' argument does not hold

    snes, A = problem.solver, problem.A
    func, args, kargs = snes.getJacobian()[2]
    J = problem.J
    key = J.module.ffi.string(J.ufcx_form.signature).decode()
    found = cache.get(key) if cache is not None else None
    pi, pj = found if found is not None else nonzero_pattern(J, A)
    if cache is not None:
        cache[key] = (pi, pj)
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
