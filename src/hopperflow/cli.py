"""Command line: ``hopperflow solve | discharge | reproduce | figures | sweep | fit | point``.

A thin layer over the library. Bad input prints one line on stderr and exits
with status 2; a reproduction that misses a published number exits with 1.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from .errors import InputError, SolverError

MODEL_CHOICES = ("all", "nsd", "no-nsd", "hgt")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit code 2."""

    def error(self, message):
        raise InputError(f"{self.prog}: error: {message}")


def _models(arg: str) -> list[str]:
    return ["nsd", "no-nsd", "hgt"] if arg == "all" else [arg]


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _add_case_options(p: argparse.ArgumentParser) -> None:
    from .radial import R1_DEFAULT

    p.add_argument(
        "--mu",
        type=_float,
        required=True,
        help="particle friction coefficient (fits valid on 0..1)",
    )
    p.add_argument(
        "--model",
        default="all",
        metavar="{all,nsd,no-nsd,hgt}",
        help="model(s) to solve (default: all)",
    )
    p.add_argument(
        "--r1",
        type=_float,
        default=R1_DEFAULT,
        help=f"top radius / arch radius (default {R1_DEFAULT:g}, inferred from the paper)",
    )
    p.add_argument(
        "--phi", type=_float, default=None, help="solids volume fraction (default phi_c(mu))"
    )
    _add_params_and_hgt(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _add_params_and_hgt(p: argparse.ArgumentParser) -> None:
    """``--params FILE`` and the mutually exclusive HGT options, shared by several commands."""
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="TOML file of material-constant overrides (name = value)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--hgt-k",
        type=_float,
        default=None,
        dest="hgt_K",
        help="HGT constant K (default: mean of the NSD K profile)",
    )
    g.add_argument(
        "--hgt-delta",
        type=_float,
        default=None,
        dest="hgt_delta",
        help="HGT internal friction angle [deg], K = (1+sin d)/(1-sin d)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="hopperflow",
        description="Radial hopper flow with the Sun & Sundaresan microstructural "
        "model, the hour-glass theory and Beverloo.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"hopperflow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("solve", help="radial solution: V_hat, K, f, A_rr, sigma_rr")
    _add_case_options(p)

    p = sub.add_parser("discharge", help="mass discharge rate and Beverloo coefficient")
    _add_case_options(p)
    p.add_argument("--alpha", type=_float, required=True, help="hopper half-angle [deg]")
    p.add_argument("--outlet-diameter", type=_float, required=True, help="outlet diameter [m]")
    p.add_argument("--density", type=_float, required=True, help="particle density [kg/m^3]")
    p.add_argument("--g", type=_float, default=None, help="gravity [m/s^2] (default 9.80665)")
    p.add_argument(
        "--particle-diameter",
        type=_float,
        default=0.0,
        help="particle diameter [m] for Beverloo's empty annulus (default 0)",
    )
    p.add_argument("--beverloo-k", type=_float, default=None, help="Beverloo k (default 1.5)")
    p.add_argument("--beverloo-c", type=_float, default=None, help="Beverloo C (default 0.58)")

    p = sub.add_parser("reproduce", help="the paper's mu = 0.3 results beside the published ones")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="also write the figures, report.md and a self-contained report.html",
    )

    p = sub.add_parser("sweep", help="V_hat, K, f and C over ranges of mu and r1")
    p.add_argument("--mu", required=True, help="start:stop:count or a comma list")
    p.add_argument("--r1", default=None, help="start:stop:count or a comma list (default 10)")
    p.add_argument("--model", default="all", metavar="{all,nsd,no-nsd,hgt}")
    p.add_argument(
        "--alpha",
        type=_float,
        default=30.0,
        help="half-angle [deg] for the Beverloo coefficients (default 30)",
    )
    _add_params_and_hgt(p)
    p.add_argument(
        "--out", metavar="FILE", default=None, help="FILE.csv or FILE.json (default: CSV on stdout)"
    )

    p = sub.add_parser("fit", help="the mu (or r1) that a measured C or W needs")
    m = p.add_mutually_exclusive_group(required=True)
    m.add_argument("--C", type=_float, default=None, dest="C", help="measured Beverloo C")
    m.add_argument("--W", type=_float, default=None, dest="W", help="measured W [kg/s]")
    p.add_argument(
        "--for", dest="unknown", default="mu", metavar="{mu,r1}", help="what to fit (default mu)"
    )
    p.add_argument(
        "--form",
        default="small-angle",
        metavar="{small-angle,exact}",
        help="form the measured C was reduced with (default small-angle)",
    )
    p.add_argument("--model", default="nsd", metavar="{nsd,no-nsd,hgt}")
    p.add_argument("--mu", type=_float, default=0.3, help="friction when fitting r1 (0.3)")
    p.add_argument("--r1", type=_float, default=None, help="top radius when fitting mu (10)")
    p.add_argument("--alpha", type=_float, default=30.0, help="half-angle [deg] (default 30)")
    p.add_argument("--outlet-diameter", type=_float, default=None, help="[m], with --W")
    p.add_argument("--density", type=_float, default=None, help="[kg/m^3], with --W")
    p.add_argument("--phi", type=_float, default=None, help="volume fraction (phi_c(mu))")
    p.add_argument("--g", type=_float, default=None, help="gravity [m/s^2]")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("point", help="material-point run of the 3-D model under a preset flow")
    p.add_argument(
        "--flow", required=True, metavar="{simple-shear,conical-radial,plane-radial,compression}"
    )
    p.add_argument("--mu", type=_float, required=True, help="particle friction coefficient")
    p.add_argument("--strain", type=_float, default=20.0, help="total strain (default 20)")
    p.add_argument("--phi", type=_float, default=None, help="volume fraction (phi_c + 0.005)")
    p.add_argument("--Z0", type=_float, default=None, help="initial Z (default f(phi))")
    p.add_argument("--no-nsd", action="store_true", help="drop the normal-stress terms")
    p.add_argument("--norm", default="half", metavar="{half,full}", help="norm of |A|, |S|")
    p.add_argument("--stiffness", type=_float, default=1.0, help="particle k [N/m] (1)")
    p.add_argument("--diameter", type=_float, default=1.0, help="particle d [m] (1)")
    p.add_argument("--params", metavar="FILE", default=None)
    p.add_argument("--points", type=int, default=201, help="output points (201)")
    p.add_argument("--out", metavar="FILE.csv", default=None, help="time series as CSV")
    p.add_argument("--plot", metavar="FILE", default=None, help="figure (.png, .pdf, .svg)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("figures", help="the paper's Figures 2 and 3 and the flow-rate figure")
    p.add_argument("--out", metavar="DIR", default="figures", help="output directory")
    p.add_argument("--format", default="png,pdf", help="comma list of png, pdf, svg")
    return parser


def _params(args):
    if args.params is None:
        return None
    from .material import load_parameter_file

    return load_parameter_file(args.params)


def _solutions(args):
    from .radial import solve

    params = _params(args)
    if args.model not in MODEL_CHOICES:
        raise InputError(f"unknown model {args.model!r}; allowed: " + ", ".join(MODEL_CHOICES))
    if args.model in ("nsd", "no-nsd") and (args.hgt_K is not None or args.hgt_delta is not None):
        raise InputError(f"--hgt-k/--hgt-delta apply to model hgt, not {args.model!r}")
    out = {}
    for model in _models(args.model):
        extra = {"hgt_K": args.hgt_K, "hgt_delta": args.hgt_delta} if model == "hgt" else {}
        out[model] = solve(args.mu, model, r1=args.r1, phi=args.phi, params=params, **extra)
    return out, params


def _inputs(args, sols, params) -> dict:
    any_sol = next(iter(sols.values()))
    return {
        "mu": args.mu,
        "r1": any_sol.r1,
        "phi": any_sol.phi,
        "phi_source": "given" if args.phi is not None else "phi_c(mu)",
        "params_file": args.params,
        "overrides": params or {},
        "hgt_K": args.hgt_K,
        "hgt_delta": args.hgt_delta,
    }


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.4f}"


