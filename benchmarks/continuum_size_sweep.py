"""Does a continuum with a grain scale give Beverloo's k? The 2-D solver's size sweep: the
DEM size sweep's hoppers (a 30-degree cone and wedge, D_o = B = 5 to 16 d, d = 4 mm, the
fill scaled with the outlet so that its shape is the same at every size) with the DEM
grains' own mu(I) (the shear cell's ``dem-hertz-mu0.3`` set), smooth walls and
mu_w = 0.3, three rheologies: the measured Jop law (``jop``), its linear form
mu = mu_s + b I at the same initial slope (``linear``: Jop's at I0 -> infinity), and the
nonlocal fluidity (A = 0.48) on that linear law (``nonlocal``; ``nonlocal-zero-flux``
with no flux of fluidity through the outlet, the cone with smooth walls only) and on
the measured Jop law itself (``nonlocal-jop``); the microstructural model (NSD, the
grains' particle friction 0.3) quasi-static (``nsd``) and with the rate-dependent part
of the measured Jop law added to its friction (``nsd-rate``).

    python benchmarks/continuum_size_sweep.py [--out rows.json] [--geometries cone,wedge]
        [--walls smooth,rough] [--variants jop,linear,nonlocal,...,nsd,nsd-rate]
        [--sizes 5,6,8,10,12,16] [--report DIR]

Needs Python >= 3.12 and the continuum extra for the solves (``--report`` alone runs
anywhere). A campaign, not a test: each case is solved here with
:func:`hopperflow.continuum.solve` (the default eps and eta_min schedules, no mesh study:
the default mesh is the outlet's half-width over 24, self-similar with the hopper), its
row written to ``--out`` as it comes (a case already there is not solved again).
``--report DIR`` writes, from the rows and the DEM size sweep's runs in the reference set
(campaign ``sizes-mu0.3``), the tables
of C (k = 0) against the outlet in grains, the Beverloo fits (C and k with their standard
errors, unweighted: the solves' numerical errors are mostly below 1 % and at most
:data:`MAX_ERROR`; a converged solve with a larger one is shown in brackets and left
out, as an unconverged one is) and the figure, every
solve's W and C extrapolated to eta_min = 0 (its own extrapolation, so that a solve whose
viscosity-floor halvings stopped early stands beside the others). Nothing
is tuned: the tables are what comes out.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

D = 0.004
MATERIAL = "dem-hertz-mu0.3"
VARIANTS = (
    "jop",
    "linear",
    "nonlocal",
    "nonlocal-jop",
    "nonlocal-zero-flux",
    "dilatant",
    "nsd",
    "nsd-rate",
)
WALLS = {"smooth": 0.0, "rough": 0.3}
SIZES = (5, 6, 8, 10, 12, 16)
BIG_I0 = 1e3  # Jop's law at I0 = 1e3 is the linear law to 1e-3 at I = 1
AMPLITUDE = 0.48
DEM_CAMPAIGN = "sizes-mu0.3"  # the DEM size sweep in hopperflow's reference set


def cases(geometries, walls, variants, sizes):
    for geo in geometries:
        for wall in walls:
            for var in variants:
                if var == "nonlocal-zero-flux" and (geo, wall) != ("cone", "smooth"):
                    continue
                for n in sizes:
                    yield f"{geo}/{wall}/{var}/{n:g}", (geo, wall, var, float(n))


def inputs_of(geo, wall, var, n):
    from hopperflow.continuum import ContinuumInputs
    from hopperflow.materials.sets import load

    m = load(MATERIAL).mu_i
    kw = dict(alpha_deg=30.0, outlet=n * D, height=0.036 * n / 8, particle_diameter=D,
              phi=0.56, geometry=geo, wall="coulomb", wall_friction=WALLS[wall],
              mesh_study=(), mu_s=m.mu_s, mu_2=m.mu_2, I0=m.I0, mu_i_name=m.name)  # fmt: skip
    if var == "linear":
        b = (m.mu_2 - m.mu_s) / m.I0
        kw.update(I0=BIG_I0, mu_2=m.mu_s + b * BIG_I0, mu_i_name=f"{m.name}, linear")
    elif var.startswith("nonlocal"):
        outlet = "zero-flux" if var.endswith("zero-flux") else "local"
        law = "jop" if var.endswith("jop") else "linear"
        kw.update(nonlocal_amplitude=AMPLITUDE, fluidity_outlet=outlet, fluidity_law=law)
    elif var == "dilatant":  # the measured phi(I): phi_max its phi at rest, the default floor
        phi_i = load(MATERIAL).phi_i
        kw.update(phi=phi_i.phi_max, delta_phi=phi_i.delta_phi)
    elif var == "nsd":  # the quasi-static model: no mu(I) constants
        for key in ("mu_s", "mu_2", "I0", "mu_i_name"):
            del kw[key]
        kw.update(model="nsd", mu=0.3)
    elif var == "nsd-rate":  # the measured Jop law's rate-dependent part added
        kw.update(model="nsd", mu=0.3, rate_dependence=True)
    return ContinuumInputs(**kw)


def row_of(res, seconds) -> dict:
    import numpy as np

    u = res.uncertainty or {}
    done = [s for s in res.stages if s["converged"] and s["kind"] != "stokes"]
    prof = res.axis_profiles
    z, inertial = (np.asarray(prof.get(k, []), dtype=float) for k in ("z", "I"))
    half = res.inputs.outlet / 2  # I on the axis an outlet radius up: where the rate is set
    I_R = float(np.interp(half, z, inertial)) if z.size and z[0] <= half <= z[-1] else None
    return {
        "converged": res.converged,
        "status": res.status,
        "W": res.W,
        "C": res.C,
        "C_last": done[-1]["C"] if done else None,
        "C_eta_min_0": res.eta_min_extrapolated.get("C"),
        "error": u.get("total"),
        "rho_b": res.inputs.rho_b,
        "outlet": res.inputs.outlet,
        "I_axis_R": I_R,
        "radial_C": {k: v.get("C") for k, v in res.radial_models.items()},
        "dofs": res.dofs,
        "solve_s": res.timings.get("solve_s"),
        "wall_s": seconds,
    }


def solve_all(store: Path, todo) -> dict:
    from hopperflow.continuum import solve

    done = json.loads(store.read_text()) if store.exists() else {}
    for key, case in todo:
        if key in done:
            continue
        t0 = time.perf_counter()
        res = None
        try:
            res = solve(inputs_of(*case), fields=False)
        except Exception as exc:  # a case that does not converge is a row that says so
            res = getattr(exc, "result", None)
            if res is None:
                done[key] = {"converged": False, "status": f"failed: {exc}"}
        if res is not None:
            done[key] = row_of(res, time.perf_counter() - t0)
        print(f"{key}: {done[key]['status'][:100]}, {time.perf_counter() - t0:.0f} s", flush=True)
        store.write_text(json.dumps(done, indent=1) + "\n")
    return done


# ---------------------------------------------------------------------------- the report
LABEL = {"jop": "local μ(I), Jop", "linear": "local μ(I), linear",
         "nonlocal": "nonlocal on the linear law, A = 0.48",
         "nonlocal-jop": "nonlocal on Jop's law, A = 0.48",
         "nonlocal-zero-flux": "nonlocal, zero flux at the outlet",
         "dilatant": "local Jop with the measured φ(I)",
         "nsd": "microstructural (NSD), quasi-static",
         "nsd-rate": "microstructural + Jop's rate dependence", "dem": "DEM"}  # fmt: skip


def dem_rows() -> dict:
    """The DEM size sweep's runs of the reference set (campaign ``sizes-mu0.3``), by
    (geometry, wall): [(n, W, W_err, rho_b, C with k = 0)], a slot's W per its periodic
    depth."""
    from hopperflow.dem import load, reference

    idx = reference.index()
    out = {}
    for name in reference.names():
        if idx["runs"][name]["campaign"] != DEM_CAMPAIGN:
            continue
        run = load(reference.PREFIX + name)
        p = run.inputs
        wall = "smooth" if p.mu_wall == 0 else "rough"
        per = p.slot if p.geometry == "wedge" else 1.0
        out.setdefault((p.geometry, wall), []).append(
            (p.outlet / p.particle_diameter, run.W / per, run.W_err / per, run.bulk_density,
             run.C_no_annulus))  # fmt: skip
    return {k: sorted(v) for k, v in out.items()}


#: A converged solve whose numerical error (the result's ``uncertainty.total``) is above
#: this is left out of the fits and the figure and shown in brackets (one was: the rough
#: cone's nonlocal solve at 5 d, its eta_min halvings stopped at the start, 17 %).
MAX_ERROR = 0.05


def usable(r) -> bool:
    """A row that counts: converged, with a numerical error of at most :data:`MAX_ERROR`."""
    return bool(r.get("converged")) and (r.get("error") or 0.0) <= MAX_ERROR


def at_zero_floor(r) -> tuple[float, float]:
    """A row's ``(W, C)`` extrapolated to eta_min = 0 (the solve's own extrapolation: every
    row at the same floor, also one whose halvings stopped early), else as solved."""
    C0 = r.get("C_eta_min_0")
    if C0 is None:
        return r["W"], r["C"]
    return r["W"] * C0 / r["C"], C0


def fits(done, dem) -> list[dict]:
    """Beverloo's C and k per (geometry, walls, rheology), the DEM's beside, from the
    usable rows (:func:`usable`; a set at fewer than three sizes has none)."""
    import numpy as np

    from hopperflow.correlations import fit_beverloo

    out = []
    for (geo, wall), runs in sorted(dem.items()):
        sets = {"dem": [(n, W, e, rho) for n, W, e, rho, _ in runs]}
        for var in VARIANTS:
            rows = [(r["outlet"] / D, at_zero_floor(r)[0], None, r["rho_b"])
                    for k, r in done.items()
                    if k.startswith(f"{geo}/{wall}/{var}/") and usable(r)]  # fmt: skip
            if rows:
                sets[var] = sorted(rows)
        for var, rows in sets.items():
            n = np.array([r[0] for r in rows])
            row = {"geometry": geo, "walls": wall, "rheology": var, "sizes": [float(x) for x in n]}
            if len(rows) >= 3:
                errs = [r[2] for r in rows]
                f = fit_beverloo(n * D, [r[1] for r in rows], D, [r[3] for r in rows],
                                 geometry=geo,
                                 W_err=None if None in errs else errs)  # fmt: skip
                row.update(C=f.C, C_err=f.C_err, k=f.k, k_err=f.k_err,
                           residual_rel=f.residual_rel)  # fmt: skip
            out.append(row)
    return out


def _fmt(v, e, digits):
    return "–" if v is None else f"{v:.{digits}f} ± {e:.{digits}f}"


def fits_table(rows) -> str:
    lines = ["| geometry | walls | rheology | C | k | rms off the law | sizes |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        sizes = ", ".join(f"{n:g}" for n in r["sizes"])
        res = "–" if r.get("residual_rel") is None else f"{100 * r['residual_rel']:.2g} %"
        lines.append(
            f"| {r['geometry']} | {r['walls']} | {LABEL[r['rheology']]} | "
            f"{_fmt(r.get('C'), r.get('C_err'), 3)} | {_fmt(r.get('k'), r.get('k_err'), 2)} | "
            f"{res} | {sizes} |"
        )
    return "\n".join(lines) + "\n"


def size_table(done, dem) -> str:
    """C (k = 0) at each size, the DEM's first; [C] a solve that did not converge or whose
    error is above :data:`MAX_ERROR` (its last converged stage's C), – none."""
    lines = []
    for (geo, wall), runs in sorted(dem.items()):
        head = "| rheology | " + " | ".join(f"{n:g} d" for n in SIZES) + " |"
        title = (f"\n**{geo}, {wall} walls** (C with k = 0; in round brackets I on the axis "
                 "an outlet radius above the outlet; [C]: the solve did not converge, or "
                 f"its numerical error is above {100 * MAX_ERROR:g} %: its last converged "
                 "stage's C)\n")  # fmt: skip
        lines += [title, head, "|---|" + "---|" * len(SIZES)]
        by_n = {round(n): c for n, _, _, _, c in runs}
        lines.append("| DEM | " + " | ".join(f"{by_n[n]:.3f}" if n in by_n else "–"
                                              for n in SIZES) + " |")  # fmt: skip
        for var in VARIANTS:
            cells, any_row = [], False
            for n in SIZES:
                r = done.get(f"{geo}/{wall}/{var}/{n:g}")
                any_row |= r is not None
                if r is None:
                    cells.append("–")
                elif usable(r):
                    i_r = r.get("I_axis_R")
                    C = at_zero_floor(r)[1]
                    cells.append(f"{C:.3f}" + ("" if i_r is None else f" ({i_r:.2g})"))
                else:
                    cells.append("NO" if r.get("C_last") is None else f"[{r['C_last']:.3f}]")
            if any_row:
                lines.append(f"| {LABEL[var]} | " + " | ".join(cells) + " |")
        radial = [done.get(f"{geo}/{wall}/jop/{n:g}") for n in SIZES]
        if any(r and (r.get("radial_C") or {}).get("mu-i") for r in radial):
            lines.append("| radial μ(I), Jop (smooth walls) | " + " | ".join(
                f"{r['radial_C']['mu-i']:.3f}" if r and (r.get("radial_C") or {}).get("mu-i")
                else "–" for r in radial) + " |")  # fmt: skip
    return "\n".join(lines).lstrip() + "\n"


def figure(done, dem, fit_rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    panels = sorted(dem)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.9), sharex=True)
    style = {"dem": ("k", "o"), "jop": ("#CC79A7", "s"), "linear": ("#0072B2", "^"),
             "nonlocal": ("#009E73", "D"), "nonlocal-jop": ("#D55E00", "P"),
             "nonlocal-zero-flux": ("#E69F00", "v"), "dilatant": ("#56B4E9", "X"),
             "nsd": ("0.45", "<"), "nsd-rate": ("#B8860B", ">")}  # fmt: skip
    x = np.linspace(4.5, 17, 100)
    for ax, (geo, wall) in zip(np.atleast_1d(axes), panels, strict=True):
        m = 2.5 if geo == "cone" else 1.5
        pts = {"dem": [(n, c) for n, _, _, _, c in dem[(geo, wall)]]}
        for var in VARIANTS:
            mine = f"{geo}/{wall}/{var}/"
            pts[var] = sorted((r["outlet"] / D, at_zero_floor(r)[1]) for k, r in done.items()
                              if k.startswith(mine) and usable(r))  # fmt: skip
        for var, p in pts.items():
            if not p:
                continue
            color, marker = style[var]
            ax.plot(*zip(*p, strict=True), marker, color=color, ms=4, label=LABEL[var],
                    mfc="none" if var != "dem" else color)  # fmt: skip
            f = next((r for r in fit_rows if (r["geometry"], r["walls"], r["rheology"])
                      == (geo, wall, var) and r.get("C") is not None), None)  # fmt: skip
            if f:
                ax.plot(x, f["C"] * np.clip(1 - f["k"] / x, 0, None) ** m, "-", color=color,
                        lw=0.8)  # fmt: skip
        ax.set_title(f"{geo}, {wall} walls", fontsize=9)
        ax.set_xlabel("outlet in grains, $D_o/d$ ($B/d$)")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("C with k = 0")
    fullest = max(np.atleast_1d(axes), key=lambda ax: len(ax.get_legend_handles_labels()[0]))
    handles, labels = fullest.get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.16, 1, 1))  # the legend below the panels, off the data
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=5, frameon=False)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def report(done, directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    dem = dem_rows()
    rows = fits(done, dem)
    (directory / "rows.json").write_text(json.dumps(done, indent=1) + "\n")
    (directory / "fits.json").write_text(json.dumps(rows, indent=1) + "\n")
    (directory / "fits.md").write_text(fits_table(rows))
    (directory / "sizes.md").write_text(size_table(done, dem))
    figure(done, dem, rows, directory / "size_sweep_continuum.png")
    print(fits_table(rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="continuum_size_sweep.json")
    ap.add_argument("--geometries", default="cone,wedge")
    ap.add_argument("--walls", default="smooth,rough")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--sizes", default=",".join(str(n) for n in SIZES))
    ap.add_argument("--report", metavar="DIR", default=None,
                    help="only write the tables and the figure of --out into DIR")  # fmt: skip
    a = ap.parse_args()
    store = Path(a.out)
    if a.report:
        report(json.loads(store.read_text()), Path(a.report))
        return
    todo = cases(a.geometries.split(","), a.walls.split(","), a.variants.split(","),
                 [float(n) for n in a.sizes.split(",")])  # fmt: skip
    solve_all(store, todo)


if __name__ == "__main__":
    main()
