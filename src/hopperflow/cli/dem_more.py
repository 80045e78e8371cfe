"""``hopperflow dem campaign|fields|reference``: many runs, field maps, and the reference
runs shipped with hopperflow."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import InputError
from ._common import number, print_json


def add_parsers(dsub) -> None:
    """``dem fields`` and ``dem reference`` (``dem campaign``: :func:`add_campaign`)."""
    f = dsub.add_parser(
        "fields",
        help="draw a run's field maps (velocity, solids fraction, stress, K, fabric, Z)",
        description="Draw the field maps of a run directory (or reference:NAME): time "
        "averages over the steady window on the polar grid about the virtual apex.",
    )
    f.add_argument("dir", metavar="DIR", help="run directory of `dem run`, or reference:NAME")
    f.add_argument("--out", metavar="FIG", required=True, help="figure file (.png/.pdf/.svg)")
    f.add_argument(
        "--quantities",
        default=None,
        help="comma list of field-map quantities (default speed,phi,p,K,A_rr,Z)",
    )
    f.add_argument(
        "--outlet",
        action="store_true",
        help="draw where the rate is set instead: v, phi and the mass flux across the "
        "outlet, v, phi and the acceleration along the axis, the free-fall arch",
    )
    f.set_defaults(run=fields, references=references)
    g = dsub.add_parser(
        "reference",
        help="list the reference DEM runs shipped with hopperflow (no LAMMPS needed)",
        description="List the reference runs: name, inputs, W with its error, C, r1/r0, "
        "the bulk solids fraction and, for a wedge, Kz. Use them as reference:NAME.",
    )
    g.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    g.set_defaults(run=reference, references=references)


def references(args) -> list[str]:
    return [
        "lammps_2022",
        "beverloo_1961",
        *(["janda_2012"] if getattr(args, "outlet", False) else []),
    ]


def add_campaign(dsub) -> None:
    c = dsub.add_parser(
        "campaign",
        help="run the product of friction, wall friction, seeds, geometries and sizes",
        description="Run every combination as its own run directory under DIR/cases, "
        "skipping finished cases and resuming interrupted ones; write DIR/campaign.csv "
        "and campaign.json (one row per case, and the seeds' mean and spread per "
        "parameter set). --dry-run prints the plan and its estimated cost. --cell shear: "
        "shear cells (hopperflow dem shear) instead of hoppers.",
    )
    c.add_argument("--mu", required=True, help="comma list of particle friction coefficients")
    c.add_argument(
        "--wall-friction", default=None, help="comma list: 'same' (= mu) or numbers (same)"
    )
    c.add_argument("--seeds", type=int, default=1, help="seeds 1..N of each case (default 1)")
    c.add_argument("--geometry", default=None, help="comma list of cone, wedge (default cone)")
    c.add_argument("--particles", default=None,
                   help="comma list of counts (default 3000; a shear cell's 1000)")  # fmt: skip
    c.add_argument("--alpha", type=number, default=None, help="half-angle [deg] (default 30)")
    c.add_argument("--outlet-diameter", type=number, default=None,
                   help="a cone's outlet diameter [m] (default 0.032)")  # fmt: skip
    c.add_argument("--outlet-width", type=number, default=None,
                   help="a wedge's outlet slot width [m] (default 0.032)")  # fmt: skip
    c.add_argument(
        "--outlet", type=number, default=None,
        help="both at once, for a campaign of cones and wedges with one outlet size [m]",
    )  # fmt: skip
    c.add_argument("--particle-diameter", type=number, default=0.004, help="d [m] (0.004)")
    c.add_argument(
        "--outlet-grains", default=None, metavar="N,...",
        help="a size sweep: outlets of N particle diameters each, the --particles count "
        "(at the outlet given, default 0.032 m) scaled as the outlet cubed (cone) or squared "
        "(wedge), so that every size fills to the same r1/r0",
    )  # fmt: skip
    c.add_argument("--time", type=number, default=None, help="discharge time [s] (default 0.5)")
    c.add_argument("--fill", default=None, metavar="{auto,random,pack}", help="(default auto)")
    c.add_argument(
        "--checkpoint-interval",
        type=number,
        default=None,
        metavar="S",
        help="simulated seconds between a case's checkpoints (default a quarter of --time)",
    )
    c.add_argument("--out", metavar="DIR", required=True, help="campaign directory")
    c.add_argument("--ranks", type=int, default=1, help="MPI ranks per case (default 1)")
    add_scheduler(c)
    c.add_argument("--dry-run", action="store_true", help="print the plan and its cost only")
    c.add_argument("--json", action="store_true", help="print the summary (or plan) as JSON")
    c.set_defaults(run=campaign, references=references)


def add_scheduler(p) -> None:
    """``--scheduler``: where a campaign's cases run (:mod:`hopperflow.campaign`)."""
    p.add_argument(
        "--scheduler",
        default="serial",
        metavar="WHERE",
        help="serial (one case after another, the default), local:N (N Dask workers on this "
        "machine), tcp://HOST:PORT or tls://HOST:PORT (a running Dask scheduler), slurm or pbs "
        "(dask-jobqueue, configured in Dask's config; slurm:JOBS starts JOBS jobs)",
    )


