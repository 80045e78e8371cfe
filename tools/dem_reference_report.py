"""The tables and figures of docs/validation/dem_reference.md, from the reference set.

    python tools/dem_reference_report.py [--figures docs/validation/figures]

Reads every reference run (hopperflow.validation.dem; no LAMMPS needed), solves every
radial model at each run's own measured r1/r0 and solids fraction, and prints Markdown
tables: per parameter set the DEM's C (both Beverloo forms) beside the theories' C; the
bulk K, f and A_rr (and a wedge's Kz) beside the models' means over the same bins; the
accumulated strain along the axis. With --figures it draws the comparison figures with
the same library calls as `hopperflow dem compare` and `hopperflow dem fields`.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from hopperflow.dem import compare as cmp
from hopperflow.dem import load, reference


def runs():
    out = defaultdict(list)
    for n in reference.names():
        r = load(reference.PREFIX + n)
        p = r.inputs
        wall = "same" if p.wall_friction is None else f"{p.wall_friction:g}"
        out[(p.geometry, p.particles, p.mu, wall)].append((n, r))
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2], kv[0][3])))


def _ms(values, errs=None):
    v = np.asarray(values, dtype=float)
    if v.size > 1:
        return f"{v.mean():.3f} ± {v.std(ddof=1):.3f}"
    return f"{v[0]:.3f} ± {errs[0]:.3f}" if errs is not None else f"{v[0]:.3f}"


def C_table(groups) -> str:
    rows = ["| hopper | μ | tan φw | seeds | r̂1 | φ_b | DEM C (k = 0) | DEM C (k = 1.5) | NSD "
            "| no NSD | HGT | rough NSD (slice) | rough no NSD (slice) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (geo, n, mu, _wall), rs in groups.items():
        res = [r for _, r in rs]
        pr = [cmp.predictions(r) for r in res]
        c0 = [r.C_no_annulus for r in res]
        e0 = [r.C_no_annulus * r.W_err / r.W for r in res]

        def model(key, pr=pr):
            v = [p["C"].get(key) for p in pr]
            return "–" if any(x is None for x in v) else f"{np.mean(v):.3f}"

        rows.append(
            f"| {geo} N = {n} | {mu:g} | {res[0].inputs.mu_wall:g} | {len(res)} | "
            f"{np.mean([r.r1_hat for r in res]):.2f} | {np.mean([r.phi_bulk for r in res]):.3f} "
            f"| {_ms(c0, e0)} | {_ms([r.C for r in res], [r.C_err for r in res])} | "
            f"{model('nsd')} | {model('no-nsd')} | {model('hgt')} | "
            f"{model('rough-nsd (slice)')} | {model('rough-no-nsd (slice)')} |"
        )
    return "\n".join(rows)


def _model_bulk(sol, lo, hi, attr):
    v = getattr(sol, attr, None)
    if v is None:
        return None
    sel = (sol.r >= lo) & (sol.r <= hi)
    return float(np.mean(np.asarray(v)[sel])) if sel.any() else None


def bulk_table(groups) -> str:
    rows = ["| hopper | μ | tan φw | bulk r̂ | DEM K | NSD K | no-NSD K | DEM f | NSD f | "
            "DEM A_rr | NSD A_rr | no-NSD A_rr | DEM Kz | NSD Kz | no-NSD Kz |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (geo, n, mu, _wall), rs in groups.items():
        vals = defaultdict(list)
        for _, r in rs:
            b = r.to_json()["bulk"]
            if b is None:
                continue
            lo, hi = b["r_over_r0"]
            sols = cmp.predictions(r, rough=False)["radial"]
            vals["range"].append((lo, hi))
            for q in ("K", "f", "A_rr", "K3"):
                vals["dem " + q].append(b[q])
            for m in ("nsd", "no-nsd"):
                for q, attr in (("K", "K"), ("f", "f"), ("A_rr", "A_rr"), ("K3", "Kz")):
                    vals[f"{m} {q}"].append(_model_bulk(sols[m], lo, hi, attr))

        def g(key, vals=vals):
            v = vals.get(key, [])
            return "–" if not v or any(x is None for x in v) else f"{np.mean(v):.3f}"

        lo = np.mean([a for a, _ in vals["range"]]) if vals["range"] else float("nan")
        hi = np.mean([b for _, b in vals["range"]]) if vals["range"] else float("nan")
        kz = (g("dem K3"), g("nsd K3"), g("no-nsd K3")) if geo == "wedge" else ("–",) * 3
        rows.append(
            f"| {geo} N = {n} | {mu:g} | {rs[0][1].inputs.mu_wall:g} | {lo:.2f}–{hi:.2f} | "
            f"{g('dem K')} | {g('nsd K')} | {g('no-nsd K')} | {g('dem f')} | {g('nsd f')} | "
            f"{g('dem A_rr')} | {g('nsd A_rr')} | {g('no-nsd A_rr')} | {' | '.join(kz)} |"
        )
    return "\n".join(rows)


def strain_table(groups) -> str:
    """The strain the material on the axis has undergone since the opening,
    |v_r| t / r, from the field maps' axis cells: where it is above 0.1 and 0.3."""
    rows = ["| hopper | μ | tan φw | r̂1 | strain > 0.3 below r̂ | strain > 0.1 below r̂ |",
            "|---|---|---|---|---|---|"]  # fmt: skip
    for (geo, n, mu, _wall), rs in groups.items():
        out = []
        for _, r in rs:
            f = r.fields
            axis = np.isclose(f["theta_lo_deg"], 0.0) & np.isfinite(f["v_r"])
            axis &= f["r_hi_over_r0"] <= r.r1_hat  # below the free surface
            rr, v = f["r_over_r0"][axis], f["v_r"][axis]
            strain = np.abs(v) * r.inputs.time / (rr * r.inputs.r0)
            out.append([_below(rr, strain, s) for s in (0.3, 0.1)])
        a = np.mean([o[0] for o in out])
        b = np.mean([o[1] for o in out])
        rows.append(
            f"| {geo} N = {n} | {mu:g} | {rs[0][1].inputs.mu_wall:g} | "
            f"{np.mean([r.r1_hat for _, r in rs]):.2f} | {a:.2f} | {b:.2f} |"
        )
    return "\n".join(rows)


