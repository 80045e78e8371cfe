"""``hopperflow rough``: wall friction in the microstructural model's hopper analysis."""

from __future__ import annotations

from ..errors import InputError
from . import _options
from ._common import print_json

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

    from .._io import check_writable, write_text_atomic
    from ..stress_field import rough_wall as R

    if args.json:
        raise InputError("--json is for one case; a sweep writes CSV (stdout) or --out FILE.json")
    if args.out is not None:
        if not args.out.endswith((".csv", ".json")):
            raise InputError(f"--out must end in .csv or .json; got {args.out!r}")
        check_writable(args.out)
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
        write_text_atomic(args.out, text)
    return 0


CHART_HELP = "rough-wall figures: C against the wall friction, velocity and stress across"


def add_chart_parser(sub) -> None:
    p = sub.add_parser("rough-chart", help=CHART_HELP, description=CHART_HELP + ".")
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
    p.add_argument(
        "--dem",
        metavar="DIR",
        nargs="+",
        default=None,
        help="DEM run directories (dem run) of this mu, angle and geometry: their C is drawn",
    )
    p.set_defaults(run=run_chart, references=references)


def run_chart(args) -> int:
    import numpy as np

    from .._io import output_dir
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
    dem_points, r1 = _dem_points(args, geo, mu, hopper.r1)
    out = output_dir(args.out)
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
    title = f"models at r1/r0 = {r1:.3g}, the DEM runs' free surface" if dem_points else None
    fig = rough_wall_figure(tw, curves, smooth, geo.measured_beverloo_C, dem_points, title)
    paths = save_figure(fig, out / "rough_C", fmts)
    fields = [R.field(mu, a, 0.5 * cap, "nsd", geo.name) for a in (15.0, 30.0, 45.0)]
    paths += save_figure(rough_field_figure(fields), out / "rough_field", fmts)
    for p in paths:
        print(p)
    return 0


def _dem_points(args, geo, mu, r1_given):
    """``[(tan_phi_w, C, C_err)]`` of the DEM runs (C without the empty annulus, the
    models' form) and the r1 to draw the models at."""
    from ..radial import R1_DEFAULT

    if not args.dem:
        return None, R1_DEFAULT if r1_given is None else r1_given
    from ..dem import load

    points, r1s = [], []
    for d in args.dem:
        run = load(d)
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
        if run.C_no_annulus is None:
            raise InputError(f"--dem {d!r} has no measured rate ({run.status})")
        points.append((p.mu_wall, run.C_no_annulus, run.C_no_annulus * run.W_err / run.W))
        r1s.append(run.r1_hat)
    r1 = sum(r1s) / len(r1s) if r1_given is None else r1_given
    return points, r1