#: The hopper campaign's own options (``--cell shear`` refuses them), with their defaults.
HOPPER_ONLY = {"--wall-friction": "same", "--geometry": "cone", "--alpha": 30.0,
               "--outlet-diameter": None, "--outlet-width": None, "--outlet": None,
               "--time": 0.5, "--fill": "auto", "--checkpoint-interval": None,
               "--outlet-grains": None}  # fmt: skip


def campaign_cases(args):
    from ..dem import campaign as K

    for flag, default in {**HOPPER_ONLY, "--particles": "3000"}.items():
        dest = flag[2:].replace("-", "_")
        setattr(args, dest, default if getattr(args, dest) is None else getattr(args, dest))
    return K.cases(
        K.parse_list(args.mu, "--mu"),
        K.parse_list(args.wall_friction, "--wall-friction", K.wall_value),
        args.seeds,
        K.parse_list(args.geometry, "--geometry", str),
        K.parse_list(args.particles, "--particles", int),
        outlet_grains=_outlet_grains(args.outlet_grains),
        alpha_deg=args.alpha,
        outlet=_campaign_outlets(args),
        particle_diameter=args.particle_diameter,
        time=args.time,
        fill=args.fill,
        checkpoint_interval=args.checkpoint_interval,
    )


def _grains(s: str) -> float:
    v = float(s)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(s)
    return v


_grains.allowed = "numbers > 0 (outlet sizes in particle diameters)"


def _outlet_grains(text):
    from ..dem import campaign as K

    return None if text is None else K.parse_list(text, "--outlet-grains", _grains)


def check_memory(cases, ranks: int, scheduler) -> None:
    """Refuse a campaign whose largest case (times the cases run at once: a local
    cluster's workers) would not fit in this machine's memory; a remote scheduler's
    machines are not known here, and are not checked."""
    from ..dem import cost

    if scheduler.kind not in ("serial", "local") or not cases:
        return
    have = cost.machine_memory_mb()
    big = max(cases, key=lambda c: c.inputs.particles)
    need = cost.memory_mb(big.inputs, ranks) * scheduler.workers
    if have is None or need <= have:
        return
    at_once = f" times {scheduler.workers} run at once" if scheduler.workers > 1 else ""
    raise InputError(
        f"the largest case, {big.name} ({big.inputs.particles} particles on {ranks} rank(s)), "
        f"needs about {need / 1024:.3g} GB{at_once}; this machine has {have / 1024:.3g} GB "
        "(allowed: fewer particles, ranks or workers, or a scheduler on larger machines)"
    )


def _campaign_outlets(args) -> dict:
    """``{geometry: outlet}``: --outlet-diameter for the cones, --outlet-width for the
    wedges, or --outlet for both (0.032 m unless given)."""
    from ..dem import campaign as K

    own = {"cone": ("--outlet-diameter", args.outlet_diameter),
           "wedge": ("--outlet-width", args.outlet_width)}  # fmt: skip
    geos = set(K.parse_list(args.geometry, "--geometry", str))
    for geo, (flag, v) in own.items():
        if v is not None and args.outlet is not None:
            raise InputError(f"give {flag} or --outlet (both geometries), not both")
        if v is not None and geo not in geos:
            raise InputError(f"{flag} is a {geo}'s outlet; --geometry has no {geo}")
    both = 0.032 if args.outlet is None else args.outlet
    return {geo: both if v is None else v for geo, (_, v) in own.items()}


