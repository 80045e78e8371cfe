"""The tables of docs/validation/silo.md, from the stored silo drains.

    python tools/silo_report.py [--continuum]

Reads every stored silo drain (hopperflow.validation.silo; no LAMMPS needed), sets every
theory beside it with :func:`hopperflow.empty.with_dem` (the run's silo, grains and fill
at its settled bulk density; the grains' own mu(I) from the shear cell, ``--material
dem-hertz-muMU``, and delta from their steady friction, sin(delta) = mu_s), and prints
Markdown tables: the runs; the rate's dependence on the head in the bin, the DEM's and
each theory's over the same heights; each theory's time to empty against the DEM's; the
bin wall's normal stress beside Janssen's. With ``--continuum`` (the continuum extra,
Python >= 3.12; about a minute a drain) the 2-D continuum's quasi-steady rows too, mu(I)
and the microstructural model with NSD. Nothing is fitted to the drains.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from hopperflow import dem
from hopperflow.dem import reference
from hopperflow.empty import with_dem
from hopperflow.materials import sets
from hopperflow.stress_field.janssen import jaky_K

SETS = {0.1: "dem-hertz-mu0.1", 0.3: "dem-hertz-mu0.3", 1.0: "dem-hertz-mu1.0"}
THEORIES = ("nsd", "no-nsd", "hgt", "hgt-delta", "mu-i", "beverloo", "rose-tanaka",
            "brown-richards")  # fmt: skip
HEAD = ("nsd", "no-nsd", "hgt-delta", "mu-i", "beverloo")


def table(head, rows) -> str:
    return "\n".join(
        ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        + ["| " + " | ".join(r) + " |" for r in rows]
    )


def per_bin_width(d, lo, hi, D) -> float:
    """A theory's (W(hi) - W(lo)) / (hi - lo) x D_b / W(mid), in per cent."""
    h, W = d.fill_height[::-1], d.rate[::-1]
    slope = (np.interp(hi, h, W) - np.interp(lo, h, W)) / (hi - lo)
    return 100 * slope * D / np.interp(0.5 * (lo + hi), h, W)


def janssen(rho, g, D, mu_w, K, z):
    if mu_w == 0:
        return rho * g * z
    return rho * g * D / (4 * mu_w * K) * (1 - np.exp(-4 * mu_w * K * z / D))


def wall_rows(name, p, d, rho, delta) -> list:
    """The bin wall's normal stress near 0.04 and 0.08 m deep, settled and discharging,
    beside Janssen's with Jaky's K (the run's wall friction, the settled bulk density)."""
    K = float(jaky_K(delta))
    rows = []
    for state in ("filled", "discharge"):
        w = d["wall"].get(state)
        if not w or not w["depth"]:
            continue
        z, s, tau = (np.asarray(w[k]) for k in ("depth", "sigma_w", "tau_w"))
        for depth in (0.04, 0.08):
            i = int(np.argmin(abs(z - depth)))
            if abs(z[i] - depth) > 0.01:
                continue
            sv = janssen(rho, p.g, p.bin, p.mu_wall, K, z[i])
            err = f" ± {w['sigma_w_err'][i]:.0f}" if state == "discharge" else ""
            rows.append([f"`{name}`", "settled" if state == "filled" else "discharging",
                         f"{z[i]:.3f}", f"{s[i]:.0f}{err}", f"{K * sv:.0f}", f"{sv:.0f}",
                         f"{rho * p.g * z[i]:.0f}", f"{s[i] / sv:.2f}",
                         f"{tau[i] / s[i]:.2f}"])  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--continuum", action="store_true", help="add the continuum's rows")
    continuum = parser.parse_args().continuum
    extra = ("continuum", "continuum-nsd") if continuum else ()
    theories, head = (*THEORIES, *extra), (*HEAD, *extra)
    index = reference.silo_index()["runs"]
    runs, heads, times, walls = [], [], [], []
    for name in reference.silo_names():
        res = dem.load(reference.PREFIX + name)
        p, d = res.inputs, res.drain
        m = sets.load(SETS[p.mu])
        delta = math.degrees(math.asin(m.mu_i.mu_s))
        e = with_dem(res, name, material={"mu_i": m.mu_i, "internal_friction_angle_deg": delta},
                     theories=theories, continuum=continuum)  # fmt: skip
        rho = d["fill_mass"] / p.volume_below(d["filled_surface"])
        f = d["time_to_fraction"]
        runs.append([f"`{name}`", f"{p.mu:g}", f"{p.mu_wall:g}", f"{d['filled_surface']:.4f}",
                     f"{rho:.0f}", f"{d['time_to_empty']:.2f}", f"{f['0.5']:.2f} / {f['0.9']:.2f}",
                     f"{e.dem.initial_rate:.3f}", f"{index[name]['wall_s']:.0f}"])  # fmt: skip
        fit = d["head"]["bin"]
        lo, hi = fit["h_range"]
        scale = 100 * p.bin / fit["W_mean"]
        theirs = [f"{per_bin_width(e.theories[n], lo, hi, p.bin):+.1f}" if n in e.theories
                  else "–" for n in head]  # fmt: skip
        mine = f"{fit['slope'] * scale:+.1f} ± {fit['slope_err'] * scale:.1f}"
        low = d["head"]["hopper"]
        last = f"{low['W_mean']:.3f} ({low['W_mean'] / fit['W_mean']:.0%})" if low else "–"
        heads.append([f"`{name}`", f"{fit['W_mean']:.3f}", mine, last, *theirs])
        vs = e.versus_dem()
        times.append([f"`{name}`", f"{delta:.1f}", f"{e.dem.time_to_empty:.2f}"]
                     + [f"{vs[n]:+.0f} %" if n in vs else "–" for n in theories])  # fmt: skip
        walls += wall_rows(name, p, d, rho, delta)
    print(table(["run", "μ", "μw", "surface [m]", "ρb [kg/m³]", "t_empty [s]",
                 "t50 / t90 [s]", "W0 [kg/s]", "wall time [s]"], runs))  # fmt: skip
    print()
    print(table(["run", "DEM W in the bin [kg/s]", "DEM [% per D_b]",
                 "DEM W in the hopper [kg/s]", *head], heads))  # fmt: skip
    print()
    print(table(["run", "δ [deg]", "DEM t_empty [s]", *theories], times))
    print()
    cols = ["run", "state", "depth [m]", "DEM σw [Pa]", "Janssen Kσv [Pa]", "Janssen σv [Pa]",
            "ρb g z [Pa]", "DEM σw / Janssen σv", "DEM τw/σw"]  # fmt: skip
    print(table(cols, walls))


if __name__ == "__main__":
    main()
