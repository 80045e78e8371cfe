"""``hopperflow rough``: wall friction in the microstructural model's hopper analysis."""

from __future__ import annotations

import math
import sys

from ..errors import InputError
from . import _options
from ._common import number, print_json

HELP = "wall friction for the microstructural model: the field and both flow-rate estimates"


def add_parser(sub) -> None:
    p = sub.add_parser("rough", help=HELP, description=HELP + ".")
    _options.add_case(p)
    _options.add(
        p, "--mu", "--alpha", "--wall-friction", "--phi-w", "--geometry", "--r1",
        help={
            "--alpha": "hopper half-angle [deg]; a comma list or start:stop:count sweeps",
            "--wall-friction": "wall friction tan(phi_w); a comma list or start:stop:count "
            "sweeps",
        },
        type={"--alpha": str, "--wall-friction": str},
    )  # fmt: skip
    p.add_argument(
        "--model", default="all", metavar="{all,nsd,no-nsd}", help="model(s) (default: all)"
    )
    p.add_argument(
        "--gravity",
        default="vertical",
        metavar="{vertical,radial}",
        help="gravity direction (default vertical; radial as in the smooth-wall paper)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--out", metavar="FILE", default=None,
        help="a sweep's rows as FILE.csv or FILE.json",
    )  # fmt: skip
    p.set_defaults(run=run, references=references)
    add_chart_parser(sub)


def references(args) -> list[str]:
    return ["sun_sundaresan_2011", "sun_sundaresan_2012", "brennen_pearce_1978"]


def _values(name, text):
    from ..sweep import parse_values

    return parse_values(name, str(text))


def _case(args):
    """The hopper and material, with the half-angles and wall frictions to sweep: lists from
    the command line, else the case file's one value."""
    alphas = _values("--alpha", args.alpha) if args.alpha is not None else None
    tpws = _values("--wall-friction", args.wall_friction) if args.wall_friction else None
    args.alpha = float(alphas[0]) if alphas is not None and len(alphas) == 1 else None
    args.wall_friction = float(tpws[0]) if tpws is not None and len(tpws) == 1 else None
    required = ["particle_friction"]
    if alphas is None:
        required.append("half_angle_deg")
    if tpws is None:
        required.append(("wall_friction", "wall_friction_angle_deg"))
    hopper, material, _ = _options.domain_of(args, required=required)
    alphas = [hopper.half_angle_deg] if alphas is None or len(alphas) == 1 else alphas
    tpws = [hopper.wall_friction] if tpws is None or len(tpws) == 1 else tpws
    return hopper, material, alphas, tpws


def run(args) -> int:
    from ..case import to_case
    from ..radial import R1_DEFAULT
    from ..stress_field import rough_wall as R

    if args.model not in ("all", "nsd", "no-nsd"):
        raise InputError(f"unknown model {args.model!r}; allowed: all, nsd, no-nsd")
    models = ("nsd", "no-nsd") if args.model == "all" else (args.model,)
    hopper, material, alphas, tpws = _case(args)
    r1 = R1_DEFAULT if hopper.r1 is None else hopper.r1
    if len(alphas) * len(tpws) > 1 or args.out is not None:
        case = to_case(hopper, material)
        return _sweep(args, material.mu, hopper.name, models, alphas, tpws, r1, case)
    alpha, tpw = float(alphas[0]), float(tpws[0])
    res = R.rough(material.mu, alpha, tpw, models, hopper.name, args.gravity, r1)
    inputs = {
        "mu": material.mu,
        "alpha_deg": alpha,
        "tan_phi_w": tpw,
        "geometry": hopper.name,
        "gravity": args.gravity,
        "r1": r1,
        "case": to_case(hopper, material),
    }
    if args.json:
        print_json({"inputs": inputs, "models": res})
        return 0
    print(
        f"mu = {material.mu:g}, {alpha:g}-degree {hopper.name}, tan(phi_w) = {tpw:.4g}, "
        f"{args.gravity} gravity, r1 = {r1:g}"
    )
    for name, m in res.items():
        print(
            f"{name}: cap {m['wall_friction_cap']:.4f}, t at the wall {m['t_wall']:.4g}, "
            f"wall/mean velocity {m['wall_velocity_ratio']:.4f}"
        )
        for meth, v in m["methods"].items():
            print(
                f"  {meth:<13} V_hat {v['V_hat']:.5f}  C_exact {v['C_exact']:.4f}  "
                f"C_small_angle {v['C_small_angle']:.4f}"
            )
    return 0


