"""
A DEM run beside the theories (stored run)
==========================================

``hopperflow dem run`` simulates the hopper particle by particle in LAMMPS (the ``dem``
extra) and writes a run directory; :func:`hopperflow.dem.load` reads it back without
LAMMPS, and :func:`hopperflow.dem.compare.figure` draws the measured profiles and ``C``
beside every model solved for the run's own ``mu``, hopper, measured ``r1`` and solids
fraction — the figure of ``hopperflow dem compare``. This example draws a **stored**
run, ``examples/data/dem_small`` (result.json, timeseries.csv, profiles.csv, fields.csv and
the manifest hopperflow.json), made by::

    hopperflow dem run --mu 0.3 --alpha 30 --outlet-diameter 0.032 \\
        --particle-diameter 0.004 --particles 2000 --time 0.3 --out dem_small

(about 20 s on one core; the first run of the DEM guide page). 2000 particles fill the
cone only to ``r1 ~ 1.9``, nowhere near the paper's 10: the models are solved there.
"""

from pathlib import Path

from hopperflow import dem
from hopperflow.dem import compare as dem_compare

try:  # the gallery build runs the script from examples/; a reader may run it anywhere
    HERE = Path(__file__).resolve().parent
except NameError:
    HERE = Path.cwd()
run = dem.load(HERE / "data" / "dem_small")

start, end = run.steady_window_s
print(f"W = {run.W:.4f} +- {run.W_err:.4f} kg/s over [{start:.3f}, {end:.3f}] s")
print(f"C = {run.C:.4f} (k = 1.5), {run.C_no_annulus:.4f} (k = 0)")
print(f"rho_b = {run.bulk_density:.1f} kg/m^3, r1/r0 = {run.r1_hat:.3f}")

# %%
# The run's C beside each theory's, both without the empty annulus (k = 0), the form
# the radial theories give.

for row in dem_compare.table([run]):
    print(f"{row['run']}: DEM C = {row['C_dem']:.4f} +- {row['C_dem_err']:.4f}")
    for name, C in row["C_models"].items():
        print(f"  {name:28s} C = {C:.4f} ({100 * (C / row['C_dem'] - 1):+.0f} % against DEM)")
    print("  " + "; ".join(row["notes"]))

# %%
# The profiles (K, f, the radial stress and the fabric against r/r0) and C.

fig = dem_compare.figure([run])
