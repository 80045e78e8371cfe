"""Speed of the microstructural model's solves in a tall hopper: the four first solves a
new user would try (a 30-degree cone and wedge, D_o = B = 20 mm, filled to 0.1 m,
d = 1 mm, rho_p = 2500 kg/m^3, phi = 0.6, mu = 0.3, no-slip walls: the defaults), NSD
and no NSD, each at its default mesh with its three-mesh study.

    python benchmarks/bench_continuum_tall.py [--models nsd,no-nsd] [--geometries cone,wedge]
                                              [--repeat 1]

Needs Python >= 3.12 and the continuum extra. Each case runs as
``python -m hopperflow continuum ... --json`` on one rank (a fresh process, the forms
compiled by a warm-up run beforehand), and the solver's own time (mesh and mesh study
excluded), the mesh study's time and its ratio to the solve's are printed side by side
with the solve's C, its measured numerical error and its status. With ``--repeat N`` the
cases run N times, interleaved, and each time is the median of its runs, with the range.
A case that does not converge is a row that says so, not the end of the benchmark.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

HOPPER = ["--alpha", "30", "--fill-height", "0.1", "--particle-diameter", "0.001"]
OUTLET = {"cone": ["--outlet-diameter", "0.02"], "wedge": ["--outlet-width", "0.02"]}


def command(model: str, geometry: str) -> list:
    return [
        *HOPPER, "--geometry", geometry, *OUTLET[geometry], "--model", model, "--mu", "0.3",
    ]  # fmt: skip


def run(args) -> dict:
    cmd = [sys.executable, "-m", "hopperflow", "continuum", *args, "--no-fields", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 3):  # 3: not converged, the partial result printed
        why = (done.stderr.strip().splitlines() or ["no message"])[-1]
        return {"failed": f"exit status {done.returncode}: {why}"}
    return json.loads(done.stdout)


def row(name: str, runs: list) -> str:
    ok = [r for r in runs if "failed" not in r]
    if not ok:
        return f"{name:<16}failed: {runs[0]['failed']}"
    res = ok[0]
    solve = [r["timings"]["solve_s"] for r in ok]
    study = [r["timings"].get("mesh_study_s") or 0.0 for r in ok]
    t, ts = statistics.median(solve), statistics.median(study)
    spread = f" ({min(solve):.0f}-{max(solve):.0f})" if len(ok) > 1 else ""
    total = (res.get("uncertainty") or {}).get("total")
    err = f"{100 * total:.2g}" if total is not None else "-"
    C = f"{res['C']:.4f}" if res.get("C") is not None else "-"
    status = res.get("status", "")
    return (
        f"{name:<16}{res['dofs']:>7}{t:>9.1f}{spread:<10}{ts:>10.1f}{ts / t:>8.2f}{C:>9}"
        f"{err:>8}  {status}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="nsd,no-nsd")
    ap.add_argument("--geometries", default="cone,wedge")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    if a.repeat < 1:
        sys.exit(f"bench_continuum_tall: --repeat must be >= 1; got {a.repeat}")
    plan = [(m, g) for g in a.geometries.split(",") for m in a.models.split(",")]
    for m in dict.fromkeys(m for m, _ in plan):  # warm-up: compile the forms once
        run([*command(m, "cone"), "--fill-height", "0.03", "--mesh-size", "0.0025",
             "--mesh-study", "none"])  # fmt: skip
    runs = {}
    for _ in range(a.repeat):
        for case in plan:
            runs.setdefault(case, []).append(run(command(*case)))
    print("30-degree hopper, D_o = B = 20 mm, H = 0.1 m, d = 1 mm, phi = 0.6, mu = 0.3, "
          "no-slip walls; one rank")  # fmt: skip
    print(f"{'case':<16}{'dofs':>7}{'solve [s]':>19}{'study [s]':>10}{'ratio':>8}{'C':>9}"
          f"{'error %':>8}  status")  # fmt: skip
    for (m, g), rs in runs.items():
        print(row(f"{m} {g}", rs))


if __name__ == "__main__":
    main()
