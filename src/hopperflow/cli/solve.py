"""``hopperflow solve``: the radial solution of every model for one case."""

from __future__ import annotations

from ._common import (
    add_geometry_option,
    add_hgt_options,
    add_model_option,
    add_params_option,
    fmt,
    geometry_of,
    model_options,
    models_of,
    number,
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


def add_case_options(p) -> None:
    """Options that fix one radial case: shared by ``solve`` and ``discharge``."""
    from ..radial import R1_DEFAULT

    p.add_argument(
        "--mu", type=number, required=True, help="particle friction coefficient (fits: 0..1)"
    )
    add_model_option(p)
    add_geometry_option(p)
    p.add_argument(
        "--r1",
        type=number,
        default=R1_DEFAULT,
        help=f"top radius / arch radius (default {R1_DEFAULT:g}, inferred from the paper)",
    )
    p.add_argument(
        "--phi", type=number, default=None, help="solids volume fraction (default phi_c(mu))"
    )
    add_params_option(p)
    add_hgt_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_parser(sub) -> None:
    p = sub.add_parser("solve", help=HELP, description=HELP + ".")
    add_case_options(p)
    p.set_defaults(run=run, references=references)


def solutions(args, geometry=None):
    """``{model: RadialSolution}`` and the overrides, for the case the options describe."""
    from ..radial import solve

    models = models_of(args.model)
    params = params_of(args)
    options = model_options(args, models)
    geometry = geometry_of(args) if geometry is None else geometry
    out = {}
    for model in models:
        from ..radial import MODELS

        own = {k: v for k, v in options.items() if k in MODELS[model].options}
        out[model] = solve(
            args.mu, model, r1=args.r1, phi=args.phi, params=params, geometry=geometry, **own
        )
    return out, params


def inputs(args, sols, params) -> dict:
    any_sol = next(iter(sols.values()))
    return {
        "mu": args.mu,
        "geometry": any_sol.geometry.name,
        "r1": any_sol.r1,
        "phi": any_sol.phi,
        "phi_source": "given" if args.phi is not None else "phi_c(mu)",
        "params_file": args.params,
        "overrides": params or {},
        "hgt_K": args.hgt_K,
        "hgt_delta": args.hgt_delta,
    }


def references(args) -> list[str]:
    from ..radial import MODELS

    keys = ["sun_sundaresan_2011"]
    for m in models_of(args.model):
        keys += MODELS[m].references
    keys += geometry_of(args).references
    return keys


def run(args) -> int:
    sols, params = solutions(args)
    inp = inputs(args, sols, params)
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
        cells = (f"{fmt(summ[c]):>{w}}" for c, w in zip(cols, widths, strict=True))
        print(f"{name:<8}" + "".join(cells))
    if "hgt" in sols:
        h = sols["hgt"]
        print(f"hgt: K = {h.hgt_K:.4f} ({h.hgt_K_source})")
    return 0