def cmd_solve(args) -> int:
    sols, params = _solutions(args)
    if args.json:
        _print_json(
            {
                "inputs": _inputs(args, sols, params),
                "models": {k: s.summary() for k, s in sols.items()},
            }
        )
        return 0
    inp = _inputs(args, sols, params)
    print(f"mu = {inp['mu']:g}, r1 = {inp['r1']:g}, phi = {inp['phi']:.4f} ({inp['phi_source']})")
    cols = (
        "V_hat",
        "K_top",
        "K_bottom",
        "f_top",
        "f_bottom",
        "A_rr_bottom",
        "sigma_max",
        "r_at_sigma_max",
    )
    widths = [max(len(c), 7) + 1 for c in cols]
    print(f"{'model':<8}" + "".join(f"{c:>{w}}" for c, w in zip(cols, widths, strict=True)))
    for name, s in sols.items():
        summ = s.summary()
        cells = (f"{_fmt(summ[c]):>{w}}" for c, w in zip(cols, widths, strict=True))
        print(f"{name:<8}" + "".join(cells))
    if "hgt" in sols:
        h = sols["hgt"]
        print(f"hgt: K = {h.hgt_K:.4f} ({h.hgt_K_source})")
    return 0


def cmd_discharge(args) -> int:
    from . import discharge as dis

    sols, params = _solutions(args)
    g = dis.G_STANDARD if args.g is None else args.g
    C_bev = dis.BEVERLOO_C if args.beverloo_c is None else args.beverloo_c
    k_bev = dis.BEVERLOO_K if args.beverloo_k is None else args.beverloo_k
    phi = next(iter(sols.values())).phi
    r0 = dis.arch_radius(args.outlet_diameter, args.alpha)
    models = {}
    for name, s in sols.items():
        models[name] = {
            "V_hat": s.V_hat,
            "W": dis.discharge_rate(
                s.V_hat, args.density, phi, args.outlet_diameter, args.alpha, g
            ),
            "C_small_angle": dis.beverloo_coefficient(s.V_hat, args.alpha, "small-angle"),
            "C_exact": dis.beverloo_coefficient(s.V_hat, args.alpha, "exact"),
        }
    bev = {
        "C": C_bev,
        "k": k_bev,
        "particle_diameter": args.particle_diameter,
        "W": dis.beverloo_rate(
            args.density, phi, args.outlet_diameter, C_bev, args.particle_diameter, k_bev, g
        ),
    }
    inputs = {
        **_inputs(args, sols, params),
        "alpha_deg": args.alpha,
        "outlet_diameter": args.outlet_diameter,
        "density": args.density,
        "g": g,
        "r0": r0,
    }
    if args.json:
        _print_json({"inputs": inputs, "models": models, "beverloo": bev})
        return 0
    print(
        f"mu = {args.mu:g}, alpha = {args.alpha:g} deg, D_o = {args.outlet_diameter:g} m, "
        f"rho = {args.density:g} kg/m^3, phi = {phi:.4f}, r0 = {r0:.4g} m, r1 = {inputs['r1']:g}"
    )
    print(f"{'model':<10}{'V_hat':>10}{'W [kg/s]':>14}{'C_small_angle':>15}{'C_exact':>10}")
    for name, m in models.items():
        print(
            f"{name:<10}{m['V_hat']:>10.4f}{m['W']:>14.5g}{m['C_small_angle']:>15.4f}"
            f"{m['C_exact']:>10.4f}"
        )
    print(
        f"{'Beverloo':<10}{'':>10}{bev['W']:>14.5g}{C_bev:>15.4f}{'':>10}"
        f"   (C = {C_bev:g}, k = {k_bev:g}, d = {args.particle_diameter:g} m)"
    )
    return 0


