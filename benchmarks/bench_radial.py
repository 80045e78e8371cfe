"""Speed and accuracy of the radial solver against a generic BVP solve, in one run,
for the cone and the wedge.

    python benchmarks/bench_radial.py [--cases 100000] [--geometry cone,wedge] [--json FILE]

Times, on one core, for each geometry:
  (a) baseline: scipy.integrate.solve_bvp on the radial boundary-value problem,
      states A_rr and sigma, V_hat an unknown parameter, tol 1e-8, a uniform 50-node
      initial mesh with zero states and V_hat = 1 (no problem-specific guess);
  (b) hopperflow.solve for the same case (V_hat plus all profiles on 401 points), and
      hopperflow.flow_rate for it (V_hat alone);
  (c) hopperflow.flow_rate over N random cases, mu in [0, 1], r1 in [1.5, 100].
Checks every method against independent references: mpmath's Taylor-series ODE solver
at 20 digits (the single case and a sample of (c)) and DOP853 shooting at rtol 1e-13
(a larger sample of (c), and the stress profiles of (a) and (b) on the 401 points).
Prints the ratios and the maximum errors, and the same as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import timeit
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")  # one core

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_bvp  # noqa: E402

import hopperflow as hf  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference import K_of_A, V_hat_mpmath, V_hat_shooting, dA_dr, sigma_shooting  # noqa: E402

SQRT3 = np.sqrt(3.0)
MU, R1, MODEL = 0.3, 10.0, "nsd"


def baseline(mu: float, r1: float, nsd: bool, phi: float = 0.6, tol: float = 1e-8, geometry="cone"):
    """solve_bvp with y = (A_rr, sigma), p = (V_hat,), BCs A(r1) = sigma(1) = sigma(r1) = 0."""
    p = hf.sun_sundaresan_parameters(mu)
    c = {k: getattr(p, k) for k in ("a3", "b1", "b2", "c1", "c2", "c3")}
    m = 2 if geometry == "cone" else 1

    def f(r, y, P):
        A, sig = y
        V = P[0]
        K = K_of_A(A, c, nsd, geometry)
        return np.vstack(
            [
                dA_dr(r, A, c, geometry),
                m * phi * V * V / r ** (2 * m + 1) + m * (K - 1) * sig / r - phi,
            ]
        )

    def bc(ya, yb, P):
        return np.array([yb[0], ya[1], yb[1]])

    r = np.linspace(1.0, r1, 50)
    sol = solve_bvp(f, bc, r, np.zeros((2, r.size)), p=[1.0], tol=tol, max_nodes=100_000)
    if not sol.success:
        raise RuntimeError(f"solve_bvp failed: {sol.message}")
    return float(sol.p[0]), sol


def best(func, number: int, repeat: int) -> float:
    """Best time per call [s] over ``repeat`` rounds of ``number`` calls."""
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores_available": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "hopperflow": hf.__version__,
    }


def run(geometry: str, args, rng) -> dict:
    """Time and check every method for one geometry; print its table; return the results."""
    nsd = MODEL == "nsd"
    geo = hf.Cone(30.0) if geometry == "cone" else hf.Wedge(30.0)
    print(f"references ({geometry}) ...", file=sys.stderr)
    ref_one = V_hat_mpmath(MU, R1, nsd, geometry=geometry)
    mu = rng.uniform(0.0, 1.0, args.cases)
    r1 = rng.uniform(1.5, 100.0, args.cases)
    corners = [int(np.argmin(mu)), int(np.argmax(mu)), int(np.argmin(r1)), int(np.argmax(r1))]
    mp_idx = np.unique(np.r_[corners, rng.choice(args.cases, args.mp_sample, replace=False)])
    ode_idx = rng.choice(args.cases, min(args.ode_sample, args.cases), replace=False)
    ref_mp = np.array([V_hat_mpmath(mu[i], r1[i], nsd, geometry=geometry) for i in mp_idx])
    ref_ode = np.array([V_hat_shooting(mu[i], r1[i], nsd, geometry=geometry) for i in ode_idx])

    print(f"timing ({geometry}) ...", file=sys.stderr)
    V_a, bvp = baseline(MU, R1, nsd, geometry=geometry)
    t_a = best(lambda: baseline(MU, R1, nsd, geometry=geometry), number=1, repeat=5)
    sol_b = hf.solve(MU, MODEL, r1=R1, phi=0.6, geometry=geo)
    V_b = sol_b.V_hat
    t_b = best(lambda: hf.solve(MU, MODEL, r1=R1, phi=0.6, geometry=geo), number=200, repeat=5)
    # the stress profile on solve's 401 points against DOP853 integration at rtol 1e-13
    sig_ref = sigma_shooting(MU, R1, nsd, sol_b.r, phi=0.6, geometry=geometry)
    sig_scale = float(np.max(sig_ref))
    V_b1 = hf.flow_rate(MU, MODEL, r1=R1, geometry=geo)
    t_b1 = best(lambda: hf.flow_rate(MU, MODEL, r1=R1, geometry=geo), number=1000, repeat=5)
    V_c = hf.flow_rate(mu, MODEL, r1=r1, geometry=geo)
    t_c = best(lambda: hf.flow_rate(mu, MODEL, r1=r1, geometry=geo), number=1, repeat=3)

    def rel(x, ref):
        return float(np.max(np.abs(np.asarray(x) / ref - 1)))

    res = {
        "case": {"mu": MU, "r1": R1, "model": MODEL, "geometry": geometry},
        "time_s": {
            "baseline_solve_bvp": t_a,
            "solve": t_b,
            "flow_rate_one": t_b1,
            "flow_rate_batch": t_c,
        },
        "speedup": {"solve_vs_baseline": t_a / t_b, "flow_rate_one_vs_baseline": t_a / t_b1},
        "batch": {"cases": args.cases, "cases_per_second": args.cases / t_c},
        "max_rel_error": {
            "baseline_vs_mpmath": rel(V_a, ref_one),
            "solve_vs_mpmath": rel(V_b, ref_one),
            "flow_rate_one_vs_mpmath": rel(V_b1, ref_one),
            "batch_vs_mpmath": rel(V_c[mp_idx], ref_mp),
            "batch_vs_dop853": rel(V_c[ode_idx], ref_ode),
        },
        "max_sigma_error_over_max_sigma": {
            "baseline_vs_dop853": float(np.max(np.abs(bvp.sol(sol_b.r)[1] - sig_ref)) / sig_scale),
            "solve_vs_dop853": float(np.max(np.abs(sol_b.sigma_rr - sig_ref)) / sig_scale),
        },
        "checked": {"mpmath_cases": int(mp_idx.size), "dop853_cases": int(ode_idx.size)},
    }
    err = res["max_rel_error"]
    sig_err = res["max_sigma_error_over_max_sigma"]
    res["targets"] = {
        "one case >= 100x faster than baseline (solve)": t_a / t_b >= 100,
        "one case >= 100x faster than baseline (flow_rate)": t_a / t_b1 >= 100,
        "accuracy equal or better than baseline (V_hat)": max(
            err["solve_vs_mpmath"], err["flow_rate_one_vs_mpmath"]
        )
        <= err["baseline_vs_mpmath"],
        "accuracy equal or better than baseline (sigma profile)": sig_err["solve_vs_dop853"]
        <= sig_err["baseline_vs_dop853"],
        ">= 1e5 cases per second": res["batch"]["cases_per_second"] >= 1e5,
        "max relative error of hopperflow <= 1e-9": max(
            v for k, v in err.items() if not k.startswith("baseline")
        )
        <= 1e-9,
    }

    print(
        f"\n{geometry}: mu = {MU}, r1 = {R1:g}, model {MODEL}; "
        f"V_hat (mpmath, 20 digits) = {ref_one:.16f}"
    )
    print(f"{'method':<47}{'time':>11}{'ratio':>9}{'V_hat error':>13}{'sigma error':>13}")
    rows = [
        (
            "(a) solve_bvp baseline, tol 1e-8",
            t_a,
            err["baseline_vs_mpmath"],
            sig_err["baseline_vs_dop853"],
        ),
        (
            "(b) hopperflow.solve (V_hat + 401-pt profiles)",
            t_b,
            err["solve_vs_mpmath"],
            sig_err["solve_vs_dop853"],
        ),
        ("(b') hopperflow.flow_rate, one case", t_b1, err["flow_rate_one_vs_mpmath"], None),
    ]
    for name, t, e, serr in rows:
        serr_text = "-" if serr is None else f"{serr:.2e}"
        print(f"{name:<47}{t * 1e6:>9.1f}us{t_a / t:>8.1f}x{e:>13.2e}{serr_text:>13}")
    print(
        f"(c) hopperflow.flow_rate, {args.cases} cases: {t_c:.3f} s = "
        f"{res['batch']['cases_per_second']:.3g} cases/s; max rel error "
        f"{err['batch_vs_mpmath']:.2e} vs mpmath ({mp_idx.size} cases), "
        f"{err['batch_vs_dop853']:.2e} vs DOP853 ({ode_idx.size} cases)"
    )
    for name, ok in res["targets"].items():
        print(f"  [{'met' if ok else 'NOT MET'}] {name}")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--mp-sample", type=int, default=8, help="(c) cases checked with mpmath")
    ap.add_argument("--ode-sample", type=int, default=500, help="(c) cases checked by DOP853")
    ap.add_argument("--geometry", default="cone,wedge", help="comma list of cone, wedge")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE")
    args = ap.parse_args(argv)
    np.seterr(all="raise", under="ignore")
    m = machine()
    print(
        f"machine: {m['cpu']}, {m['cores_available']} cores (one used), Python {m['python']}, "
        f"numpy {m['numpy']}, scipy {m['scipy']}"
    )
    print("    V_hat error: relative, vs mpmath at 20 digits")
    print(
        "    sigma error: max |sigma - ref| / max sigma on the 401 points, ref = DOP853 rtol 1e-13"
    )
    res = {"machine": m}
    for geometry in args.geometry.split(","):
        res[geometry] = run(geometry, args, np.random.default_rng(20121207))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
