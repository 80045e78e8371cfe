"""``hopperflow fit``: the mu (or r1) that a measured C or W needs."""

from __future__ import annotations

from dataclasses import asdict

from ..errors import InputError
from . import _options
from ._common import add_hgt_options, add_model_option, model_options, number, print_json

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
    add_hgt_options(p)
    _options.add_case(p)
    _options.add(
        p, *FLAGS,
        help={
            "--mu": "friction when fitting r1 (default 0.3)",
            "--r1": "top radius when fitting mu (10)",
            "--alpha": "half-angle [deg] (default 30)",
            "--outlet-diameter": "cone, with --W [m]",
            "--outlet-width": "wedge, with --W [m]",
            "--slot-length": "wedge slot length, with --W [m]",
            "--particle-density": "[kg/m^3], with --W",
            "--solids-fraction": "volume fraction (phi_c(mu))",
        },
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run, references=references, spellings={"measured_C": "--C"})


FLAGS = ("--mu", "--r1", "--geometry", "--alpha", "--outlet-diameter", "--outlet-width",
         "--slot-length", "--particle-density", "--solids-fraction", "--g")  # fmt: skip
#: Options that only a measured W uses.
W_ONLY = ("--particle-density", "--outlet-diameter", "--outlet-width", "--slot-length",
          "--solids-fraction", "--g")  # fmt: skip


def references(args) -> list[str]:
    from .solve import references as solve_references

    return [*solve_references(args), "beverloo_1961"]


def _refuse_unused(args) -> None:
    if args.unknown not in ("mu", "r1"):
        raise InputError(f"--for must be mu or r1; got {args.unknown!r}")
    if args.W is not None and args.form is not None:
        raise InputError("--form applies to a measured --C, not to --W; leave it out")
    if args.unknown == "mu" and args.mu is not None:
        raise InputError("--mu is what --for mu fits; leave it out (or use --for r1)")
    if args.unknown == "r1" and args.r1 is not None:
        raise InputError("--r1 is what --for r1 fits; leave it out")
    if args.C is not None:
        for flag in W_ONLY:
            if getattr(args, _options.OPTIONS[flag].dest) is not None:
                raise InputError(f"{flag} applies to a measured --W, not to --C; leave it out")


def run(args) -> int:
    from .. import fit
    from .._names import source
    from ..radial import R1_DEFAULT

    _refuse_unused(args)
    hopper, material, _ = _options.domain_of(args, defaults={"half_angle_deg": 30.0})
    geometry = hopper.geometry
    if args.W is not None and geometry.per_length and hopper.slot_length is None:
        raise InputError(
            f"a measured --W of a wedge needs {source('slot_length')} (the slot length [m])"
        )
    W = args.W is not None
    common = {
        "model": args.model,
        "geometry": geometry,
        "form": args.form or "small-angle",
        "density": material.particle_density if W else None,
        "outlet_diameter": hopper.outlet_diameter if W else None,
        "outlet_width": hopper.outlet_width if W else None,
        "phi": material.solids_fraction if W else None,
        "g": hopper.g if W else None,
        **model_options(args, [args.model]),
    }
    if args.unknown == "mu":
        r1 = R1_DEFAULT if hopper.r1 is None else hopper.r1
        res = fit.fit_mu(args.C, args.W, r1=r1, **common)
    else:
        mu = 0.3 if material.mu is None else material.mu
        res = fit.fit_r1(args.C, args.W, mu=mu, **common)
    if args.json:
        from ..case import to_case

        print_json({**asdict(res), "inputs": {"case": to_case(hopper, material)}})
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