def cmd_reproduce(args) -> int:
    from . import reproduce

    rep = reproduce.run()
    written = []
    if args.out is not None:
        from .report import write_report

        written = write_report(rep, args.out)
    if args.json:
        _print_json({**reproduce.to_dict(rep), "written": [str(p) for p in written]})
    else:
        print(reproduce.format_text(rep))
        if written:
            print(
                f"\nwrote {len(written)} files to {args.out}: " + ", ".join(p.name for p in written)
            )
    return 0 if rep.ok else 1


def _formats(text: str) -> tuple[str, ...]:
    from .plotting import FORMATS

    fmts = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in FORMATS]
    if not fmts or bad:
        raise InputError(f"--format must be a comma list of {', '.join(FORMATS)}; got {text!r}")
    return fmts


def cmd_sweep(args) -> int:
    from . import sweep as sw
    from .radial import R1_DEFAULT

    if args.model not in MODEL_CHOICES:
        raise InputError(f"unknown model {args.model!r}; allowed: " + ", ".join(MODEL_CHOICES))
    if args.out is not None and not args.out.endswith((".csv", ".json")):
        raise InputError(f"--out must end in .csv or .json; got {args.out!r}")
    mu = sw.parse_values("mu", args.mu)
    r1 = sw.parse_values("r1", args.r1) if args.r1 is not None else [R1_DEFAULT]
    models = _models(args.model)
    params = _params(args)
    n_rows = len(mu) * len(r1) * len(models)
    start = time.monotonic()
    update, close = sw.progress_bar(n_rows, desc="solving")
    try:
        cols = sw.sweep(
            mu, r1, models, args.alpha, params, args.hgt_K, args.hgt_delta, progress=update
        )
    finally:
        close()
    inputs = {
        "mu": args.mu,
        "r1": args.r1 or str(R1_DEFAULT),
        "models": models,
        "alpha_deg": args.alpha,
        "overrides": params or {},
    }
    # writing the rows takes longer than solving them: a bar of its own, shown once the
    # whole sweep has taken more than a second
    delay = max(0.0, 1.0 - (time.monotonic() - start))
    update, close = sw.progress_bar(n_rows, delay=delay, unit="row", desc="writing")
    try:
        if args.out is None:
            sw.stream(sw.csv_chunks(cols), sys.stdout, update)
        else:
            sw.write(cols, args.out, inputs, progress=update)
    finally:
        close()
    if args.out is not None:
        print(f"wrote {n_rows} rows to {args.out}", file=sys.stderr)
    return 0


