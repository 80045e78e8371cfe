"""What the Jacobian's compact pattern saves: every continuum model solved both ways.

Each model is solved with DOLFINx's own matrix pattern and with its structural zeros left
out (hopperflow.continuum._sparsity), side by side in one run.

    python benchmarks/bench_jacobian_pattern.py [--cases nsd,tall-nsd-cone] [--repeat 1]

Needs Python >= 3.12 and the continuum extra; one rank. Cases: the coarse CI case's hopper
at its default mesh (a 30-degree cone, D_o = 20 mm, H = 50 mm, d = 1 mm, no-slip walls;
mu(I), the microstructural model with and without NSD at mu = 0.3 and with its rate
dependence; mu(I), the nonlocal fluidity and dilatancy on smooth Coulomb walls) and the
microstructural model's tall cone and slot (filled to 0.1 m: the first solves a new user
would try). Each case is solved in this process with each pattern in turn (the forms
compiled by a warm-up solve beforehand), without the mesh study; with ``--repeat N`` the
pairs run N times, interleaved, and each time is the median. Printed: the solver's own
time with each pattern, their ratio, and C with each (the same iterates: C agrees to
round-off).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

SHORT = dict(alpha_deg=30.0, outlet=0.02, height=0.05, particle_diameter=0.001, mesh_study=())
SMOOTH = dict(SHORT, wall="coulomb", wall_friction=0.0)
TALL = dict(SHORT, height=0.1)
CASES = {
    "mu-i": SHORT,
    "nsd": dict(SHORT, model="nsd", mu=0.3),
    "no-nsd": dict(SHORT, model="no-nsd", mu=0.3),
    "nsd-rate": dict(SHORT, model="nsd", mu=0.3, rate_dependence=True),
    "mu-i-smooth": SMOOTH,
    "nonlocal-smooth": dict(SMOOTH, nonlocal_amplitude=0.48),
    "dilatant-smooth": dict(SMOOTH, delta_phi=0.1385),
    "tall-nsd-cone": dict(TALL, model="nsd", mu=0.3),
    "tall-nsd-wedge": dict(TALL, model="nsd", mu=0.3, geometry="wedge"),
}


def solve_once(kwargs, compact: bool):
    """The solver's own time and the result (or the failure's message) with a pattern."""
    from hopperflow.continuum import ContinuumInputs, _sparsity, solve
    from hopperflow.errors import SolverError

    _sparsity.ENABLED = compact
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the grain-scale and K warnings: not timed
            res = solve(ContinuumInputs(**kwargs), fields=False)
    except SolverError as exc:  # a row that says so, not the end of the benchmark
        return time.perf_counter() - t0, str(exc).splitlines()[0]
    finally:
        _sparsity.ENABLED = True
    return res.timings["solve_s"], res


def cells(res) -> tuple:
    """C and the status of a row's result (or its failure's message)."""
    if isinstance(res, str):
        return float("nan"), f"failed: {res}"
    return (res.C if res.C is not None else float("nan")), res.status


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES), help="of " + ", ".join(CASES))
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    names = [c for c in a.cases.split(",") if c]
    unknown = [c for c in names if c not in CASES]
    if not names or unknown or a.repeat < 1:
        ap.error(
            f"unknown case(s) {', '.join(unknown)}; allowed: {', '.join(CASES)}" if unknown
            else "--repeat must be >= 1" if names else "--cases names no case"
        )  # fmt: skip
    from mpi4py import MPI  # (before DOLFINx: its MPI)

    if MPI.COMM_WORLD.size != 1:
        ap.error("the benchmark times one rank: run it without mpiexec")
    t0 = time.perf_counter()
    for name in names:  # warm-up: the forms of every case compiled before any is timed
        solve_once(dict(CASES[name], mesh_size=0.0025), True)
    print(f"warm-up {time.perf_counter() - t0:.0f} s; one rank, no mesh study")
    times = {n: {True: [], False: []} for n in names}
    res = {}
    for _ in range(a.repeat):
        for name in names:
            for compact in (False, True):
                t, r = solve_once(CASES[name], compact)
                times[name][compact].append(t)
                res[(name, compact)] = r
    print(f"{'case':<17}{'dofs':>7}{'full [s]':>10}{'compact [s]':>13}{'ratio':>7}"
          f"{'C (full)':>11}{'C (compact)':>13}{'|dC|/C':>9}  status")  # fmt: skip
    for name in names:
        tf, tc = (statistics.median(times[name][k]) for k in (False, True))
        (Cf, sf), (Cc, sc) = cells(res[(name, False)]), cells(res[(name, True)])
        dofs = next((r.dofs for r in (res[(name, True)], res[(name, False)])
                     if not isinstance(r, str)), 0)  # fmt: skip
        dC = abs(Cc / Cf - 1) if Cf and Cc else float("nan")
        status = sc if sc == sf else f"{sf} / {sc}"
        print(f"{name:<17}{dofs:>7}{tf:>10.2f}{tc:>13.2f}{tf / tc:>7.2f}"
              f"{Cf:>11.6f}{Cc:>13.6f}{dC:>9.1e}  {status}")  # fmt: skip


if __name__ == "__main__":
    main()
