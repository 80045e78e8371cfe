"""
A silo drained to the end in DEM, beside every theory
=====================================================

Two of the stored silo drains (``hopperflow.validation.silo``): a 30-degree cone of
8 grains' outlet under a cylinder of 20 grains, 12 000 grains of 4 mm with friction 0.3,
smooth and rough (wall friction 0.3) walls, drained in LAMMPS until the last grain is
gone. Left: the mass left against time, the DEM's (black) and each theory's on the same
silo from the same fill at the settled fill's bulk density
(:func:`hopperflow.empty.with_dem`), for the smooth-walled run (the radial models' own
condition). Right: the DEM's rate against its measured surface height (over windows of
0.1 s, the first, the outlet's opening, left out); the dotted line is the hopper's
top. The tables give each theory's time to empty against the DEM's, and the rate's
dependence on the head in the bin (Janssen's K from ``sin(delta) = mu_s``,
the grains' own steady friction measured in the shear cell).
"""

import math

import matplotlib.pyplot as plt
import numpy as np

from hopperflow import dem
from hopperflow.dem import reference
from hopperflow.empty import with_dem
from hopperflow.materials import sets
from hopperflow.plotting import FIGURE_WIDTH
from hopperflow.theories import THEORIES

SETS = {0.1: "dem-hertz-mu0.1", 0.3: "dem-hertz-mu0.3", 1.0: "dem-hertz-mu1.0"}
THEORY_ROWS = ("nsd", "no-nsd", "beverloo", "brown-richards")
#: The mu = 0.3 drains, smooth and rough (the page has the commands for the other two).
RUNS = ("silo-cone-n12000-mu0.3-w0", "silo-cone-n12000-mu0.3-wsame")


def head_slope(d, lo, hi):
    """A theory's (W(hi) - W(lo)) / (hi - lo) over the fill [kg/s per m]."""
    h, W = d.fill_height[::-1], d.rate[::-1]
    return (np.interp(hi, h, W) - np.interp(lo, h, W)) / (hi - lo)


fig, (ax, ax2) = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 2.8), layout="constrained")
short = {"silo-cone-n12000-": "", "-wsame": " w=mu", "-w0": " w=0"}
print("time to empty: DEM [s], each theory against it [%]")
print(f"{'run':<11}{'DEM':>6}" + "".join(f"{n[:9]:>10}" for n in THEORY_ROWS))
heads = []
for name in RUNS:
    run = dem.load(reference.PREFIX + name)
    p = run.inputs
    m = sets.load(SETS[p.mu])
    delta = math.degrees(math.asin(m.mu_i.mu_s))
    e = with_dem(run, name, material={"mu_i": m.mu_i, "internal_friction_angle_deg": delta},
                 theories=THEORY_ROWS)  # fmt: skip
    vs = e.versus_dem()
    tag = name
    for a, b in short.items():
        tag = tag.replace(a, b)
    cells = "".join(f"{vs[n]:>+9.0f}%" if n in vs else f"{'-':>10}" for n in THEORY_ROWS)
    print(f"{tag:<11}{e.dem.time_to_empty:>6.2f}{cells}")
    fit = run.drain["head"]["bin"]
    lo, hi = fit["h_range"]
    per = {n: head_slope(d, lo, hi) * p.bin / d.rate[0] for n, d in e.theories.items()}
    heads.append((tag, fit, p.bin, per))
    rate = run.drain["rate"]
    label = f"mu = {p.mu:g}, mu_w = {p.mu_wall:g}"
    # the first window holds the outlet's opening: left out, as in the fits
    ax2.plot(rate["h"][1:], rate["W"][1:], marker=".", ms=3, lw=0.8, label=label)
    if p.mu_wall == 0:
        for n, d in e.theories.items():
            ax.plot(d.time, d.mass, **THEORIES[n].style)
        ax.plot(e.dem.time, e.dem.mass, color="black", lw=1.6, label=f"DEM ({label})")
        ax2.axvline(p.transition_height, color="0.7", ls=":", lw=0.8)
print("\nhead dependence in the bin: dW/dh x D_b / W [%]")
print(f"{'run':<11}{'DEM':>13}" + "".join(f"{n[:9]:>10}" for n in ("nsd", "no-nsd", "beverloo")))
for tag, fit, D, per in heads:
    dem_per = 100 * fit["slope"] * D / fit["W_mean"]
    err = 100 * fit["slope_err"] * D / fit["W_mean"]
    print(f"{tag:<11}{dem_per:>+7.1f} +-{err:>3.0f}"
          + "".join(f"{100 * per[n]:>+10.1f}" for n in ("nsd", "no-nsd", "beverloo")))  # fmt: skip
ax.set(xlabel="time [s]", ylabel="mass left [kg]", xlim=(0, None), ylim=(0, None))
ax.legend(fontsize=5)
ax2.set(xlabel="surface [m]", ylabel="W [kg/s]", xlim=(0, None), ylim=(0, None))
ax2.legend(fontsize=5)