def cmd_fit(args) -> int:
    from dataclasses import asdict

    from . import fit
    from .radial import R1_DEFAULT

    if args.unknown not in ("mu", "r1"):
        raise InputError(f"--for must be mu or r1; got {args.unknown!r}")
    common = {
        "model": args.model,
        "alpha_deg": args.alpha,
        "form": args.form,
        "density": args.density,
        "outlet_diameter": args.outlet_diameter,
        "phi": args.phi,
        "g": args.g,
    }
    if args.unknown == "mu":
        res = fit.fit_mu(args.C, args.W, r1=R1_DEFAULT if args.r1 is None else args.r1, **common)
    else:
        if args.r1 is not None:
            raise InputError("--r1 is what --for r1 fits; leave it out")
        res = fit.fit_r1(args.C, args.W, mu=args.mu, **common)
    if args.json:
        _print_json(asdict(res))
    else:
        other = f"r1 = {res.r1:g}" if res.parameter == "mu" else f"mu = {res.mu:g}"
        print(
            f"{res.parameter} = {res.value:.6g}  (model {res.model}, {other}, "
            f"alpha = {args.alpha:g} deg)"
        )
        print(
            f"{res.target}: measured {res.measured:.6g}, model {res.predicted:.6g}; "
            f"V_hat = {res.V_hat:.6g}"
        )
    return 0