def _below(r, strain, level) -> float:
    """The largest r below which the strain stays above ``level`` (from the outlet up)."""
    order = np.argsort(r)
    r, s = r[order], strain[order]
    above = s > level
    if not above[0]:
        return float(r[0])
    k = int(np.argmin(above)) if not above.all() else len(r)
    return float(r[k - 1])


def figures(groups, out: Path) -> None:
    from hopperflow.cli.dem_more import save_figure_to
    from hopperflow.dem.plots import fields_figure

    out.mkdir(parents=True, exist_ok=True)
    # mu = 0.3, seed 1: the cones with smooth walls (the radial models' walls), short and
    # tall; the wedge with smooth walls and with tan phi_w = mu
    cones, wedges = [], []
    for (geo, _n, mu, _wall), rs in groups.items():
        name, run = rs[0]
        if mu != 0.3:
            continue
        if geo == "cone" and run.inputs.mu_wall == 0:
            cones.append(run)
        elif geo == "wedge":
            wedges.append(run)
    if cones:
        save_figure_to(cmp.figure(cones), out / "dem_reference_cones.png")
    if wedges:
        save_figure_to(cmp.figure(wedges), out / "dem_reference_wedge.png")
        save_figure_to(fields_figure(wedges[-1]), out / "dem_reference_wedge_fields.png")
    if cones:
        save_figure_to(fields_figure(cones[-1]), out / "dem_reference_cone_fields.png")
    for name in sorted(out.glob("dem_reference_*.png")):
        print(f"wrote {name}")


def main() -> None:
    import warnings

    # the NSD K falls below 3/2 at the outlet of the short smooth cones: said on the page
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", default=None, help="directory to draw the figures into")
    a = ap.parse_args()
    groups = runs()
    print(C_table(groups), end="\n\n")
    print(bulk_table(groups), end="\n\n")
    print(strain_table(groups))
    if a.figures:
        figures(groups, Path(a.figures))


if __name__ == "__main__":
    main()
