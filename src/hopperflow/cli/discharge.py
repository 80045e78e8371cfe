"""``hopperflow discharge``: mass flow rate and Beverloo coefficient of each model."""

from __future__ import annotations

from .._text import column
from . import _options
from ._common import print_json
from .solve import add_case_options, domain, inputs, solutions
from .solve import references as solve_references

HELP = "mass discharge rate W and Beverloo coefficient C of each model"


def add_parser(sub) -> None:
    p = sub.add_parser("discharge", help=HELP, description=HELP + ".")
    add_case_options(p, hopper=_options.RATE_HOPPER)
    _options.add(
        p,
        "--particle-density",
        "--bulk-density",
        "--particle-diameter",
        "--beverloo-k",
        "--beverloo-c",
        help={"--particle-diameter": "particle diameter [m] for Beverloo's empty annulus "
              "(default: none, no annulus)"},
    )  # fmt: skip
    p.set_defaults(run=run, references=references)


def references(args) -> list[str]:
    from ..plausibility import references as clogging

    geometry = getattr(args, "geometry", None)
    wedge = geometry == "wedge" or getattr(args, "outlet_width", None) is not None
    return [*solve_references(args), "beverloo_1961", *clogging(slot=wedge)]


def _cautions(hopper, d, fitted=None) -> list[str]:
    """The notes of a rate row: clogging below about 5 particle diameters, and Beverloo's
    fitted range (``fitted``); none without a particle diameter."""
    from ..correlations import fitted_range_note
    from ..plausibility import clogging_note

    if not d:
        return []
    notes = [clogging_note(hopper.outlet, d, hopper.geometry)]
    if fitted:
        notes.append(fitted_range_note(fitted, hopper.outlet, d, hopper.geometry))
    return [n for n in notes if n]


REQUIRED = ("half_angle_deg", "outlet", ("particle_density", "bulk_density"))


def _models(sols, rho_p, phi, hopper, d=None) -> dict:
    from .. import discharge as dis
    from ..silo import fill_in_bin_note

    geometry, outlet = hopper.geometry, {hopper.geometry.outlet_option: hopper.outlet}
    in_bin = [n for n in [fill_in_bin_note(hopper)] if n]  # a radial rate's caution
    models = {}
    for name, s in sols.items():
        W = dis.discharge_rate(s.V_hat, rho_p, phi, g=hopper.g, geometry=geometry, **outlet)
        models[name] = {"V_hat": s.V_hat, "W": W, "notes": [*_cautions(hopper, d), *in_bin]}
        if geometry.per_length:
            models[name]["W_per_length"] = dis.discharge_rate(
                s.V_hat, rho_p, phi, g=hopper.g, geometry=geometry, per_length=True, **outlet
            )
        models[name]["C_small_angle"] = geometry.beverloo_coefficient(s.V_hat, "small-angle")
        models[name]["C_exact"] = geometry.beverloo_coefficient(s.V_hat, "exact")
    return models


def run(args) -> int:
    from .. import discharge as dis
    from .._names import source
    from ..errors import InputError

    hopper, material = domain(args, REQUIRED)
    geometry = hopper.geometry
    if geometry.per_length and hopper.slot_length is None:
        raise InputError(
            f"a wedge needs {source('slot_length')} (the slot length [m]) for W in kg/s"
        )
    sols, params = solutions(args, hopper, material)
    phi = next(iter(sols.values())).phi
    rho_p = material.particle_density
    rho_p = material.bulk_density / phi if rho_p is None else rho_p
    d = material.particle_diameter or 0.0
    models = _models(sols, rho_p, phi, hopper, d)
    bev = {
        "notes": _cautions(hopper, d, "beverloo"),
        "C": material.beverloo_c,
        "k": material.beverloo_k,
        "particle_diameter": d,
        "W": dis.beverloo_rate(
            rho_p, phi, C=material.beverloo_c, particle_diameter=d, k=material.beverloo_k,
            g=hopper.g, geometry=geometry, **{geometry.outlet_option: hopper.outlet},
        ),
    }  # fmt: skip
    inp = {
        **inputs(args, sols, params, hopper, material),
        "alpha_deg": hopper.half_angle_deg,
        geometry.outlet_option: hopper.outlet,
        "density": rho_p,
        "g": hopper.g,
        "r0": hopper.r0,
    }
    if geometry.per_length:
        inp["length"] = hopper.slot_length
    if args.json:
        print_json({"inputs": inp, "models": models, "beverloo": bev})
        return 0
    _print(hopper, inp, models, bev, phi)
    return 0


def _print(hopper, inp, models, bev, phi) -> None:
    print(
        f"mu = {inp['mu']:g}, {hopper.describe()}, rho_p = {inp['density']:g} kg/m^3, "
        f"phi = {phi:.4f}, r0 = {inp['r0']:.4g} m, r1 = {inp['r1']:g}"
    )
    print(f"{'model':<10}{'V_hat':>10}{'W [kg/s]':>14}{'C_small_angle':>15}{'C_exact':>10}")
    for name, m in models.items():
        cells = (
            column(format(m[key], f), w)
            for key, f, w in (("V_hat", ".4f", 10), ("W", ".5g", 14),
                              ("C_small_angle", ".4f", 15), ("C_exact", ".4f", 10))
        )  # fmt: skip
        print(f"{name:<10}" + "".join(cells) + "".join(f"   {n}" for n in m["notes"]))
    d = bev["particle_diameter"]
    annulus = f"k = {bev['k']:g}, d = {d:g} m" if d else "no particle diameter: no empty annulus"
    print(
        f"{'Beverloo':<10}{'':>10}{column(format(bev['W'], '.5g'), 14)}"
        f"{column(format(bev['C'], '.4f'), 15)}{'':>10}"
        f"   (C = {bev['C']:g}, {annulus})" + "".join(f"; {n}" for n in bev["notes"])
    )
