"""``hopperflow fit``: the mu (or r1) that a measured C or W needs."""

from __future__ import annotations

from dataclasses import asdict

from ..errors import InputError
from ._common import (
    add_geometry_option,
    add_hgt_options,
    add_model_option,
    geometry_of,
    model_options,
    number,
    print_json,
)

HELP = "the mu (or r1) that a measured Beverloo C or flow rate W needs"


def add_parser(sub) -> None:
    p = sub.add_parser("fit", help=HELP, description=HELP + ".")
    m = p.add_mutually_exclusive_group(required=True)
    m.add_argument("--C", type=number, default=None, dest="C", help="measured Beverloo C")
    m.add_argument("--W", type=number, default=None, dest="W", help="measured W [kg/s]")
    p.add_argument(
        "--for", dest="unknown", default="mu", metavar="{mu,r1}", help="what to fit (default mu)"
    )
    p.add_argument(
        "--form",
        default=None,
        metavar="{small-angle,exact}",
        help="form the measured C was reduced with (default small-angle)",
    )
    add_model_option(p, default="nsd", allow_all=False)
    add_geometry_option(p)
    add_hgt_options(p)
    p.add_argument("--mu", type=number, default=None, help="friction when fitting r1 (default 0.3)")
    p.add_argument("--r1", type=number, default=None, help="top radius when fitting mu (10)")
    p.add_argument("--alpha", type=number, default=30.0, help="half-angle [deg] (default 30)")
    p.add_argument("--outlet-diameter", type=number, default=None, help="cone, with --W [m]")
    p.add_argument("--outlet-width", type=number, default=None, help="wedge, with --W [m]")
    p.add_argument("--length", type=number, default=None, help="wedge slot length, with --W [m]")
    p.add_argument("--density", type=number, default=None, help="[kg/m^3], with --W")
    p.add_argument("--phi", type=number, default=None, help="volume fraction (phi_c(mu))")
    p.add_argument("--g", type=number, default=None, help="gravity [m/s^2] (9.80665)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run, references=references)


def references(args) -> list[str]:
    from .solve import references as solve_references

    return [*solve_references(args), "beverloo_1961"]


def run(args) -> int:
    from .. import fit
    from ..radial import R1_DEFAULT

    if args.unknown not in ("mu", "r1"):
        raise InputError(f"--for must be mu or r1; got {args.unknown!r}")
    if args.W is not None and args.form is not None:
        raise InputError("--form applies to a measured --C, not to --W; leave it out")
    if args.unknown == "mu" and args.mu is not None:
        raise InputError("--mu is what --for mu fits; leave it out (or use --for r1)")
    if args.C is not None:
        for flag, value in (
            ("--density", args.density),
            ("--outlet-diameter", args.outlet_diameter),
            ("--outlet-width", args.outlet_width),
            ("--length", args.length),
            ("--phi", args.phi),
            ("--g", args.g),
        ):
            if value is not None:
                raise InputError(f"{flag} applies to a measured --W, not to --C; leave it out")
    geometry = geometry_of(args, alpha=args.alpha, length=args.length)
    if args.W is not None and geometry.per_length and args.length is None:
        raise InputError("a measured --W of a wedge needs --length (the slot length [m])")
    common = {
        "model": args.model,
        "geometry": geometry,
        "form": args.form or "small-angle",
        "density": args.density,
        "outlet_diameter": args.outlet_diameter,
        "outlet_width": args.outlet_width,
        "phi": args.phi,
        "g": args.g,
        **model_options(args, [args.model]),
    }
    if args.unknown == "mu":
        res = fit.fit_mu(args.C, args.W, r1=R1_DEFAULT if args.r1 is None else args.r1, **common)
    else:
        if args.r1 is not None:
            raise InputError("--r1 is what --for r1 fits; leave it out")
        res = fit.fit_r1(args.C, args.W, mu=0.3 if args.mu is None else args.mu, **common)
    if args.json:
        print_json(asdict(res))
    else:
        other = f"r1 = {res.r1:g}" if res.parameter == "mu" else f"mu = {res.mu:g}"
        print(
            f"{res.parameter} = {res.value:.6g}  (model {res.model}, {other}, "
            f"{geometry.describe()})"
        )
        print(
            f"{res.target}: measured {res.measured:.6g}, model {res.predicted:.6g}; "
            f"V_hat = {res.V_hat:.6g}"
        )
    return 0
