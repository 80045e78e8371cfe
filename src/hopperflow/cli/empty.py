"""``hopperflow empty``: how long a silo takes to empty, mass against time per theory."""

from __future__ import annotations

from ..errors import InputError
from . import _options
from ._common import number, print_json

HELP = "time to empty a silo (or hopper) and the mass against time, for every theory"

FLAGS = (
    "--mu",
    *_options.RATE_HOPPER,
    "--particle-diameter",
    "--particle-density",
    "--bulk-density",
    "--solids-fraction",
    "--delta",
    "--beta-d",
    "--beverloo-c",
    "--beverloo-k",
    "--wall-friction",
    "--phi-w",
    "--material",
)
#: The density is not required here: without it a fill mass is refused naming what is
#: missing (the bulk density turns a mass into a height), and every rate says so too.
REQUIRED = ("half_angle_deg", "outlet", "particle_diameter")


def add_parser(sub) -> None:
    p = sub.add_parser("empty", help=HELP, description=HELP + ".")
    _options.add_case(p)
    _options.add(
        p,
        *FLAGS,
        help={
            "--fill-height": "the initial fill: its surface above the outlet [m] (or "
            "--fill-mass, --r1; one of them is required)",
            "--r1": "the initial fill: where its flat top meets the hopper's wall, over the "
            "arch radius r0 (or --fill-mass, --fill-height; no default)",
            "--wall-friction": "wall friction tan(phi_w): the bin's walls (Janssen)",
            "--delta": "effective angle of internal friction [deg]: Janssen's K = 1 - sin "
            "delta (Jaky), hgt-delta",
        },
    )
    p.add_argument(
        "--fill-mass",
        type=number,
        default=None,
        metavar="KG",
        help="the initial fill's mass [kg] (needs the bulk density; or --fill-height, "
        "--r1: one of them is required)",
    )
    p.add_argument(
        "--janssen-k",
        type=number,
        default=None,
        metavar="K",
        help="Janssen's stress ratio in the bin (default Jaky's 1 - sin delta)",
    )
    p.add_argument(
        "--last-phase",
        choices=("constant", "radial"),
        default="constant",
        help="the correlations' rate once the surface is in the hopper: constant "
        "to the end (default), or scaled by the NSD model's V_hat(r1)",
    )
    p.add_argument(
        "--at",
        type=number,
        nargs="+",
        default=None,
        metavar="S",
        help="also give the mass left at these times [s]",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="also write the mass-time figure and the curves (empty.json)",
    )
    _add_continuum_options(p)
    _add_dem(p)
    p.add_argument("--format", default=None, help="figure formats with --out (default png)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run, references=references, spellings=SPELLINGS)


def _add_continuum_options(p) -> None:
    p.add_argument(
        "--continuum",
        nargs="*",
        default=None,
        metavar="MODEL",
        help="add the 2-D continuum's quasi-steady sequence (at most 8 steady solves per "
        "model, each from the previous one's field; the continuum extra, Python >= 3.12; "
        "slow) for the models named: mu-i (alone the default), nsd, no-nsd",
    )
    p.add_argument(
        "--mesh-size",
        type=number,
        default=None,
        metavar="M",
        help="with --continuum: the element size at the outlet [m] (default: the outlet's "
        "half-width / 24 for mu-i, / 16 for nsd and no-nsd)",
    )


#: How empty's own options are spelled in the reasons it gives.
SPELLINGS = {"fill_mass": "--fill-mass", "janssen_K": "--janssen-k", "continuum": "--continuum"}


def _add_dem(p) -> None:
    p.add_argument(
        "--dem",
        metavar="RUN",
        default=None,
        help="a DEM drain of a silo run to the end (a run directory or reference:NAME): "
        "its silo, grains, fill and settled bulk density are the theories', and its "
        "mass against time is set beside theirs",
    )


def references(args) -> list[str]:
    """What the theories that give a rate over the fill cite, and Janssen's bin."""
    from ..empty import CONTINUUM, NOT_INTEGRATED
    from ..theories import THEORIES

    keys = ["janssen_1895", "nedderman_1992", "jaky_1944"]
    asked = _continuum_rows(args)
    for name, entry in THEORIES.items():
        if name not in NOT_INTEGRATED and (name not in CONTINUUM or name in asked):
            keys += [k for k in entry.references if k not in keys]
    return keys


def _continuum_rows(args) -> list[str]:
    """The continuum's rows ``--continuum`` asks for (``[]`` without it)."""
    from ..empty import CONTINUUM

    if args.continuum is None:
        if args.mesh_size is not None:
            raise InputError("--mesh-size applies with --continuum (the continuum's solves)")
        return []
    models = args.continuum or ["mu-i"]
    rows = {model: row for row, model in CONTINUUM.items()}
    for m in models:
        if m not in rows:
            raise InputError(f"--continuum {m}: unknown model; allowed: " + ", ".join(rows))
    return [rows[m] for m in dict.fromkeys(models)]


#: The model constants ``--dem`` takes beside the run (they are no part of it).
MODEL_CONSTANTS = {
    "--delta": "internal_friction_angle_deg",
    "--beta-d": "stagnant_zone_angle_deg",
    "--beverloo-c": "beverloo_c",
    "--beverloo-k": "beverloo_k",
}


def _with_dem(args, options):
    """The DEM drain's silo, grains and fill, every theory beside it: none of them may be
    given again (they would not be the run's); the theories' constants may."""
    from .. import dem
    from .. import empty as E
    from ..case import material_set_kwargs

    fixed = [f for f in FLAGS if f not in MODEL_CONSTANTS and f != "--material"]
    given = [f for f in fixed if getattr(args, _dest(f), None) is not None]
    given += ["--case"] * (getattr(args, "case", None) is not None)
    given += ["--fill-mass"] * (args.fill_mass is not None)
    if given:
        allowed = ", ".join([*MODEL_CONSTANTS, "--material", "--janssen-k", "--last-phase"])
        raise InputError(
            f"{given[0]}: with --dem the silo, the grains and the fill are the DEM run's; "
            f"leave it out (allowed beside it: {allowed})"
        )
    constants = {k: getattr(args, _dest(f)) for f, k in MODEL_CONSTANTS.items()
                 if getattr(args, _dest(f), None) is not None}  # fmt: skip
    if args.material is not None:
        constants["mu_i"] = material_set_kwargs(args.material, {"solids_fraction": 1})["mu_i"]
    return E.with_dem(dem.load(args.dem), args.dem, material=constants, **options)


def _dest(flag: str) -> str:
    return flag.lstrip("-").replace("-", "_")


def run(args) -> int:
    from .. import empty as E
    from ..theories import THEORIES

    if args.format is not None and args.out is None:
        raise InputError("--format applies with --out (the figure); leave it out")
    rows = _continuum_rows(args)
    fmts = claimed = None
    if args.out is not None:
        from .figures import formats

        fmts = formats(args.format or "png")
        claimed = E.claim_report(args.out)  # a bad --out refused before the work
    if args.at is not None:
        for t in args.at:
            if t < 0:
                raise InputError(f"--at {t:g}: a time must be >= 0 s (from the start)")
    # without --continuum its rows say they were not asked for; with it, the models named
    names = [n for n in THEORIES if n not in E.CONTINUUM or n in rows] if rows else None
    options = {"last_phase": args.last_phase, "janssen_K": args.janssen_k, "theories": names,
               "continuum": bool(rows),
               "continuum_options": None if args.mesh_size is None
               else {"mesh_size": args.mesh_size}}  # fmt: skip
    if args.dem is not None:
        e = _with_dem(args, options)
    else:
        hopper, material, _ = _options.domain_of(args, required=REQUIRED)
        e = E.empty(hopper, material, fill_mass=args.fill_mass, **options)
    written = E.write_report(e, claimed, fmts) if args.out is not None else []
    if args.json:
        out = e.to_dict()
        if args.at is not None:
            for name, d in e.theories.items():
                out["theories"][name]["mass_at_kg"] = {
                    f"{t:g}": float(d.mass_at(t)) for t in args.at
                }
        print_json({**out, "written": [str(p) for p in written]})
    else:
        print(E.format_text(e, args.at))
        if written:
            print(f"\nwrote {len(written)} files to {args.out}")
    return 0