SWEEP_COLUMNS = (
    "model",
    "alpha_deg",
    "tan_phi_w",
    "wall_velocity_ratio",
    "t_wall",
    "V_hat_perturbation",
    "V_hat_slice",
    "C_exact_perturbation",
    "C_exact_slice",
    "error",
)


def _sweep(args, mu, geometry, models, alphas, tpws, r1, case) -> int:
    import json

    from ..store import claim_file, write_text
    from ..stress_field import rough_wall as R

    if args.json:
        raise InputError("--json is for one case; a sweep writes CSV (stdout) or --out FILE.json")
    if args.out is not None:
        if not args.out.endswith((".csv", ".json")):
            raise InputError(f"--out must end in .csv or .json; got {args.out!r}")
        claimed = claim_file(args.out, "rough-sweep")
    if len(alphas) * len(tpws) > 2000:
        raise InputError("a rough-wall sweep may have at most 2000 cases; split it")
    rows = R.sweep(mu, alphas, tpws, models, geometry, args.gravity, r1)
    if args.out is not None and args.out.endswith(".json"):
        inputs = {"mu": mu, "geometry": geometry, "gravity": args.gravity, "r1": r1,
                  "case": case}  # fmt: skip
        out = {"inputs": inputs, "columns": list(SWEEP_COLUMNS), "rows": rows}
        text = json.dumps(out, allow_nan=False)
    else:
        lines = [",".join(SWEEP_COLUMNS)]
        for r in rows:
            cells = []
            for c in SWEEP_COLUMNS:
                v = r.get(c, "")
                cells.append(
                    '"' + v.replace('"', "'") + '"'
                    if c == "error" and v
                    else repr(v)
                    if isinstance(v, float)
                    else str(v)
                )
            lines.append(",".join(cells))
        text = "\n".join(lines) + "\n"
    if args.out is None:
        print(text, end="")
    else:
        write_text(claimed, text)
        print(f"wrote {len(rows)} rows to {args.out}", file=sys.stderr)  # as sweep says
    return 0


CHART_HELP = "rough-wall figures: C against the wall friction, velocity and stress across"


def add_chart_parser(sub) -> None:
    p = sub.add_parser(
        "rough-chart", help=CHART_HELP,
        description=CHART_HELP + ". rough_C: C against tan(phi_w) up to 0.9 of the models' "
        "cap at --mu and --alpha; rough_field: the NSD field at half the cap for half-angles "
        "of 15, 30 and 45 degrees, whatever --alpha is.",
    )  # fmt: skip
    _options.add_case(p)
    _options.add(
        p, "--mu", "--alpha", "--geometry", "--r1",
        help={
            "--mu": "friction coefficient (default 0.3)",
            "--alpha": "half-angle [deg] (default 30)",
            "--r1": "top radius / arch radius (10; with --dem the runs' mean measured r1/r0)",
        },
    )  # fmt: skip
    p.add_argument("--points", type=int, default=9, help="tan(phi_w) values (default 9)")
    p.add_argument("--out", metavar="DIR", default="figures",
                   help="output directory (figures)")  # fmt: skip
    p.add_argument("--format", default="png,pdf", help="comma list of png, pdf, svg (png,pdf)")
    _options.add_dem_runs(
        p, "DEM run directories (dem run) of this mu, angle and geometry: their C is drawn"
    )
    _options.add(
        p, "--beverloo-k",
        help={"--beverloo-k": "the Beverloo form of every C on the chart, "
              "W/(rho_b sqrt(g) (D_o - k d)^(5/2)) (default 0, the theories' own form; 1.5 is "
              "the form of Beverloo's C = 0.58)"},
    )  # fmt: skip
    p.add_argument(
        "--outlet-grains",
        type=number,
        default=None,
        help="outlet size over the particle diameter, for a k > 0 form without --dem runs",
    )
    p.set_defaults(run=run_chart, references=references)


