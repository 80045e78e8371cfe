"""Speed of Jenike's mass-flow limit against a straightforward implementation, in one run.

    python benchmarks/bench_jenike.py [--cases 30:19,50:20] [--skip-chart]

(a) straightforward: bisection on alpha for the existence of a field, each existence
    test scanning s0 over 200 log-spaced values in [1e-4, 3] with one scipy DOP853
    integration (rtol 1e-10) each, looking for a sign change of psi(alpha) - psi_w;
    bisection to 1e-6 deg between theta_c - 1 deg (a field exists) and theta_c + 3 deg;
(b) hopperflow.stress_field.jenike.mass_flow_limit (Newton on the fold, stacked
    shooting with central differences).
Both are checked against each other; then a 30 x 30 flow-factor chart is timed.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from hopperflow.stress_field import jenike as J


def straightforward_limit(delta: float, phi_w: float, n_scan: int = 200, tol_deg: float = 1e-6):
    prob = J._problem(delta, phi_w, "cone")
    grid = np.geomspace(1e-4, 3.0, n_scan)

    def psi_end(alpha, s0):
        t0, y0 = prob.start(np.array([s0]))
        sol = solve_ivp(
            lambda t, y: prob.rhs(t, y.reshape(2, 1)).ravel(),
            (t0, alpha),
            y0.ravel(),
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
        )
        if not sol.success:
            return math.nan
        psi = sol.y[1, -1]
        return psi - prob.psi_w if prob.k - math.cos(2 * psi) > 1e-2 else math.nan

    def exists(alpha):
        prev = None
        for s0 in grid[::-1]:
            f = psi_end(alpha, s0)
            if math.isfinite(f):
                if prev is not None and np.sign(f) != np.sign(prev):
                    return True
                prev = f
        return False

    theta_c = J.closed_form_limit(delta, phi_w)
    lo, hi = math.radians(theta_c - 1.0), math.radians(theta_c + 3.0)
    while math.degrees(hi - lo) > tol_deg:
        mid = 0.5 * (lo + hi)
        if exists(mid):
            lo = mid
        else:
            hi = mid
    return math.degrees(lo)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="30:19,50:20", help="comma list of delta:phi_w [deg]")
    ap.add_argument("--skip-chart", action="store_true")
    args = ap.parse_args(argv)
    cases = [tuple(float(x) for x in c.split(":")) for c in args.cases.split(",")]
    J.mass_flow_limit(40.0, 20.0)  # warm up imports and caches
    print(
        f"{'delta':>6}{'phi_w':>7}{'(a) time':>11}{'(a) limit':>14}{'(b) time':>11}"
        f"{'(b) limit':>14}{'ratio':>9}{'(b)-(a) deg':>13}"
    )
    for delta, phi_w in cases:
        t = time.perf_counter()
        a = straightforward_limit(delta, phi_w)
        t_a = time.perf_counter() - t
        reps = 5
        t = time.perf_counter()
        for _ in range(reps):
            b = J.mass_flow_limit(delta, phi_w).exact_deg
        t_b = (time.perf_counter() - t) / reps
        print(
            f"{delta:>6g}{phi_w:>7g}{t_a:>10.2f}s{a:>14.7f}{t_b * 1e3:>9.1f}ms{b:>14.7f}"
            f"{t_a / t_b:>8.0f}x{b - a:>+13.2e}"
        )
    if not args.skip_chart:
        t = time.perf_counter()
        alpha = np.linspace(1.0, 45.0, 30)
        phi_w = np.linspace(0.0, 40.0, 30)
        ff, exact, _ = J.flow_factor_table(50.0, alpha, phi_w)
        dt = time.perf_counter() - t
        print(
            f"30 x 30 flow-factor chart (delta = 50): {dt:.1f} s, "
            f"{np.isfinite(ff).sum()} fields, limits for {np.isfinite(exact).sum()} phi_w"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