def cmd_point(args) -> int:
    from pathlib import Path

    from . import point

    if args.out is not None and not args.out.endswith(".csv"):
        raise InputError(f"--out must end in .csv; got {args.out!r}")
    if args.plot is not None and Path(args.plot).suffix.lstrip(".") not in ("png", "pdf", "svg"):
        raise InputError(f"--plot must end in .png, .pdf or .svg; got {args.plot!r}")
    for target in (args.out, args.plot):
        if target is not None and not Path(target).resolve().parent.is_dir():
            raise InputError(f"output directory of {target!r} does not exist")
    res = point.simulate(
        args.flow,
        args.strain,
        args.mu,
        _params(args),
        nsd=not args.no_nsd,
        Z0=args.Z0,
        phi0=args.phi,
        stiffness=args.stiffness,
        diameter=args.diameter,
        norm=args.norm,
        n_out=args.points,
    )
    if args.out is not None:
        from ._io import write_text_atomic

        cols = res.columns()
        lines = [",".join(cols)]
        lines += [
            ",".join(map(repr, row))
            for row in zip(*(c.tolist() for c in cols.values()), strict=True)
        ]
        write_text_atomic(args.out, "\n".join(lines) + "\n")
    if args.plot is not None:
        from .plotting import plot_point, save_figure

        path = Path(args.plot)
        save_figure(plot_point(res), path.with_suffix(""), (path.suffix.lstrip("."),))
    inputs = {
        "flow": args.flow,
        "mu": args.mu,
        "strain": args.strain,
        "nsd": not args.no_nsd,
        "norm": args.norm,
        "phi0": float(res.phi[0]),
        "Z0": float(res.Z[0]),
        "stiffness": args.stiffness,
        "diameter": args.diameter,
    }
    final = res.final()
    if args.json:
        _print_json({"inputs": inputs, "final": final})
        return 0
    print(
        f"{args.flow}, mu = {args.mu:g}, strain = {args.strain:g}, "
        f"{'with' if not args.no_nsd else 'without'} NSD, norm {args.norm}"
    )
    for key in (
        "A_Shat",
        "Z",
        "phi",
        "eta",
        "mu_b",
        "p",
        "N1",
        "N2",
        "N1_over_p",
        "N2_over_p",
        "stress_ratio",
    ):
        print(f"  {key:<13}{final[key]: .6g}")
    print(
        "  A            "
        + np.array2string(np.array(final["A"]), precision=5, suppress_small=True).replace(
            "\n", "\n" + " " * 15
        )
    )
    return 0


def cmd_figures(args) -> int:
    from . import reproduce
    from .report import build_figures, write_figures

    fmts = _formats(args.format)
    from ._io import output_dir

    output_dir(args.out)  # refuse a bad path before the work
    paths = write_figures(build_figures(reproduce.run()), args.out, fmts)
    for p in paths:
        print(p)
    return 0


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False))


COMMANDS = {
    "solve": cmd_solve,
    "discharge": cmd_discharge,
    "reproduce": cmd_reproduce,
    "figures": cmd_figures,
    "sweep": cmd_sweep,
    "fit": cmd_fit,
    "point": cmd_point,
}


def main(argv=None) -> int:
    """Entry point of the ``hopperflow`` command; returns the exit status."""

    def one_line_warning(message, category, filename, lineno, file=None, line=None):
        print(f"hopperflow: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = one_line_warning
        # numpy's floating-point RuntimeWarnings are not for the user: every result is
        # checked for finiteness, and a non-finite one ends in the one-line error below
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            args = build_parser().parse_args(argv)
            return COMMANDS[args.command](args)
        except InputError as exc:
            msg = str(exc)
            print(
                msg if msg.startswith("hopperflow") else f"hopperflow: error: {msg}",
                file=sys.stderr,
            )
            return 2
        except (SolverError, FloatingPointError, OverflowError) as exc:
            detail = (
                str(exc)
                if isinstance(exc, SolverError)
                else (
                    f"floating-point {exc.__class__.__name__}: the inputs lie outside the range "
                    "the solver handles"
                )
            )
            print(f"hopperflow: error: {detail}", file=sys.stderr)
            return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
