"""Speed of the 2-D continuum solver, every model: coarse and default meshes on one rank,
and the 2-rank speed-up.

    python benchmarks/bench_continuum.py [--fine-mesh-size 8e-5] [--fabric-fine-mesh-size 2.5e-4]
                                         [--ranks 1,2] [--models mu-i-smooth,dilatant]
                                         [--repeat 5]

Needs Python >= 3.12 and the continuum extra. Each case runs as
``mpiexec -n N python -m hopperflow continuum ... --json`` (a fresh process, the forms
already compiled by a warm-up run of each model), and the solver's own time (mesh and the
mesh study excluded; the study's own time and its ratio to the solve's in their columns)
and the dofs are printed side by side, with each solve's measured numerical error and
the speed-up of a case on N ranks over the same case on one. The rows run without the
mesh study but for the last two (the default three meshes, timed apart). The hopper is
the coarse CI case's (a 30-degree cone, D_o = 20 mm, H = 50 mm, d = 1 mm, no-slip walls);
its coarse rows are the meshes the CI solves. A case that does not converge is a row
that says so (with its time), not the end of the benchmark.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

CASE = ["--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05"]
CASE += ["--particle-diameter", "0.001"]
MODEL = {
    "mu-i": ["--mesh-study", "none"],
    "nsd": ["--model", "nsd", "--mu", "0.3", "--mesh-study", "none"],
    "no-nsd": ["--model", "no-nsd", "--mu", "0.3", "--mesh-study", "none"],
    # mu(I) with the nonlocal fluidity (A = 0.48): it does not converge with no-slip walls
    # (its rows say where it stops); its speed is claimed against mu(I)'s on the smooth
    # Coulomb walls
    "nonlocal": ["--nonlocal", "--mesh-study", "none"],
    "nonlocal-smooth": ["--wall-friction", "0", "--nonlocal", "--mesh-study", "none"],
    # dilatancy (phi(I) with the DEM grains' slope, 0.1385) does not converge with no-slip
    # walls: its speed is claimed against mu(I)'s on the same smooth Coulomb walls
    "mu-i-smooth": ["--wall-friction", "0", "--mesh-study", "none"],
    "dilatant": ["--wall-friction", "0", "--dilatancy", "0.1385", "--mesh-study", "none"],
    # the microstructural model with Jop's rate dependence (the glass beads' constants):
    # its speed is claimed against the quasi-static model's (nsd) and mu(I)'s
    "nsd-rate": ["--model", "nsd", "--mu", "0.3", "--rate-dependence", "--mesh-study", "none"],
}
COARSE = {"mu-i": "0.00083", "nsd": "0.00125", "no-nsd": "0.00125", "nonlocal": "0.00083",
          "nonlocal-smooth": "0.00083", "mu-i-smooth": "0.00083", "dilatant": "0.00083",
          "nsd-rate": "0.00125"}  # fmt: skip


def run(ranks: int, extra) -> dict:
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or "mpiexec"
    cmd = [mpiexec, "-n", str(ranks)] if ranks > 1 else []
    cmd += [sys.executable, "-m", "hopperflow", "continuum", *CASE, *extra, "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 3):  # 3: not converged, the partial result printed
        # a row that says so, not the end of the benchmark (the other rows are kept)
        why = (done.stderr.strip().splitlines() or ["no message"])[-1]
        print(f"bench_continuum: {' '.join(cmd)} failed: {why}", file=sys.stderr)
        return {"failed": f"exit status {done.returncode}: {why}"}
    return json.loads(done.stdout)


def cases(fine: float, fabric_fine: float, ranks) -> list:
    rows = []
    for model, opts in MODEL.items():
        rows.append((model, "coarse", 1, [*opts, "--mesh-size", COARSE[model]]))
        rows.append((model, "default", 1, opts))
    for n in ranks:
        rows.append(("mu-i", f"fine (h = {fine:g} m)", n, ["--mesh-size", str(fine)]))
    for n in ranks:
        if n > 1:
            rows.append(("nsd", "default", n, MODEL["nsd"]))
    for n in ranks:
        mesh = ["--mesh-size", str(fabric_fine)]
        rows.append(("nsd", f"fine (h = {fabric_fine:g} m)", n, [*MODEL["nsd"], *mesh]))
    rows.append(("mu-i", "default + mesh study", 1, []))
    rows.append(("nsd", "default + mesh study", 1, ["--model", "nsd", "--mu", "0.3"]))
    return rows


def pooled(runs: list) -> dict:
    """One case's repeats as one result: the first that ran, its solve's (and its mesh
    study's) time the median of theirs, with the solve's range and how many failed."""
    ok = [r for r in runs if "failed" not in r]
    if not ok:
        return runs[0]
    res = ok[0]
    ts = [r["timings"]["solve_s"] for r in ok]
    res["timings"]["solve_s"] = statistics.median(ts)
    res["timings"]["solve_range"] = (min(ts), max(ts))
    studies = [r["timings"]["mesh_study_s"] for r in ok if r["timings"].get("mesh_study_s")]
    if studies:
        res["timings"]["mesh_study_s"] = statistics.median(studies)
    res["failed_runs"] = len(runs) - len(ok)
    return res


def report(results, repeat: int) -> None:
    """The table: one row a case, the speed-up of N ranks over one beside it."""
    print(
        "30-degree cone, D_o = 20 mm, H = 50 mm, d = 1 mm, no-slip walls (the smooth rows: "
        "Coulomb, mu_w = 0); nsd, no-nsd at mu = 0.3"
    )
    head = f"{'model':<16}{'case':<23}{'ranks':>6}{'dofs':>9}{'solve [s]':>11}{'speed-up':>10}"
    print(head + f"{'C':>9}{'C(eta->0)':>11}{'study [s]':>11}{'study/solve':>12}{'error [%]':>10}")
    one = {}
    for model, case, n, res in results:
        if "failed" in res:
            print(f"{model:<16}{case:<23}{n:>6}  failed: {res['failed']}")
            continue
        t = res["timings"]["solve_s"]
        if n == 1:
            one.setdefault((model, case), t)
        up = f"{one[(model, case)] / t:.2f}" if n > 1 and (model, case) in one else "-"
        ex = res["eta_min_extrapolated"].get("C")
        ex = f"{ex:.4f}" if ex is not None else "-"
        ts = res["timings"].get("mesh_study_s")
        study = f"{ts:.2f}" if ts is not None else "-"
        ratio = f"{ts / t:.2f}" if ts is not None else "-"
        total = (res.get("uncertainty") or {}).get("total")
        err = f"{100 * total:.2g}" if total is not None else "-"
        C = f"{res['C']:.4f}" if res.get("C") is not None else "-"
        note = "" if res.get("converged") else f"  ({res.get('status')})"
        if repeat > 1:
            lo, hi = res["timings"]["solve_range"]
            note = f"  ({repeat - res['failed_runs']} runs: {lo:.2f}-{hi:.2f} s)" + note
            if res["failed_runs"]:
                note += f" ({res['failed_runs']} failed)"
        print(f"{model:<16}{case:<23}{n:>6}{res['dofs']:>9}{t:>11.2f}{up:>10}{C:>9}"
              f"{ex:>11}{study:>11}{ratio:>12}{err:>10}{note}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine-mesh-size", type=float, default=8e-5)
    ap.add_argument("--fabric-fine-mesh-size", type=float, default=2.5e-4)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument(
        "--models", default=",".join(MODEL), help="only these models' coarse and default rows"
    )
    ap.add_argument(
        "--repeat", type=int, default=1,
        help="run the plan this many times, the rows interleaved (each case's runs spread "
        "over the whole benchmark, so that a busy spell weighs on every case alike); each "
        "row's time (and its mesh study's) is the median, with the range",
    )  # fmt: skip
    a = ap.parse_args()
    if a.repeat < 1:
        sys.exit(f"bench_continuum: --repeat must be >= 1; got {a.repeat}")
    ranks = [int(x) for x in a.ranks.split(",")]
    models = a.models.split(",")
    for model in models:  # warm-up: compile each model's forms once
        run(1, [*MODEL[model], "--mesh-size", COARSE[model]])  # (a failure: its rows say)
    plan = cases(a.fine_mesh_size, a.fabric_fine_mesh_size, ranks)
    if a.models != ap.get_default("models"):
        plan = [row for row in plan if row[0] in models and row[1] in ("coarse", "default")]
    runs = {}  # each case's results, one a repeat
    for _ in range(a.repeat):
        for i, (_, _, n, extra) in enumerate(plan):
            runs.setdefault(i, []).append(run(n, extra))
    report([(m, c, n, pooled(runs[i])) for i, (m, c, n, _) in enumerate(plan)], a.repeat)


if __name__ == "__main__":
    main()