def run_chart(args) -> int:
    import numpy as np

    from .. import store
    from ..plotting import rough_field_figure, rough_wall_figure, save_figure
    from ..radial import flow_rate
    from ..stress_field import rough_wall as R
    from .figures import formats

    fmts = formats(args.format)
    if isinstance(args.points, bool) or not 3 <= args.points <= 50:
        raise InputError(f"--points must lie in [3, 50]; got {args.points}")
    hopper, material, _ = _options.domain_of(
        args, defaults={"particle_friction": 0.3, "half_angle_deg": 30.0}
    )
    geo, mu, alpha = hopper.geometry, material.mu, hopper.half_angle_deg
    dem_points, r1, ratio, left_out = _dem_points(args, geo, mu, hopper.r1)
    form = _form(args, geo, ratio)
    claimed = store.claim(args.out, "rough-chart")  # refused before the work
    with store.building(claimed) as out:
        cap = min(R.wall_friction_cap(mu, m, geo) for m in ("nsd", "no-nsd"))
        tw = np.linspace(0.0, 0.9 * cap, args.points)
        curves, smooth = {}, {}
        for model in ("nsd", "no-nsd"):
            smooth[model] = float(
                geo.beverloo_coefficient(flow_rate(mu, model, r1=r1, geometry=geo), "exact")
            )
            a, b = [], []
            for t in tw:
                fld = R.field(mu, alpha, t, model, geo)
                a.append(geo.beverloo_coefficient(R.perturbation_rate(fld, r1)[0], "exact"))
                b.append(geo.beverloo_coefficient(R.slice_rate(fld, r1), "exact"))
            curves[f"{model} perturbation"] = np.array(a)
            curves[f"{model} slice"] = np.array(b)
        curves = {k: form.scale * v for k, v in curves.items()}
        smooth = {k: form.scale * v for k, v in smooth.items()}
        if dem_points:
            dem_points = [(t, form.scale * C, form.scale * e) for t, C, e in dem_points]
        where = "the DEM runs' mean free surface" if dem_points and hopper.r1 is None else "given"
        title = (
            f"μ = {mu:g}, {geo.half_angle_deg:g}° {geo.name}: NSD and no-NSD models "
            f"(perturbation, slice) at r1/r0 = {r1:.3g} ({where}); {form.caption}"
            + "".join(f"; {n}" for n in left_out)
        )
        fig = rough_wall_figure(
            tw, curves, smooth, form.measured, dem_points, title,
            ylabel=form.ylabel, measured_label=form.measured_label,
        )  # fmt: skip
        paths = save_figure(fig, out / "rough_C", fmts)
        fields = [R.field(mu, a, 0.5 * cap, "nsd", geo.name) for a in (15.0, 30.0, 45.0)]
        paths += save_figure(rough_field_figure(fields), out / "rough_field", fmts)
    paths = [claimed.path / p.name for p in paths]
    for p in paths:
        print(p)
    return 0