def campaign(args) -> int:
    from .. import campaign as E
    from ..dem import campaign as K

    scheduler = E.parse_scheduler(args.scheduler)
    E.check_ranks(args.ranks, scheduler)
    E.require(scheduler)  # a dry run refuses what the run would
    cases = campaign_cases(args)
    check_memory(cases, args.ranks, scheduler)
    claimed = K.claim(args.out, cases)
    if args.dry_run:
        return _dry_run(args, cases, claimed, scheduler)
    from ..dem._engine import lammps_module

    lammps_module()  # the missing extra is named before the campaign directory is made
    d = claimed.path

    def todo():
        costs = {r["case"]: r["wall_s"] for r in _estimates(args, cases, claimed)}
        tasks = [_task(d, c, args.ranks, costs.get(c.name)) for c in cases
                 if K.case_state(d / "cases" / c.name) != "done"]  # fmt: skip
        return tasks, len(cases) - len(tasks)

    summary = E.campaign(
        d, scheduler, lambda: K.prepare(claimed, cases, ["hopperflow", *sys.argv[1:]]), todo,
        lambda problems: K.write_summary(d, cases, problems),
    )  # fmt: skip
    return _report(args, summary, d)


def _task(d: Path, case, ranks: int, cost_s):
    from ..campaign import Task
    from ..dem import campaign as K

    d = d.resolve()  # the workers may run elsewhere, in other working directories
    run_dir = d / "cases" / case.name
    cmd = K.command_for(d / "cases" / f"{case.name}.json", run_dir, ranks)
    return Task(case.name, tuple(cmd), run_dir, cost_s)


def _known(claimed):
    """Measured runs to estimate costs from: the campaign's finished cases, the reference."""
    from ..dem import cost, reference
    from ..dem.result import load

    known = []
    if claimed.holds is not None:
        done = [p for p in (claimed.path / "cases").glob("*/") if (p / "result.json").is_file()]
        runs = []
        for p in done:  # a damaged or unfinished case tells nothing of the cost
            try:
                runs.append(load(p))
            except InputError:
                continue
        known += cost.measured(runs, "this campaign's finished cases")
    # a run timed while others shared the machine (a campaign of several at once) is no
    # measure of one run's speed: the reference set's speeds are its runs made alone
    idx = reference.index()
    shared = {c["name"] for c in idx["campaigns"] if c.get("at_once", 1) > 1}
    refs = [load(reference.PREFIX + n) for n in reference.names()
            if idx["runs"][n]["campaign"] not in shared]  # fmt: skip
    known += cost.measured(refs, "the reference set")
    return known


def _estimates(args, cases, claimed) -> list[dict]:
    """Each case's state and estimated cost (:func:`hopperflow.dem.cost.estimate`)."""
    from ..campaign import last_states
    from ..dem import campaign as K
    from ..dem import cost

    known = _known(claimed)
    last = last_states(claimed.path) if claimed.holds else {}
    rows = []
    for c in cases:
        state = K.checked_state(claimed.path / "cases" / c.name) if claimed.holds else "pending"
        if state == "pending" and last.get(c.name) == "failed":  # left nothing but its row
            state = "failed"
        rows.append({"case": c.name, "state": state, **cost.estimate(c.inputs, args.ranks, known),
                     "memory_mb": cost.memory_mb(c.inputs, args.ranks)})  # fmt: skip
    return rows


def _dry_run(args, cases, claimed, scheduler) -> int:
    from ..campaign import makespan

    rows = _estimates(args, cases, claimed)
    todo = [r for r in rows if r["state"] not in ("done", "clogged", "damaged")]  # damaged: kept
    total_ps = sum(r["particle_steps"] for r in todo)
    walls = [r["wall_s"] for r in todo]
    total_wall = sum(walls) if all(w is not None for w in walls) else None
    span = makespan(walls, scheduler.workers)
    if args.json:
        print_json({"cases": rows, "particle_steps": total_ps, "wall_s": total_wall,
                    "ranks": args.ranks, "scheduler": scheduler.text,
                    "workers": scheduler.workers, "campaign_wall_s": span})  # fmt: skip
        return 0
    n = f"{len(cases)} case{'' if len(cases) == 1 else 's'}"
    print(f"campaign: {n} in {args.out}, {args.ranks} rank(s) each")
    for r in rows:
        wall = "?" if r["wall_s"] is None else f"{r['wall_s'] / 60:.1f} min"
        print(f"  {r['case']:<32} {r['state']:<8} {r['particle_steps']:.3g} particle-steps  "
              f"{wall}  {r['memory_mb']:.0f} MB")  # fmt: skip
    damaged = sum(r["state"] == "damaged" for r in rows)
    done = len(rows) - len(todo) - damaged
    wall = "unknown" if total_wall is None else f"{total_wall / 3600:.2f} h"
    cases = f"{len(todo)} case{'' if len(todo) == 1 else 's'}"
    kept = f", {damaged} damaged (kept as they are, not rerun)" if damaged else ""
    failed = sum(r["state"] == "failed" for r in rows)
    kept += f", {failed} failed before (run again)" if failed else ""
    print(f"to run: {cases} ({done} finished{kept}), {total_ps:.3g} particle-steps, {wall}")
    if scheduler.kind != "serial" and span is not None:
        print(_span_line(scheduler, span))
    for b in sorted({r["basis"] for r in todo}):
        print(f"  estimate: {b}")
    return 0


