"""``hopperflow continuum``: the 2-D steady mu(I) hopper on FEniCSx (the continuum extra)."""

from __future__ import annotations

import sys

from ..errors import InputError
from . import _options
from ._common import number, print_json

HELP = "the 2-D continuum hopper: steady mu(I) discharge on FEniCSx (Python >= 3.12 extra)"


def add_parser(sub) -> None:
    p = sub.add_parser("continuum", help=HELP, description=HELP + ".")
    _options.add_case(p)
    _options.add(
        p, "--geometry", "--alpha", "--outlet-diameter", "--outlet-width", "--fill-height",
        "--r1", "--particle-diameter", "--particle-density", "--solids-fraction",
        "--wall-friction", "--phi-w", "--g",
        help={
            "--fill-height": "the material's (and the walls') top above the outlet [m]",
            "--r1": "or where that top meets the walls, over the arch radius r0",
            "--particle-density": "grain density [kg/m^3] (default 2500)",
            "--solids-fraction": "solids fraction (default 0.6)",
            "--wall-friction": "Coulomb wall friction tan(phi_w) (default: none, no-slip walls)",
        },
    )  # fmt: skip
    p.add_argument(
        "--wall", default=None, metavar="{no-slip,coulomb}",
        help="wall (default: coulomb with a wall friction, else no-slip)",
    )  # fmt: skip
    p.add_argument(
        "--surcharge", type=number, default=None, help="top normal stress [Pa] (default 0)"
    )
    p.add_argument(
        "--mesh-size",
        type=number,
        default=None,
        help="element size at the outlet [m] (default: the outlet's half-width / 24)",
    )
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write result, fields, figures")  # fmt: skip
    p.add_argument("--no-fields", action="store_true", help="with --out: no ParaView fields")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run, references=references)


def references(args) -> list[str]:
    return ["jop_2006", "staron_2012", "barker_2015", "dolfinx_2023"]


REQUIRED = ("half_angle_deg", "outlet", ("fill_height", "r1"), "particle_diameter")
NUMERICS = ("wall", "surcharge", "mesh_size")


def inputs_of(args):
    """The continuum inputs, the hopper, the material and the numerics given."""
    from ..continuum import ContinuumInputs

    hopper, material, extras = _options.domain_of(args, required=REQUIRED)
    numerics = dict(extras.get("continuum", {}))
    numerics.update({k: getattr(args, k) for k in NUMERICS if getattr(args, k) is not None})
    if args.wall == "no-slip" and args.wall_friction is not None:
        raise InputError("--wall-friction applies to a Coulomb wall (--wall coulomb)")
    inputs = ContinuumInputs.from_domain(hopper, material, **numerics)
    return inputs, hopper, material, numerics


def _stage_line(st) -> None:
    if not sys.stderr.isatty():
        return
    what = {
        "stokes": "Stokes guess",
        "eps": f"eps = {st.eps:g}",
        "eta_min": f"eta_min = {st.eta_min:g}",
    }
    state = f"C = {st.C:.5f}" if st.converged else "no convergence"
    print(
        f"continuum: {what[st.kind]:<18} {state}  "
        f"({st.newton_iterations} Newton, {st.seconds:.2f} s)",
        file=sys.stderr,
    )


def run(args) -> int:
    from .. import continuum
    from ..continuum._engine import modules

    inputs, hopper, material, numerics = inputs_of(args)
    if args.out is not None:
        from pathlib import Path

        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {args.out!r} is a file; give a directory")
        if not out.parent.is_dir():
            raise InputError(f"the parent of --out {args.out!r} does not exist")
    modules()  # the missing extra or Python version is named before any work
    res = continuum.solve(inputs, args.out, progress=_stage_line, fields=not args.no_fields)
    MPI = modules()[4]
    if MPI.COMM_WORLD.rank != 0:
        return 0  # under mpiexec only rank 0 reports
    if args.json:
        from ..case import to_case

        data = res.to_json()
        data["inputs"]["case"] = to_case(hopper, material, {"continuum": numerics})
        print_json(data)
        return 0
    P = res.inputs
    unit = "kg/(s m)" if P.geometry == "wedge" else "kg/s"
    ex = res.eta_min_extrapolated
    h = P.hopper
    print(
        f"continuum mu(I): {P.alpha_deg:g}-degree {P.geometry}, outlet {P.outlet:g} m, "
        f"fill height {P.height:g} m (its top meets the walls at r1 = {h.r1:.4g}, crosses the "
        f"axis at {h.r1_axis:.4g}), d = {P.particle_diameter:g} m, {P.wall} walls"
    )
    print(f"W = {res.W:.5g} {unit}, C = {res.C:.4f} at eta_min = {P.eta_min:g} ({res.status})")
    if ex.get("W") is not None:
        print(f"eta_min -> 0: W = {ex['W']:.5g} {unit}, C = {ex['C']:.4f} ({ex['method']})")
    print(
        f"{res.dofs} dofs, {res.cells} cells on {res.ranks} rank(s); mass balance "
        f"{res.mass_balance_rel:.1e}; {res.timings['solve_s']:.2f} s"
    )
    ill = res.ill_posed_fraction
    if ill.get("window"):
        lo, hi = ill["window"]
        print(
            f"mu(I) ill-posed outside I in [{lo:.3g}, {hi:.3g}]: {100 * ill['below']:.0f} % of the "
            f"hopper below, {100 * ill['above']:.0f} % above"
        )
    for n in res.notes:
        print(f"note: {n}")
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0
