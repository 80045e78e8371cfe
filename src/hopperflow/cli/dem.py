"""``hopperflow dem run|compare``: the hopper in LAMMPS, and its runs beside the models."""

from __future__ import annotations

import sys

from ..errors import InputError
from ._common import Parser, number, outlet_of, print_json

HELP = "run the hopper in DEM (LAMMPS, the dem extra) and compare runs with the models"


def add_parser(sub) -> None:
    p = sub.add_parser("dem", help=HELP, description=HELP + ".")
    dsub = p.add_subparsers(
        dest="dem_command",
        parser_class=Parser,
        metavar="{run,compare,campaign,rerun,fields,reference}",
        help="run: simulate one hopper; compare: runs beside the models; campaign: many "
        "runs; rerun: a stored run's inputs again; fields: draw a run's field maps; "
        "reference: the reference runs",
    )
    r = dsub.add_parser(
        "run",
        help="simulate one hopper discharge and measure W, C and the radial profiles",
        description="Simulate one hopper discharge in LAMMPS (fill, settle, open, "
        "discharge with recycling) and measure W with its error, Beverloo's C and the "
        "radial profiles. Runs unchanged under `mpiexec -n N`.",
    )
    r.add_argument("--mu", type=number, required=True, help="particle friction coefficient")
    r.add_argument("--alpha", type=number, required=True, help="hopper half-angle [deg]")
    o = r.add_mutually_exclusive_group(required=True)
    o.add_argument("--outlet-diameter", type=number, help="outlet diameter of a cone [m]")
    o.add_argument("--outlet-width", type=number, help="slot width of a wedge [m]")
    r.add_argument("--particle-diameter", type=number, required=True, help="d [m]")
    r.add_argument(
        "--geometry", default=None, metavar="{cone,wedge}", help="default from the outlet option"
    )
    r.add_argument("--particles", type=int, default=3000, help="number of particles (default 3000)")
    r.add_argument(
        "--time", type=number, default=0.5, help="simulated discharge time [s] (default 0.5)"
    )
    r.add_argument(
        "--protocol",
        default="rain",
        metavar="{rain,periodic,drain}",
        help="what happens to discharged particles (default rain)",
    )
    r.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    r.add_argument(
        "--size-spread", type=number, default=0.0, help="diameters uniform in d(1 +- s) (default 0)"
    )
    r.add_argument(
        "--density", type=number, default=2500.0, help="particle density [kg/m^3] (default 2500)"
    )
    r.add_argument("--youngs-modulus", type=number, default=5e6, help="E [Pa] (default 5e6)")
    r.add_argument("--poisson-ratio", type=number, default=0.3, help="nu (default 0.3)")
    r.add_argument("--restitution", type=number, default=0.5, help="restitution (default 0.5)")
    r.add_argument("--wall-friction", type=number, default=None, help="wall friction (default mu)")
    r.add_argument(
        "--timestep", type=number, default=None, help="[s] (default: Hertz contact time / 15)"
    )
    r.add_argument(
        "--height", type=number, default=None, help="wall height [m] (default: from the count)"
    )
    r.add_argument(
        "--slot-length", type=number, default=None, help="wedge's periodic depth [m] (default 8 d)"
    )
    r.add_argument("--out", metavar="DIR", required=True, help="run directory")
    r.add_argument("--force", action="store_true", help="simulate again even if DIR holds this run")
    r.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    _add_run_controls(r)
    r.set_defaults(run=run, references=references)
    _add_compare_parser(dsub)
    from . import dem_more

    dem_more.add_parsers(dsub)
    p.set_defaults(run=_no_subcommand, references=lambda a: [], dem_parser=p)


def _add_compare_parser(dsub) -> None:
    c = dsub.add_parser(
        "compare",
        help="draw DEM runs beside the NSD, no-NSD, HGT and rough-wall predictions",
        description="Overlay the DEM profiles and C of one or more run directories on the "
        "models, each evaluated at the run's own measured free-surface radius.",
    )
    c.add_argument("dirs", nargs="+", metavar="DIR", help="run directories of `dem run`")
    c.add_argument("--out", metavar="FIG", default=None, help="figure file (.png/.pdf/.svg)")
    c.add_argument("--no-rough", action="store_true", help="leave out the rough-wall models")
    c.add_argument("--json", action="store_true", help="print the C table as JSON")
    c.add_argument(
        "--continuum",
        metavar="CDIR",
        default=None,
        help="a continuum solve of the same hopper: draw it beside the DEM run's field maps "
        "(one DIR; with --out)",
    )
    c.set_defaults(run=compare, references=compare_references)


