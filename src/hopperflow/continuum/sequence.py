"""A quasi-steady sequence of continuum solves: the steady hopper at a falling fill, each
solve started from the previous one's field.

The fill's surface falls slowly against the time a grain takes to cross the hopper, so
the rate at each fill is taken as the steady rate of that fill (the quasi-steady
assumption of every emptying theory; Nedderman, *Statics and Kinematics of Granular
Materials*, Cambridge University Press, 1992, ch. 10). A solve starts from an earlier
one's field (by default the one before; ``starts`` picks it): the same mesh with another
surcharge, or a shorter one, onto which that solution is interpolated (DOLFINx's
non-matching interpolation, Baratta et al. 2023, doi:10.5281/zenodo.10447666; the new
mesh stretched in height into the old domain, top to top, the outlet's neighbourhood
kept: :meth:`~hopperflow.continuum.solver.HopperSolver.transfer`) and the solve starts
there, at the final
``eta_min`` and one eps stage above where the previous solve stopped
(:meth:`~hopperflow.continuum.solver.HopperSolver.solve_from`), instead of the Stokes
guess and the whole continuation. Where that start fails the solve is repeated from the
Stokes guess (said in its record); a solve that still does not converge is recorded
with its reason, never with a rate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from .inputs import ContinuumInputs


@dataclass(frozen=True)
class SequenceSolve:
    """One steady solve of a quasi-steady sequence.

    Attributes
    ----------
    height : float
        The solved domain's height above the outlet [m] (its flat top).
    surcharge : float
        The normal stress on that top [Pa].
    W : float or None
        The rate [kg/s; kg/(s m) for a wedge] at the final ``eta_min``; None where the
        solve did not converge.
    converged : bool
        Newton converged at every stage and W stopped changing with eps.
    warm : bool
        Started from the previous solve's field (False: from the Stokes guess).
    stages, newton_iterations : int
        The continuation stages run (the Stokes guess included) and their Newton
        iterations (a failed warm start's included).
    seconds : float
        Wall time of the solve, meshing included.
    reason : str
        Why it did not converge, or why a warm start was repeated cold ('' otherwise).
    """

    height: float
    surcharge: float
    W: float | None
    converged: bool
    warm: bool
    stages: int
    newton_iterations: int
    seconds: float
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "height_m": self.height,
            "surcharge_pa": self.surcharge,
            "W": self.W,
            "converged": self.converged,
            "warm": self.warm,
            "stages": self.stages,
            "newton_iterations": self.newton_iterations,
            "seconds": self.seconds,
            "reason": self.reason,
        }


def solve_sequence(inputs, *, warm: bool = True, starts=None, comm=None) -> list[SequenceSolve]:
    """Solve each of ``inputs`` (:class:`ContinuumInputs` of one model) in turn, each from
    the field of an earlier converged solve with ``warm`` (else each from the Stokes
    guess, the cold sequence): ``starts[i]``, the index of the solve ``i`` starts from
    (``None``: the Stokes guess; default the one before), or the last converged one where
    that did not converge. Returns one :class:`SequenceSolve` per input, in order."""
    from .._signals import Interrupts
    from ..errors import InputError
    from ._engine import modules

    inputs = list(inputs)
    if not inputs or not all(isinstance(p, ContinuumInputs) for p in inputs):
        raise InputError("solve_sequence takes a list of ContinuumInputs")
    if len({p.model for p in inputs}) > 1:
        raise InputError("a sequence's solves share one model")
    starts = [i - 1 if i else None for i in range(len(inputs))] if starts is None else starts
    if len(starts) != len(inputs) or any(j is not None and not 0 <= j < i
                                         for i, j in enumerate(starts)):  # fmt: skip
        raise InputError("starts must give, per solve, an earlier solve's index or None")
    MPI = modules()[4]
    comm = MPI.COMM_WORLD if comm is None else comm
    out, done, last = [], {}, None
    with Interrupts(comm) as intr:
        for i, P in enumerate(inputs):
            previous = None if not warm or starts[i] is None else done.get(starts[i], last)
            record, solver = _one(P, previous, comm, intr)
            out.append(record)
            if record.converged:
                done[i] = last = solver
    return out


def _one(P, previous, comm, intr):
    """One solve (warm from ``previous`` where given, cold where that fails)."""
    from .run import make_solver
    from .solver import NotConverged

    t0 = time.perf_counter()
    stages = its = 0
    why = ""
    if previous is not None:
        solver = make_solver(P, comm, None, intr)
        try:
            sol = solver.solve_from(previous, previous.solution.eps_converged)
            if sol.eps_converged is not None:
                return _record(P, solver, sol, True, t0, 0, 0, ""), solver
            why = "W still changed with eps from the previous solve's field"
        except NotConverged as exc:
            sol, why = solver.solution, str(exc)
        stages, its = len(sol.stages), sum(s.newton_iterations for s in sol.stages)
        why = f"the warm start failed ({why}); solved from the Stokes guess"
    solver = make_solver(P, comm, None, intr)
    try:
        sol = solver.solve()
        if sol.eps_converged is None:
            why = f"W still changed by more than rtol = {P.rtol:g} at the last eps stage"
            return _record(P, solver, sol, False, t0, stages, its, why, failed=True), solver
    except NotConverged as exc:
        return _record(P, solver, solver.solution, False, t0, stages, its, str(exc),
                       failed=True), solver  # fmt: skip
    return _record(P, solver, sol, False, t0, stages, its, why), solver


def _record(P, solver, sol, warm, t0, stages, its, why, failed=False) -> SequenceSolve:
    done = [s for s in sol.stages if s.converged and s.kind != "stokes"]
    W = None if failed or not done else float(done[-1].W)
    return SequenceSolve(
        height=P.height,
        surcharge=P.surcharge,
        W=W,
        converged=W is not None,
        warm=warm,
        stages=stages + len(sol.stages),
        newton_iterations=its + sum(s.newton_iterations for s in sol.stages),
        seconds=time.perf_counter() - t0,
        reason=why,
    )


__all__ = ["SequenceSolve", "solve_sequence"]
