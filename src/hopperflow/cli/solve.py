"""``hopperflow solve``: the radial solution of every model for one case."""

from __future__ import annotations

from .._text import column
from . import _options
from ._common import (
    add_hgt_options,
    add_model_option,
    add_params_option,
    fmt,
    model_options,
    models_of,
    params_of,
    print_json,
)

HELP = "radial solution: V_hat, K, Kz, f, A_rr and sigma_rr of each model"

COLUMNS = (
    "V_hat",
    "K_top",
    "K_bottom",
    "f_top",
    "f_bottom",
    "A_rr_bottom",
    "sigma_max",
    "r_at_sigma_max",
)


def add_case_options(p, hopper=("--geometry", "--r1")) -> None:
    """Options that fix one radial case: shared by ``solve`` and ``discharge`` (which
    gives the whole hopper of a rate, ``hopper=_options.RATE_HOPPER``)."""
    from ..radial import R1_DEFAULT

    _options.add_case(p)
    _options.add(
        p,
        "--mu",
        *hopper,
        "--solids-fraction",
        help={
            "--mu": "particle friction coefficient (fits: 0..1)",
            "--r1": f"top radius / arch radius (default {R1_DEFAULT:g}, inferred from the paper)",
            "--solids-fraction": "solids volume fraction (default phi_c(mu))",
        },
    )
    add_model_option(p)
    add_params_option(p)
    add_hgt_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_parser(sub) -> None:
    p = sub.add_parser("solve", help=HELP, description=HELP + ".")
    add_case_options(p)
    p.set_defaults(run=run, references=references)


def domain(args, required=()):
    """The hopper and material of a radial case (``mu`` required; ``r1`` 10 by default)."""
    from ..radial import R1_DEFAULT

    hopper, material, _ = _options.domain_of(args, required=("particle_friction", *required))
    if hopper.r1 is None:
        hopper = hopper.replace(r1=R1_DEFAULT)
    return hopper, material


def solutions(args, hopper, material):
    """``{model: RadialSolution}`` and the overrides, for the case the options describe."""
    from ..radial import MODELS, solve

    models = models_of(args.model)
    params = params_of(args)
    options = model_options(args, models)
    out = {}
    for model in models:
        own = {k: v for k, v in options.items() if k in MODELS[model].options}
        out[model] = solve(
            material.mu, model, r1=hopper.r1, phi=material.solids_fraction, params=params,
            geometry=hopper.geometry, **own,
        )  # fmt: skip
    return out, params


def inputs(args, sols, params, hopper, material) -> dict:
    from ..case import to_case

    any_sol = next(iter(sols.values()))
    return {
        "mu": material.mu,
        "geometry": any_sol.geometry.name,
        "r1": any_sol.r1,
        "phi": any_sol.phi,
        "phi_source": "given" if material.solids_fraction is not None else "phi_c(mu)",
        "params_file": args.params,
        "overrides": params or {},
        "hgt_K": args.hgt_K,
        "hgt_delta": args.hgt_delta,
        "case": to_case(hopper, material),
    }


def references(args) -> list[str]:
    from ..geometry import GEOMETRIES
    from ..radial import MODELS

    keys = ["sun_sundaresan_2011"]
    for m in models_of(args.model):
        keys += MODELS[m].references
    geometry = args.geometry or ("wedge" if getattr(args, "outlet_width", None) else "cone")
    if geometry in GEOMETRIES:
        keys += GEOMETRIES[geometry].references
    return keys


def run(args) -> int:
    hopper, material = domain(args)
    sols, params = solutions(args, hopper, material)
    inp = inputs(args, sols, params, hopper, material)
    if args.json:
        print_json({"inputs": inp, "models": {k: s.summary() for k, s in sols.items()}})
        return 0
    print(
        f"mu = {inp['mu']:g}, r1 = {inp['r1']:g}, phi = {inp['phi']:.4f} "
        f"({inp['phi_source']}), {inp['geometry']}"
    )
    cols = (*COLUMNS, "Kz_top", "Kz_bottom")
    widths = [max(len(c), 7) + 1 for c in cols]
    print(f"{'model':<8}" + "".join(f"{c:>{w}}" for c, w in zip(cols, widths, strict=True)))
    for name, s in sols.items():
        summ = s.summary()
        cells = (column(fmt(summ[c]), w) for c, w in zip(cols, widths, strict=True))
        print(f"{name:<8}" + "".join(cells))
    if "hgt" in sols:
        h = sols["hgt"]
        print(f"hgt: K = {h.hgt_K:.4f} ({h.hgt_K_source})")
    return 0