def _add_run_controls(r) -> None:
    """The options of a long run: its fill, checkpoints and resuming."""
    r.add_argument(
        "--fill",
        default="auto",
        metavar="{auto,random,pack}",
        help="how the hopper is filled (default auto: random up to 4000 particles, pack above)",
    )
    r.add_argument(
        "--checkpoint-interval",
        type=number,
        default=None,
        metavar="S",
        help="simulated seconds between checkpoints (default a quarter of --time)",
    )
    r.add_argument(
        "--resume",
        action="store_true",
        help="go on with the interrupted run in DIR (the same command does it too); "
        "refused if there is none",
    )


def _no_subcommand(args) -> int:
    args.dem_parser.print_help()
    return 0


def references(args) -> list[str]:
    refs = ["lammps_2022", "johnson_1985", "beverloo_1961"]
    if getattr(args, "fill", "auto") != "random":  # the packed fill: random sequential addition
        refs.append("widom_1966")
    return refs


def compare_references(args) -> list[str]:
    return ["sun_sundaresan_2011", "sun_sundaresan_2012", "lammps_2022", "beverloo_1961"]


def inputs_of(args):
    from ..dem import DEMInputs

    geometry, outlet = outlet_of(args)
    return DEMInputs(
        mu=args.mu,
        alpha_deg=args.alpha,
        outlet=outlet,
        particle_diameter=args.particle_diameter,
        geometry=geometry,
        particles=args.particles,
        time=args.time,
        protocol=args.protocol,
        seed=args.seed,
        size_spread=args.size_spread,
        density=args.density,
        youngs_modulus=args.youngs_modulus,
        poisson_ratio=args.poisson_ratio,
        restitution=args.restitution,
        wall_friction=args.wall_friction,
        timestep=args.timestep,
        height=args.height,
        slot_length=args.slot_length,
        fill=getattr(args, "fill", "auto"),
        checkpoint_interval=getattr(args, "checkpoint_interval", None),
    )


class _Bar:
    """Simulated time, particles discharged and ETA on stderr, on a terminal only (and on
    rank 0 only under mpiexec)."""

    def __init__(self, total: float):
        import os
        import shutil

        from tqdm import tqdm

        from .._parallel import world_rank

        size = shutil.get_terminal_size()
        position = os.environ.get("HOPPERFLOW_BAR_POSITION", "")  # under a campaign's bar
        self.bar = tqdm(
            position=int(position) if position.isdigit() else None,
            total=round(total, 6),
            unit="s",
            unit_scale=False,
            bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated "
            "[{elapsed}<{remaining}{postfix}]",
            file=sys.stderr,
            disable=not sys.stderr.isatty() or world_rank() != 0,
            leave=False,
            ncols=size.columns,
            nrows=size.lines,  # where a pty reports 0x0 tqdm would hide the bar
            desc="dem",
        )
        self.done = 0.0

    def phase(self, text: str) -> None:
        self.bar.set_description_str(f"dem: {text}")

    def __call__(self, t, t_end, discharged):
        if self.done == 0.0:
            self.phase("discharging")
        self.bar.update(round(t - self.done, 9))
        self.done = t
        self.bar.set_postfix_str(f"{discharged} discharged", refresh=False)

    def close(self):
        self.bar.close()


def run(args) -> int:
    return execute(args, inputs_of(args))


def execute(args, inputs) -> int:
    """Run (or reuse, or resume) ``inputs`` into ``args.out`` and report it."""
    from .. import dem
    from .._parallel import world_rank

    bar = _Bar(
        max(1, round(inputs.time / inputs.recycle_interval))
        * inputs.steps(inputs.recycle_interval)
        * inputs.dt
    )
    if args.force and args.resume:
        raise InputError("--force runs again from the start; --resume goes on: give one")
    try:
        result = dem.run(inputs, args.out, reuse=not args.force, progress=bar, resume=args.resume)
    finally:
        bar.close()
    if world_rank() != 0:
        return 0  # under mpiexec only rank 0 reports
    if result.reused:
        print(f"hopperflow: {reuse_line(result, args.out)}", file=sys.stderr)
    if args.json:
        print_json(result.to_json())
        return 0
    _print(result)
    return 0


