"""The continuation's bookkeeping that needs no finite elements (runs without the
continuum extra): when the Coulomb wall law's regularisation is held, how it follows eps
otherwise, and pseudo-transient continuation's time budget a stage."""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest

from hopperflow.continuum import robust
from hopperflow.continuum.run import _status
from hopperflow.continuum.solver import HopperSolver, NotConverged, Solution


class _Value:
    def __init__(self, value=0.0):
        self.value = value


def _solver(wall="coulomb"):
    """A stand-in with what the continuation's bookkeeping reads."""
    s = SimpleNamespace(p=SimpleNamespace(wall=wall), wall_eps_floor=0.0)
    s.eps, s.eta_min, s.eps_wall = _Value(), _Value(), _Value()
    return s


def test_the_wall_regularisation_is_held_once_and_only_with_coulomb_walls():
    sol = SimpleNamespace(wall_eps_held=None)
    s = _solver("no-slip")
    assert not HopperSolver._hold_wall_eps(s, 0.01, sol)
    assert s.wall_eps_floor == 0.0 and sol.wall_eps_held is None
    s = _solver("coulomb")
    assert HopperSolver._hold_wall_eps(s, 0.01, sol)
    assert s.wall_eps_floor == 0.01 and sol.wall_eps_held == 0.01
    # held already: a second failure ends the solve, not a second hold lower down
    assert not HopperSolver._hold_wall_eps(s, 0.003, sol)
    assert s.wall_eps_floor == 0.01


@pytest.mark.parametrize("wall, retried", [("coulomb", True), ("no-slip", False)])
def test_a_failed_eps_stage_is_retried_with_the_wall_held(wall, retried):
    calls = []

    def cont(problem, kind, start, target, eps_of, eta_of, stages, confirm=False):
        assert confirm is False  # an ordinary stage: every cut and fallback
        calls.append((start, target, s.wall_eps_floor))
        if len(calls) == 1:
            raise NotConverged("Newton did not converge", stages)
        return "stage"

    s = _solver(wall)
    s._continue = cont
    s._hold_wall_eps = lambda eps, sol: HopperSolver._hold_wall_eps(s, eps, sol)
    sol = SimpleNamespace(stages=[], wall_eps_held=None)
    if not retried:
        with pytest.raises(NotConverged):
            HopperSolver._eps_stage(s, None, 0.01, 0.003, 1e-2, sol)
        assert len(calls) == 1
        return
    assert HopperSolver._eps_stage(s, None, 0.01, 0.003, 1e-2, sol) == "stage"
    # the second try is the same stage, with the wall law held at the last converged eps
    assert calls == [(0.01, 0.003, 0.0), (0.01, 0.003, 0.01)]


def test_the_held_wall_is_in_the_notes():
    from hopperflow.continuum import ContinuumInputs

    P = ContinuumInputs(alpha_deg=30, outlet=0.02, height=0.1, particle_diameter=1e-3,
                        wall="coulomb", wall_friction=0.3)  # fmt: skip
    sol = Solution(P, eps_converged=0.001, wall_eps_held=0.01)
    converged, status, notes = _status(P, sol, None)
    assert converged and status == "converged"
    assert any("held at eps = 0.01" in n for n in notes)
    sol = Solution(P, eps_converged=0.001)
    assert not any("held" in n for n in _status(P, sol, None)[2])


def test_psi_tc_budget_counts_from_its_first_step_and_is_shared_by_the_stage(monkeypatch):
    """The stage's Psi-tc gets PTC_SECONDS from its first step (not from the stage's
    start: the Newton attempts before it may take longer than that), and a second call in
    the same stage (the next piece) shares what is left."""
    steps = []
    monkeypatch.setattr(robust, "PTC_SECONDS", 0.05)
    monkeypatch.setattr(robust, "ptc_problem", lambda solver: ("prob", _W(), _Value()))
    monkeypatch.setattr(robust, "residual_norm", lambda solver: 1.0)

    def one_step(solver, prob):
        steps.append(time.perf_counter())
        time.sleep(0.01)
        return True

    monkeypatch.setattr(robust, "_one_step", one_step)
    solver = SimpleNamespace(w=_W(), ptc_stage=True, ptc_deadline=None)
    solver._solve_with = lambda newton: (False, 0)
    t0 = time.perf_counter()
    ok, its = robust.pseudo_transient(solver, "newton")
    assert not ok and its >= 3  # it had its time, though the stage started long ago
    assert solver.ptc_deadline == pytest.approx(t0 + 0.05, abs=0.02)
    n = len(steps)
    ok, its = robust.pseudo_transient(solver, "newton")  # the same stage's next piece
    assert its == 0 and len(steps) == n  # the budget is spent
    # outside a stage each call has its own budget
    solver = SimpleNamespace(w=_W(), ptc_stage=False, ptc_deadline=None)
    solver._solve_with = lambda newton: (False, 0)
    assert robust.pseudo_transient(solver, "newton")[1] >= 3
    assert solver.ptc_deadline is None


class _W:
    """A function's stand-in: ``x.array`` and ``x.scatter_forward``."""

    def __init__(self):
        import numpy as np

        self.x = SimpleNamespace(array=np.zeros(3), scatter_forward=lambda: None)
