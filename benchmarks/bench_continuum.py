"""Speed of the 2-D continuum solver: the coarse case, and a ~1e5-dof case on 1 and 2 ranks.

    python benchmarks/bench_continuum.py [--fine-mesh-size 8e-5] [--ranks 1,2]

Needs Python >= 3.12 and the continuum extra. Each case runs as
``mpiexec -n N python -m hopperflow continuum ... --json`` (a fresh process, the forms
already compiled by a warm-up run), and the solver's own time (mesh excluded) and the
dofs are printed side by side, with the speed-up of the fine case on N ranks over one.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

CASE = ["--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.1"]
CASE += ["--particle-diameter", "0.001"]


def run(ranks: int, extra) -> dict:
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or "mpiexec"
    cmd = [mpiexec, "-n", str(ranks)] if ranks > 1 else []
    cmd += [sys.executable, "-m", "hopperflow", "continuum", *CASE, *extra, "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"bench_continuum: {' '.join(cmd)} failed: {done.stderr.strip()}")
    return json.loads(done.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine-mesh-size", type=float, default=8e-5)
    ap.add_argument("--ranks", default="1,2")
    a = ap.parse_args()
    run(1, ["--mesh-size", "0.00083"])  # warm-up: compile the forms once
    rows = [("coarse (h = R/12)", 1, run(1, ["--mesh-size", "0.00083"]))]
    rows.append(("default (h = R/24)", 1, run(1, [])))
    for n in (int(x) for x in a.ranks.split(",")):
        rows.append(
            (
                f"fine (h = {a.fine_mesh_size:g} m)",
                n,
                run(n, ["--mesh-size", str(a.fine_mesh_size)]),
            )
        )
    print("30-degree cone, D_o = 20 mm, H = 100 mm, d = 1 mm, no-slip walls")
    print(f"{'case':<24}{'ranks':>6}{'dofs':>9}{'solve [s]':>11}", end="")
    print(f"{'speed-up':>10}{'C':>9}{'C(eta->0)':>11}")
    base = None
    for name, n, res in rows:
        t = res["timings"]["solve_s"]
        if name.startswith("fine") and base is None:
            base = t
        up = f"{base / t:.2f}" if name.startswith("fine") else "-"
        ex = res["eta_min_extrapolated"].get("C")
        print(f"{name:<24}{n:>6}{res['dofs']:>9}{t:>11.2f}{up:>10}{res['C']:>9.4f}{ex:>11.4f}")


if __name__ == "__main__":
    main()