def _dem_points(args, geo, mu, r1_given):
    """``([(tan_phi_w, C, C_err)], r1, D_o/d, notes)``: the DEM runs' C without the empty
    annulus (the models' form), the r1 to draw the models at, the runs' outlet in particle
    diameters, and the runs left out because the curves are not at their r1."""
    from ..radial import R1_DEFAULT

    if not args.dem:
        return None, R1_DEFAULT if r1_given is None else r1_given, None, []
    from ..dem import load

    runs = []
    for d in _options.dem_runs(args.dem):
        run = load(d)
        if not run.complete:
            from ..dem.result import not_finished

            raise not_finished(run, f"--dem {d!r}")
        p = run.inputs
        if (
            p.geometry != geo.name
            or abs(p.alpha_deg - geo.half_angle_deg) > 1e-9
            or abs(p.mu - mu) > 1e-9 * max(1.0, abs(mu))
        ):
            raise InputError(
                f"--dem {d!r} is a {p.alpha_deg:g}-degree {p.geometry} with mu = {p.mu:g}; the "
                f"chart is for a {geo.half_angle_deg:g}-degree {geo.name} with mu = {mu:g}"
            )
        if run.C_no_annulus is None or run.r1_hat is None:
            raise InputError(f"--dem {d!r} has no measured rate or free surface ({run.status})")
        runs.append((d, run))
    ratios = {round(r.inputs.outlet / r.inputs.particle_diameter, 9) for _, r in runs}
    ratio = ratios.pop() if len(ratios) == 1 else None
    r1s = [r.r1_hat for _, r in runs]
    if r1_given is None and max(r1s) > (1 + R1_MATCH) * min(r1s):
        raise InputError(
            "the DEM runs' free surfaces differ (r1/r0 = "
            + ", ".join(f"{x:.3g}" for x in r1s)
            + "), and the curves are drawn at one r1: give runs of one hopper fill, or --r1 "
            "with the runs of that r1"
        )
    r1 = sum(r1s) / len(runs) if r1_given is None else r1_given
    points, left_out = [], []
    for d, run in runs:
        if abs(run.r1_hat - r1) > R1_MATCH * r1:
            left_out.append(
                f"DEM {d} not drawn: its r1/r0 = {run.r1_hat:.3g}, not the curves' {r1:g}"
            )
            continue
        p = run.inputs
        points.append((p.mu_wall, run.C_no_annulus, run.C_no_annulus * run.W_err / run.W))
    if not points:
        raise InputError(
            f"none of the DEM runs is at the curves' r1 = {r1:g} (theirs: "
            + ", ".join(f"{x:.3g}" for x in r1s)
            + f"; within {R1_MATCH:.0%}): give --r1 of the runs, or leave it out"
        )
    return points, r1, ratio, left_out


#: A DEM run is drawn on model curves within this relative distance of its own r1/r0.
R1_MATCH = 0.05


class _Form:
    """One Beverloo form for the whole chart: the factor from the k = 0 form, the axis
    label, the measured C in this form (or None) and the caption's words."""

    def __init__(self, scale, ylabel, measured, measured_label, caption):
        self.scale, self.ylabel, self.measured = scale, ylabel, measured
        self.measured_label, self.caption = measured_label, caption


def _form(args, geo, ratio) -> _Form:
    k = 0.0 if args.beverloo_k is None else float(args.beverloo_k)
    if not (math.isfinite(k) and 0 <= k < 5):
        raise InputError(f"--beverloo-k must lie in [0, 5); got {k:g}")
    if args.outlet_grains is not None:
        if not (math.isfinite(args.outlet_grains) and args.outlet_grains > 5):
            raise InputError(f"--outlet-grains must be above 5; got {args.outlet_grains:g}")
        if ratio is not None and abs(ratio - args.outlet_grains) > 1e-9 * ratio:
            raise InputError(f"--outlet-grains {args.outlet_grains:g}: the DEM runs have {ratio:g}")
        ratio = args.outlet_grains
    e = 1.5 if geo.per_length else 2.5
    size = r"L B^{3/2}" if geo.per_length else r"D_o^{5/2}"
    if k > 0:
        if ratio is None:
            raise InputError(
                f"--beverloo-k {k:g} needs the outlet in particle diameters: give --dem runs "
                "of one outlet size or --outlet-grains"
            )
        scale = (ratio / (ratio - k)) ** e
        size = r"L (B - k d)^{3/2}" if geo.per_length else r"(D_o - k d)^{5/2}"
    else:
        scale = 1.0
    ylabel = rf"$C = W/(\rho_b\sqrt{{g}}\,{size})$, $k = {k:g}$ (every C) [-]"
    measured, label, note = geo.measured_beverloo_C, None, ""
    if measured is not None:  # Beverloo's 0.58 is a k = 1.5 number
        if ratio is not None:
            measured = measured * ((ratio - 1.5) / (ratio - k)) ** e
            label = (rf"Beverloo $C = {geo.measured_beverloo_C:g}$ ($k = 1.5$) in this form "
                     rf"at $D_o = {ratio:g}\,d$")  # fmt: skip
        elif k == 1.5:
            label = rf"Beverloo $C \approx {measured:g}$ ($k = 1.5$)"
        else:
            measured = None
            note = "; Beverloo's C = 0.58 (a k = 1.5 number) not drawn: no D_o/d to convert it"
    return _Form(scale, ylabel, measured, label, f"Beverloo form k = {k:g}" + note)
