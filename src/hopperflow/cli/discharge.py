"""``hopperflow discharge``: mass flow rate and Beverloo coefficient of each model."""

from __future__ import annotations

from ..errors import InputError
from ._common import geometry_of, number, print_json
from .solve import add_case_options, inputs, solutions
from .solve import references as solve_references

HELP = "mass discharge rate W and Beverloo coefficient C of each model"


def add_parser(sub) -> None:
    p = sub.add_parser("discharge", help=HELP, description=HELP + ".")
    add_case_options(p)
    p.add_argument("--alpha", type=number, required=True, help="hopper half-angle [deg]")
    p.add_argument(
        "--outlet-diameter", type=number, default=None, help="outlet diameter of a cone [m]"
    )
    p.add_argument("--outlet-width", type=number, default=None, help="slot width of a wedge [m]")
    p.add_argument(
        "--length", type=number, default=None, help="slot length of a wedge [m] (W is for it)"
    )
    p.add_argument("--density", type=number, required=True, help="particle density [kg/m^3]")
    p.add_argument("--g", type=number, default=None, help="gravity [m/s^2] (default 9.80665)")
    p.add_argument(
        "--particle-diameter",
        type=number,
        default=0.0,
        help="particle diameter [m] for Beverloo's empty annulus (default 0)",
    )
    p.add_argument("--beverloo-k", type=number, default=None, help="Beverloo k (default 1.5)")
    p.add_argument("--beverloo-c", type=number, default=None, help="Beverloo C (default 0.58)")
    p.set_defaults(run=run, references=references)


def references(args) -> list[str]:
    return [*solve_references(args), "beverloo_1961"]


def run(args) -> int:
    from .. import discharge as dis

    geometry = geometry_of(args, alpha=args.alpha, length=args.length)
    outlet = {"outlet_diameter": args.outlet_diameter, "outlet_width": args.outlet_width}
    size = dis.outlet_size(geometry, **outlet)  # refuse a wrong or missing outlet first
    if geometry.per_length and args.length is None:
        raise InputError("a wedge needs --length (the slot length [m]) for W in kg/s")
    sols, params = solutions(args, geometry)
    g = dis.G_STANDARD if args.g is None else args.g
    C_bev = dis.BEVERLOO_C if args.beverloo_c is None else args.beverloo_c
    k_bev = dis.BEVERLOO_K if args.beverloo_k is None else args.beverloo_k
    phi = next(iter(sols.values())).phi
    r0 = geometry.arch_radius(size)
    per_length = geometry.per_length
    models = {}
    for name, s in sols.items():
        W = dis.discharge_rate(s.V_hat, args.density, phi, g=g, geometry=geometry, **outlet)
        models[name] = {"V_hat": s.V_hat, "W": W}
        if per_length:
            models[name]["W_per_length"] = dis.discharge_rate(
                s.V_hat, args.density, phi, g=g, geometry=geometry, per_length=True, **outlet
            )
        models[name]["C_small_angle"] = geometry.beverloo_coefficient(s.V_hat, "small-angle")
        models[name]["C_exact"] = geometry.beverloo_coefficient(s.V_hat, "exact")
    bev = {
        "C": C_bev,
        "k": k_bev,
        "particle_diameter": args.particle_diameter,
        "W": dis.beverloo_rate(
            args.density,
            phi,
            C=C_bev,
            particle_diameter=args.particle_diameter,
            k=k_bev,
            g=g,
            geometry=geometry,
            **outlet,
        ),
    }
    inp = {
        **inputs(args, sols, params),
        "alpha_deg": args.alpha,
        geometry.outlet_option: size.item(),
        "density": args.density,
        "g": g,
        "r0": r0,
    }
    if per_length:
        inp["length"] = args.length
    if args.json:
        print_json({"inputs": inp, "models": models, "beverloo": bev})
        return 0
    where = f"L = {args.length:g} m, " if per_length else ""
    print(
        f"mu = {args.mu:g}, {geometry.describe()}, {geometry.outlet_name} = {size.item():g} m, "
        f"{where}rho = {args.density:g} kg/m^3, phi = {phi:.4f}, r0 = {r0:.4g} m, "
        f"r1 = {inp['r1']:g}"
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