def _span_line(scheduler, span: float) -> str:
    """The campaign's wall time on the scheduler's workers (a running scheduler's are not
    known before it is asked: the line says per how many it is)."""
    n = scheduler.workers
    who = {"local": f"{n} local worker{'s' if n > 1 else ''}",
           "tcp": "1 worker of the scheduler (divide by its workers)",
           "slurm": f"{n} batch job(s), one worker each",
           "pbs": f"{n} batch job(s), one worker each"}[scheduler.kind]  # fmt: skip
    return f"on {who}: about {span / 3600:.2f} h of wall time"


def _report(args, summary, d: Path) -> int:
    if args.json:
        print_json(summary)
        return unfinished(summary)
    for r in summary["cases"]:
        W = "-" if r["W"] is None else f"{r['W']:.4g} +- {r['W_err']:.2g} kg/s"
        if r["status"] == "clogged":
            at = f"at t = {r['clogged_at']:.3g} s"
            W = f"{W} before it clogged {at}" if r["W"] is not None else f"- (no rate: {at})"
        print(f"{r['case']:<32} {r['status']:<8} W = {W}")
        if r["problem"]:
            print(f"  {r['problem']}")
    for g in summary["groups"]:
        _print_group(g)
    for f in summary.get("beverloo", []):
        _print_fit(f)
    print(f"wrote {d / 'campaign.csv'} and {d / 'campaign.json'}")
    return unfinished(summary)


def _print_group(g: dict) -> None:
    """A parameter set's seeds: their mean W, and how many clogged."""
    clogged = f", {g['clogged']} clogged" if g.get("clogged") else ""
    if g["W"] is None and not clogged:
        return
    W = "no rate" if g["W"] is None else f"W = {g['W']:.4g}"
    spread = "" if g.get("W_spread") is None else f" (spread {g['W_spread']:.2g})"
    print(
        f"{g['geometry']} N={g['particles']} mu={g['mu']:g} wall={g['wall']}: "
        f"{g['finished']}/{g['seeds']} seeds with a rate{clogged}, {W}{spread}"
    )


def _print_fit(f: dict) -> None:
    """A size sweep's Beverloo fit, and the runs left out of it (clogged, not finished)."""
    head = f"Beverloo fit, {f['geometry']} mu={f['mu']:g} wall={f['wall']}"
    if "C" not in f:
        print(f"{head}: {f['problem']}")
    else:
        sizes = ", ".join(f"{x:g}" for x in f["sizes"])
        chi2 = "" if f.get("chi2_dof") is None else f", chi2/dof {f['chi2_dof']:.2g}"
        print(f"{head}: C = {f['C']:.4g} +- {f['C_err']:.2g}, k = {f['k']:.3g} +- "
              f"{f['k_err']:.2g} (correlation {f['correlation']:.2f}{chi2}; {f['runs']} runs "
              f"at D/d = {sizes})")  # fmt: skip
    clogged = f.get("clogged") or {}
    if clogged:
        print("  not in the fit (clogged): " + ", ".join(
            f"{c} at t = {t:.3g} s" for c, t in clogged.items()))  # fmt: skip
    other = [c for c in f.get("left_out", []) if c not in clogged]
    if other:
        print(f"  not in the fit (not finished): {', '.join(other)}")


