"""Cost of running the hopper in DEM at the paper's scale, measured side by side in one run.

    python benchmarks/bench_dem.py [--particles 30000] [--time 0.1] [--ranks 1,2]
                                   [--fill-particles 12000] [--skip-fill]

(1) The fill: the same periodic wedge (B = 8 d, d = 4 mm, mu = 0.3, ``--fill-particles``
grains) filled and settled with LAMMPS' random fill (``--fill random``, in rounds) and
with hopperflow's packed fill (``--fill pack``, all at once), one after the other on one
rank: fill and settling wall time and the speed-up.

(2) The discharge: a ``--particles`` periodic wedge (packed fill) run once per rank count
with ``[mpiexec -n N] python -m hopperflow dem run ... --json`` in a fresh run directory:
fill, settling and discharge wall times, the discharge's LAMMPS time and the Python time
beside it (snapshots, recycling, binning, field maps, fabric, checkpoints) as a share of
the discharge, steps/s, particle-steps/s, and the speed-up over one rank. Needs the dem
extra (``pip install "hopperflow[dem]"``). Run it alone on the machine (it times itself).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HOPPER = ["--mu", "0.3", "--alpha", "30", "--outlet-width", "0.032", "--particle-diameter",
          "0.004", "--geometry", "wedge"]  # fmt: skip


def run(ranks: int, particles: int, time: float, out: Path) -> dict:
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or "mpiexec"
    cmd = [mpiexec, "-n", str(ranks)] if ranks > 1 else []
    cmd += [sys.executable, "-m", "hopperflow", "dem", "run", *HOPPER, "--fill", "pack"]
    cmd += ["--particles", str(particles), "--time", str(time), "--out", str(out), "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"bench_dem: {' '.join(cmd)} failed: {done.stderr.strip()}")
    return json.loads(done.stdout)


def fill_only(fill: str, particles: int) -> dict:
    """Build, fill and settle one wedge (in this process); the phases' wall times."""
    import time

    from hopperflow.dem import DEMInputs
    from hopperflow.dem.simulation import HopperSimulation

    p = DEMInputs(mu=0.3, alpha_deg=30.0, outlet=0.032, particle_diameter=0.004,
                  geometry="wedge", particles=particles, fill=fill)  # fmt: skip
    sim = HopperSimulation(p)
    t0 = time.perf_counter()
    sim.build()
    sim.fill()
    t1 = time.perf_counter()
    sim._settle_start = sim._step()
    sim.settle()
    t2 = time.perf_counter()
    sim.close()
    return {"fill_s": t1 - t0, "settle_s": t2 - t1, "settle_simulated_s":
            sim.raw.timings["settle_simulated_s"], "wall_height": p.wall_height}  # fmt: skip


def fill_table(particles: int) -> None:
    rows = {}
    for fill in ("random", "pack"):
        cmd = [sys.executable, __file__, "--fill-only", fill, "--fill-particles", str(particles)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            sys.exit(f"bench_dem: {' '.join(cmd)} failed: {done.stderr.strip()}")
        rows[fill] = json.loads(done.stdout.splitlines()[-1])
    print(f"(1) fill and settle: 30-degree periodic wedge, B = 8 d, {particles} particles, 1 rank")
    print("fill    walls [m]  fill [s]  settle [s]  settled after [s simulated]  total [s]")
    for fill, r in rows.items():
        total = r["fill_s"] + r["settle_s"]
        print(f"{fill:<6}  {r['wall_height']:>9.3f}  {r['fill_s']:>8.1f}  {r['settle_s']:>10.1f}  "
              f"{r['settle_simulated_s']:>27.2f}  {total:>9.1f}")  # fmt: skip
    a, b = (rows[f]["fill_s"] + rows[f]["settle_s"] for f in ("random", "pack"))
    print(f"speed-up of fill + settle, random over pack: {a / b:.1f}x")
    print()


def discharge_table(particles: int, time: float, ranks: list[int]) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in ranks:
            rows.append((n, run(n, particles, time, Path(tmp) / f"run{n}")))
    first = rows[0][1]
    print(
        f"(2) discharge: 30-degree periodic wedge, B = 8 d, {particles} particles (packed fill, "
        f"r1/r0 = {first['r1_hat']:.2f}), {time:g} s of discharge, dt = "
        f"{first['inputs']['timestep']:g} s, {os.cpu_count()} cores"
    )
    print("ranks  fill [s]  settle [s]  discharge [s]  LAMMPS [s]  Python [s]  Python share  "
          "steps/s  particle-steps/s  speed-up  W [kg/s]")  # fmt: skip
    base = first["timings"]["discharge_wall_s"]
    for n, res in rows:
        t = res["timings"]
        share = t["discharge_python_s"] / t["discharge_wall_s"]
        print(
            f"{n:>5}  {t['fill_s']:>8.1f}  {t['settle_s']:>10.1f}  {t['discharge_wall_s']:>13.1f}  "
            f"{t['discharge_lammps_s']:>10.1f}  {t['discharge_python_s']:>10.2f}  "
            f"{100 * share:>11.1f}%  {t['steps_per_s']:>7.0f}  {t['particle_steps_per_s']:>16.3g}  "
            f"{base / t['discharge_wall_s']:>8.2f}  {res['W']:.4f} +- {res['W_err']:.4f}"
        )
    print(
        "Python share: the Python side's time over the discharge's wall time; speed-up: one "
        "rank's discharge wall time over this one's"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=30000)
    ap.add_argument("--time", type=float, default=0.1)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--fill-particles", type=int, default=12000)
    ap.add_argument("--skip-fill", action="store_true", help="leave out (1)")
    ap.add_argument("--fill-only", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.fill_only:
        print(json.dumps(fill_only(a.fill_only, a.fill_particles)))
        return
    if not a.skip_fill:
        fill_table(a.fill_particles)
    discharge_table(a.particles, a.time, [int(x) for x in a.ranks.split(",")])


if __name__ == "__main__":
    main()
