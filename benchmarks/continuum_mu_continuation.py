"""Continuation in the particle friction: how far from a converged solve at one mu the
microstructural model's solution can be followed in mu at a fixed regularisation.

    python benchmarks/continuum_mu_continuation.py [--hopper tall] [--geometry wedge]
        [--wall smooth] [--mu-start 0.3] [--mu-end 1.0] [--eps 0.01] [--eta-min 0.01]

Needs Python >= 3.12 and the continuum extra. The standard matrix's hopper and walls
(``benchmarks/continuum_matrix.py``), NSD: solved at ``--mu-start`` by the solver's own
schedule (no mesh study), then at ``--eps`` and ``--eta-min`` the model's constants (the
solver's ``fem.Constant``s: Sun & Sundaresan's fits at each mu; the walls no-slip or
smooth, whose law does not depend on mu) stepped towards ``--mu-end``: Newton, then the trust
region, from the last converged mu; a step that fails is taken back and halved, one that
converges grows by half, until the step is below 0.01. Prints each step and where it
ended. A probe, not a test: nothing is tuned.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def set_mu(solver, P, mu: float) -> None:
    """The solver's model constants at ``mu``."""
    from hopperflow.continuum.fabric import ModelConstants

    params = dataclasses.replace(P, mu=mu).fabric_parameters()
    k = ModelConstants.of(params, P.nsd)
    for name in ("b1", "b2", "a3", "a4", "c1", "c2", "c3"):
        getattr(solver.k, name).value = getattr(k, name)
    solver.chi.value = float(params.chi)


def main() -> None:
    import mpi4py.MPI  # noqa: F401  (before dolfinx)
    from continuum_matrix import inputs_of

    from hopperflow.continuum.fabric_solver import FabricSolver

    warnings.filterwarnings("ignore", message="the outlet is only")  # the DEM hopper's 8 d
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hopper", default="tall")
    ap.add_argument("--geometry", default="wedge")
    # a rough wall's friction (mu_w = mu) is compiled into its law: not steppable here
    ap.add_argument("--wall", default="smooth", choices=("no-slip", "smooth"))
    ap.add_argument("--mu-start", type=float, default=0.3)
    ap.add_argument("--mu-end", type=float, default=1.0)
    ap.add_argument("--eps", type=float, default=0.01)
    ap.add_argument("--eta-min", type=float, default=0.01)
    a = ap.parse_args()
    P = inputs_of(a.hopper, a.geometry, "nsd", a.mu_start, a.wall)
    P = dataclasses.replace(P, mesh_study=())
    s = FabricSolver(P)
    t0 = time.perf_counter()
    sol = s.solve()
    print(f"mu = {a.mu_start:g}: {sol.stages[-1].C:.4f} ({time.perf_counter() - t0:.0f} s)")
    problem = s._newton("hopperflow_mu_")
    s.eta_min.value = a.eta_min
    s._regularise(a.eps)
    ok, _ = s._solve_with(problem)
    C = s.W_C(s.rates()["out"])[1] if ok else None
    print(f"at eps = {a.eps:g}, eta_min = {a.eta_min:g}: " + (f"C = {C:.4f}" if ok else "failed"))
    mu, step = a.mu_start, 0.1
    while ok and mu < a.mu_end - 1e-9 and step >= 0.01:
        nxt = min(a.mu_end, mu + step)
        start = s.w.x.array.copy()
        set_mu(s, P, nxt)
        t1 = time.perf_counter()
        how, its = s._attempts(problem, start, last_resort=False)
        C = s.W_C(s.rates()["out"])[1] if how else None
        said = f"C = {C:.4f} ({how})" if how else "failed"
        print(f"mu = {nxt:.3f}: {said}, {its} Newton, {time.perf_counter() - t1:.1f} s")
        if how:
            mu, step = nxt, step * 1.5
        else:
            s._set(start)
            set_mu(s, P, mu)
            step /= 2
    print(f"followed to mu = {mu:.3f}")


if __name__ == "__main__":
    main()