def unfinished(summary) -> int:
    """0 when every case of the summary is done or clogged (a result); otherwise a
    one-line error, exit status 3 (a failed case is a solve that failed; the summary was
    written and printed first)."""
    from ..dem.campaign import FINISHED
    from ..errors import SolverError

    rows = summary["cases"]
    left = [r for r in rows if r["status"] not in FINISHED]
    if left:
        first = left[0]
        raise SolverError(
            f"{len(left)} of {len(rows)} cases did not finish ({first['case']}: "
            f"{first['status']}{'' if len(left) == 1 else ', ...'}); campaign.csv says why "
            "(the same command runs a failed case again)"
        )
    return 0


def fields(args) -> int:
    from ..dem import load
    from ..dem.plots import fields_figure
    from ..dem.result import incomplete_note

    if args.outlet and args.quantities is not None:
        raise InputError("--quantities chooses field maps; --outlet draws the outlet's profiles "
                         "instead: give one of the two")  # fmt: skip
    target = figure_target(args.out)
    names = [q.strip() for q in (args.quantities or "speed,phi,p,K,A_rr,Z").split(",")]
    res = load(args.dir)
    if args.outlet:
        from ..dem.plots import outlet_figure

        fig = outlet_figure(res)
    else:
        fig = fields_figure(res, names)
    save_figure_to(fig, target)
    if not res.complete:
        print(f"{incomplete_note(res)}: the maps are of the part that ran")
    print(f"wrote {target.path}")
    return 0


def figure_target(out: str):
    """A figure file to write, claimed (:func:`hopperflow.store.claim_file`): its format
    checked, its directory writable (created, with its parents, only when the figure is
    written), a file of that name there only if hopperflow drew it."""
    from ..dem.reference import refuse_as_output
    from ..plotting import FORMATS
    from ..store import claim_file

    refuse_as_output(out)
    suffix = out.rsplit(".", 1)[-1].lower() if "." in Path(out).name else ""
    if suffix not in FORMATS:
        raise InputError(
            f"--out {out!r}: give a file ending in " + ", ".join("." + f for f in FORMATS)
        )
    return claim_file(out, "dem-figure", what="figure", parents=True)


def save_figure_to(fig, target) -> None:
    from ..plotting import save_figure_file

    save_figure_file(fig, target)


def _drain_summary(name: str) -> dict:
    """One silo drain of the stored set: its inputs and how it emptied."""
    from ..dem import load
    from ..dem import reference as R

    res = load(R.PREFIX + name)
    p, d = res.inputs, res.drain
    return {
        "name": name, "geometry": p.geometry, "particles": p.particles, "mu": p.mu,
        "wall_friction": p.mu_wall, "bin": p.bin, "bin_height": p.bin_height,
        "fill_mass": d["fill_mass"], "time_to_empty": d["time_to_empty"],
        "command": R.silo_index()["runs"].get(name, {}).get("command"),
    }  # fmt: skip


def reference(args) -> int:
    from ..dem import reference as R
    from ..dem.result import reference_summary

    rows = [reference_summary(n) for n in R.names()]
    drains = [_drain_summary(n) for n in R.silo_names()]
    if args.json:
        print_json({"runs": rows, "campaigns": R.index().get("campaigns", []),
                    "silo_drains": drains})  # fmt: skip
        return 0
    if not rows and not drains:
        print("no reference runs are installed")
        return 0
    for r in rows:
        kz = "" if r["Kz_bulk"] is None else f", Kz = {r['Kz_bulk']:.3f}"
        r1 = "-" if r["r1_hat"] is None else f"{r['r1_hat']:.2f}"
        depth = r["periodic_depth"]  # a wedge's rate is over its periodic depth, as dem run says
        unit = "kg/s" + ("" if depth is None else f" over the {depth:g} m periodic depth")
        print(
            f"reference:{r['name']}: {r['geometry']} N = {r['particles']}, mu = {r['mu']:g}, "
            f"wall {r['wall_friction']:g}, seed {r['seed']}: W = {r['W']:.4g} +- "
            f"{r['W_err']:.2g} {unit}, C = {r['C']:.4f} (k = 1.5), {r['C_no_annulus']:.4f} "
            f"(k = 0), r1/r0 = {r1}, phi = {r['phi_bulk']:.3f}{kz}"
        )
    for r in drains:
        print(
            f"reference:{r['name']}: silo drain, {r['geometry']} N = {r['particles']}, "
            f"mu = {r['mu']:g}, wall {r['wall_friction']:g}: {r['fill_mass']:.4g} kg "
            f"emptied in {r['time_to_empty']:.3g} s"
        )
    return 0