def reuse_line(result, out) -> str:
    """What a reused run directory is, in one line (with the rank count asked for)."""
    from .._parallel import world_size

    then, now = result.timings.get("ranks"), world_size()
    ranks = ""
    if then is not None and then != now:
        ranks = f"; it ran on {then} rank(s), here {now}: the rank count does not change the run"
    return (
        f"reused the finished run in {str(out)!r} (the same inputs; --force runs it again)" + ranks
    )


def _print(res) -> None:
    p = res.inputs
    where = (
        f"{p.alpha_deg:g}-degree {p.geometry}, outlet {p.outlet:g} m, d = {p.particle_diameter:g} m"
    )
    print(f"DEM: {where}, mu = {p.mu:g}, wall {p.mu_wall:g}, {p.particles} particles, {p.protocol}")
    unit = "kg/s" + (f" over a {p.slot:g} m slot" if p.geometry == "wedge" else "")
    if res.W is None:
        print(f"no rate measured ({res.status})")
    else:
        a, b = res.steady_window_s
        state = "steady" if res.steady else "NOT steady: see the note"
        print(f"W = {res.W:.4g} +- {res.W_err:.2g} {unit} over [{a:.3f}, {b:.3f}] s ({state})")
    if res.C is not None:
        print(
            f"C = {res.C:.4f} +- {res.C_err:.2g} (Beverloo, k = {p.beverloo_k:g}); "
            f"{res.C_no_annulus:.4f} with k = 0; rho_b = {res.bulk_density:.1f} kg/m^3"
        )
    bins = len(res.profiles.get("r_over_r0", ()))
    if res.r1_hat is None:
        print(f"free surface: not measured (see the note); profiles in {bins} bins")
    else:
        print(f"free surface r1/r0 = {res.r1_hat:.3f}; profiles in {bins} bins")
    t = res.timings
    if t.get("steps_per_s"):
        print(
            f"{t['steps_per_s']:.0f} steps/s, {t['particle_steps_per_s']:.3g} particle-steps/s "
            f"on {t['ranks']} rank(s); Python overhead {100 * t['python_overhead']:.1f} % of LAMMPS"
        )
    for n in res.notes:
        print(f"note: {n}")
    for h in res.history:
        print(f"history: {h}")


def compare(args) -> int:
    from .. import dem
    from ..dem import compare as C
    from .dem_more import figure_target, save_figure_to

    target = figure_target(args.out) if args.out is not None else None
    results = [dem.load(d) for d in args.dirs]
    if args.continuum is not None:
        return _compare_continuum(args, results, target)
    rough = not args.no_rough
    rows = C.table(results, rough=rough)
    if target is not None:
        save_figure_to(C.figure(results, rough=rough), target)
    if args.json:
        print_json({"runs": rows})
        return 0
    for row in rows:
        err = row["C_dem_err"]
        print(f"{row['run']}: r1/r0 = {row['r1_hat']:.3f}")
        print(
            f"  DEM C (k = 0) = {row['C_dem']:.4f} +- {err:.2g}; with Beverloo's empty annulus "
            f"(k = {row['beverloo_k']:g}) {row['C_dem_beverloo']:.4f}"
        )
        for k, v in row["C_models"].items():
            rel = (v - row["C_dem"]) / row["C_dem"]
            print(f"  {k:<26} C = {v:.4f}  ({100 * rel:+.0f} % against DEM)")
        for n in row["notes"]:
            print(f"  note: {n}")
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0


def _compare_continuum(args, results, target) -> int:
    """One DEM run beside a continuum solve of the same hopper (a figure)."""
    from ..continuum.result import load as load_continuum
    from ..dem.plots import continuum_figure
    from .dem_more import save_figure_to

    if len(results) != 1 or target is None:
        raise InputError("--continuum draws one DEM run beside it: give one DIR and --out FIG")
    fig = continuum_figure(results[0], load_continuum(args.continuum))
    save_figure_to(fig, target)
    print(f"wrote {args.out}")
    return 0
