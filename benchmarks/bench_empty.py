"""Speed and accuracy of emptying a silo, against a generic baseline, in one run.

    python benchmarks/bench_empty.py

(a) baseline: scipy's solve_ivp (RK45, rtol 1e-8, atol 1e-10 kg) on dM/dt = -W(h(M))
    with a terminal event at M = 0, W of each theory called one state at a time (the
    radial V_hat by flow_rate on one r1 per call);
(b) hopperflow.empty.empty: the quadrature of dt = rho_b A dh / W over the fill, cells
    halved to rtol 1e-6, W over all the nodes of a pass in one vectorised call.
The times to empty of (a) and (b) are compared. The silo: a 30-degree cone, outlet
32 mm, a cylinder of 0.2 m x 0.3 m, 12 kg of 4 mm beads (mu = 0.3, delta = 30 deg,
mu_w = 0.3).

    python benchmarks/bench_empty.py --continuum      (Python 3.12 with the extra)

(c) the continuum's quasi-steady sequence (at most 8 steady solves) for mu(I) at its
default mesh and the microstructural model with NSD at a coarser one (8 elements across
the outlet's half-width), 2 mm beads (16 across the outlet): each solve started from the
previous one's field (warm, the default) and each from the Stokes guess (cold), side by
side in one run, after one solve that compiles the forms (the JIT's cache is then warm
for both).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from hopperflow import Hopper, Material, silo
from hopperflow.empty import _Context, _rate_of_fill, empty

ANALYTIC = ["nsd", "no-nsd", "hgt", "hgt-delta", "beverloo", "rose-tanaka", "brown-richards"]
SILO = Hopper.cone(30.0, outlet_diameter=0.032, bin_diameter=0.2, bin_height=0.3,
                   wall_friction=0.3)  # fmt: skip
BEADS = Material(particle_diameter=0.004, particle_density=2500.0, particle_friction=0.3,
                 internal_friction_angle_deg=30.0)  # fmt: skip


def baseline(e, name):
    ctx = _Context.of(e.hopper, e.material, e.fill_height, None)
    W, _ = _rate_of_fill(name, ctx, "constant")
    hop, mat = e.hopper, e.material

    def rhs(t, M):
        h = float(silo.height_of_mass(hop, mat, max(M[0], 0.0)))
        return [-float(W(np.array([max(h, 1e-9)]))[0])]

    def empty_event(t, M):
        return M[0]

    empty_event.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e4), [e.fill_mass], rtol=1e-8, atol=1e-10, events=empty_event)
    return float(sol.t_events[0][0]), sol.nfev


def best(func, repeat=3):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - start)
    return min(times), out


def main():
    empty(SILO, BEADS, fill_mass=12.0)  # imports warm
    t_all, _ = best(lambda: empty(SILO, BEADS, fill_mass=12.0, theories=ANALYTIC))
    t_mu_i, _ = best(lambda: empty(SILO, BEADS, fill_mass=12.0, theories=["mu-i"]))
    e = empty(SILO, BEADS, fill_mass=12.0, theories=ANALYTIC)
    print(f"(b) empty, the {len(ANALYTIC)} analytic theories: {t_all * 1e3:.0f} ms; "
          f"mu(I) alone: {t_mu_i * 1e3:.0f} ms")  # fmt: skip
    print(f"{'theory':<16}{'(a) ivp [s]':>12}{'(b) [s]':>12}{'rel. diff':>11}{'(a) time':>10}")
    total = 0.0
    for name in ANALYTIC:
        t_ivp, (T_ivp, _) = best(lambda n=name: baseline(e, n), repeat=1)
        total += t_ivp
        T = e.theories[name].time_to_empty
        print(f"{name:<16}{T_ivp:>12.7g}{T:>12.7g}{(T - T_ivp) / T_ivp:>11.1e}"
              f"{t_ivp * 1e3:>8.0f}ms")  # fmt: skip
    print(f"(a) baseline, all {len(ANALYTIC)}: {total * 1e3:.0f} ms; (b) is {total / t_all:.0f}x "
          "faster")  # fmt: skip


CONTINUUM = [("continuum", {}), ("continuum-nsd", {"mesh_size": 0.002})]


def continuum_sequences():
    from hopperflow.continuum._engine import modules

    modules()  # the extra, or one line naming what is missing

    beads = BEADS.replace(particle_diameter=0.002)
    for row, numerics in CONTINUUM:
        runs = {}
        for warm in (None, True, False):  # None: compiles the forms (both paths), not counted
            opts = {**numerics, "warm": warm is not False, "solves": 3 if warm is None else 8}
            start = time.perf_counter()
            e = empty(SILO, beads, fill_mass=12.0, theories=[row], continuum=True,
                      continuum_options=opts)  # fmt: skip
            runs[warm] = (time.perf_counter() - start, e.theories[row])
        (t_w, d_w), (t_c, d_c) = runs[True], runs[False]
        pairs = list(zip(d_w.solves, d_c.solves, strict=True))
        for a, b in pairs:
            print(f"    h = {a['fill_height_m']:.4g} m: W {a['W']} / {b['W']}, Newton "
                  f"{a['newton_iterations']} / {b['newton_iterations']}, "
                  f"{a['seconds']:.1f} / {b['seconds']:.1f} s (warm / cold)")  # fmt: skip
        dW = max(abs(a["W"] / b["W"] - 1) for a, b in pairs if a["W"] and b["W"])
        for name, t, d in (("warm", t_w, d_w), ("cold", t_c, d_c)):
            its = sum(s["newton_iterations"] for s in d.solves)
            stages = sum(s["stages"] for s in d.solves)
            ok = sum(s["converged"] for s in d.solves)
            print(f"(c) {row:<14} {name}: {len(d.solves)} solves ({ok} converged), {stages} "
                  f"stages, {its} Newton iterations, {t:.1f} s; t_empty = "
                  f"{d.time_to_empty:.5g} s")  # fmt: skip
        print(f"    warm / cold wall time {t_w / t_c:.2f}; W warm against cold within {dW:.1e}; "
              f"t_empty within {abs(d_w.time_to_empty / d_c.time_to_empty - 1):.1e}")  # fmt: skip


if __name__ == "__main__":
    if "--continuum" in sys.argv[1:]:
        continuum_sequences()
    else:
        main()
