"""``hopperflow continuum``: the 2-D steady hopper on FEniCSx (the continuum extra), with mu(I)
or the microstructural model (``--model nsd|no-nsd --mu``)."""

from __future__ import annotations

import dataclasses
import sys

from ..continuum.inputs import A_GLASS_BEADS, FLUIDITY_LAWS, FLUIDITY_OUTLETS
from ..errors import InputError
from ..materials.mu_i import JOP_2006_GLASS_BEADS
from . import _options
from ._common import add_params_option, number, params_of, print_json

HELP = (
    "the 2-D continuum hopper: steady mu(I) or microstructural-model discharge on FEniCSx "
    "(Python >= 3.12 extra)"
)
MODELS = ("mu-i", "nsd", "no-nsd")
#: ``--dilatancy`` without a value: the material set's own delta_phi (not a string:
#: argparse would convert one with the option's type).
FROM_SET = ("the material set's",)


def add_parser(sub) -> None:
    p = sub.add_parser("continuum", help=HELP, description=HELP + ".")
    _options.add_case(p)
    _options.add(
        p, "--geometry", "--alpha", "--outlet-diameter", "--outlet-width", "--fill-height",
        "--r1", "--particle-diameter", "--particle-density", "--solids-fraction",
        "--wall-friction", "--phi-w", "--g", "--mu", "--material", *_options.SILO, "--delta",
        help={
            "--delta": "effective angle of internal friction [deg]: Janssen's K = 1 - sin "
            "delta (Jaky) in a silo's bin",
            "--fill-height": "the material's (and the walls') top above the outlet [m]",
            "--r1": "or where that top meets the walls, over the arch radius r0",
            "--particle-density": "grain density [kg/m^3] (default 2500)",
            "--solids-fraction": "solids fraction (default: the --material set's phi_max, "
            "else 0.6)",
            "--material": "a material set for the mu(I) rheology, packaged (`hopperflow "
            "materials`) or a .toml file: its mu(I) constants (default the glass beads of Jop "
            "et al. 2006), and its phi_max as the solids fraction where none is given",
            "--wall-friction": "Coulomb wall friction tan(phi_w) (default: none, no-slip walls)",
            "--mu": "particle friction coefficient of the microstructural model (required "
            "with nsd and no-nsd; fits valid on [0, 1])",
        },
    )  # fmt: skip
    p.add_argument(
        "--wall", default=None, metavar="{no-slip,coulomb}",
        help="wall (default: coulomb with a wall friction, else no-slip)",
    )  # fmt: skip
    p.add_argument(
        "--surcharge",
        type=number,
        default=None,
        help="top normal stress [Pa] (default 0; with the fill in a silo's bin, Janssen's "
        "vertical stress at the hopper's top, which this replaces)",
    )
    p.add_argument(
        "--janssen-k",
        type=number,
        default=None,
        metavar="K",
        help="Janssen's stress ratio in a silo's bin (default Jaky's 1 - sin delta)",
    )
    p.add_argument(
        "--mesh-size",
        type=number,
        default=None,
        help="element size at the outlet [m] (default: the outlet's half-width / 24 for "
        "mu(I), / 16 for nsd and no-nsd)",
    )
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write result, fields, figures")  # fmt: skip
    p.add_argument("--no-fields", action="store_true", help="with --out: no ParaView fields")
    p.add_argument(
        "--force",
        action="store_true",
        help="with --out: replace a solve of other inputs that DIR holds",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    _add_model_options(p)
    p.set_defaults(run=run, references=references, spellings=SPELLINGS)


def _add_model_options(p) -> None:
    p.add_argument(
        "--model",
        default="mu-i",
        metavar="{" + ",".join(MODELS) + "}",
        help="rheology: mu(I) (default), or the microstructural model with (nsd) or "
        "without (no-nsd) normal-stress differences",
    )
    add_params_option(p)
    p.add_argument(
        "--rate-dependence",
        action="store_true",
        help="with nsd or no-nsd: the model's friction gains mu(I)'s rate-dependent part "
        "(mu_2 - mu_s) I/(I0 + I), at the --material set's mu(I) constants (default the "
        "glass beads of Jop et al. 2006), so that it meets the outlet's large I",
    )
    _add_nonlocal_options(p)
    _add_dilatancy_options(p)
    p.add_argument(
        "--mesh-study",
        default=None,
        metavar="FACTORS",
        help="coarsening factors at which the solve is repeated to report W's mesh "
        "dependence and its error, e.g. 2 or 1.5,2.25, or none (default: 1.5,2.25, every "
        "model; those of them that still resolve the outlet)",
    )
    _options.add_dem_runs(
        p, "DEM run directories (dem run) of the same hopper, drawn beside the profiles"
    )


def _add_nonlocal_options(p) -> None:
    """``--nonlocal [A]``, ``--xi-max``, ``--fluidity-outlet``, ``--fluidity-law``: mu(I)
    with the nonlocal granular fluidity."""
    p.add_argument(
        "--nonlocal",
        dest="nonlocal_amplitude",
        type=number,
        nargs="?",
        const=A_GLASS_BEADS,
        default=None,
        metavar="A",
        help="mu(I) with the nonlocal granular fluidity of Kamrin & Koval (2012) and "
        "Henann & Kamrin (2013), amplitude A (default with the flag: "
        f"{A_GLASS_BEADS:g}, their glass beads); its local law mu = mu_s + b I, "
        "b = (mu_2 - mu_s)/I0, unless --fluidity-law jop",
    )
    p.add_argument(
        "--xi-max",
        type=number,
        default=None,
        metavar="M",
        help="with --nonlocal: the cap on its cooperativity length [m] (default the "
        "hopper's width at the top)",
    )
    p.add_argument(
        "--fluidity-outlet",
        default=None,
        metavar="{" + ",".join(FLUIDITY_OUTLETS) + "}",
        help="with --nonlocal: the fluidity on the outlet, its local value (default) or no flux",
    )
    p.add_argument(
        "--fluidity-law",
        default=None,
        metavar="{" + ",".join(FLUIDITY_LAWS) + "}",
        help="with --nonlocal: its local law, Henann & Kamrin's linear mu = mu_s + b I "
        "(default) or the material's Jop mu(I) itself",
    )


def _add_dilatancy_options(p) -> None:
    """``--dilatancy [DPHI]`` and ``--phi-min``: mu(I) with phi(I)."""
    p.add_argument(
        "--dilatancy",
        dest="delta_phi",
        type=number,
        nargs="?",
        const=FROM_SET,
        default=None,
        metavar="DPHI",
        help="mu(I) with dilatancy phi(I) = phi - DPHI I in the mass and momentum balances "
        "(default with the flag: the --material set's measured delta_phi); phi the "
        "solids fraction at rest (the set's phi_max by default)",
    )
    p.add_argument(
        "--phi-min",
        type=number,
        default=None,
        metavar="PHI",
        help="with --dilatancy: the floor on phi(I) where p -> 0 (default half the solids "
        "fraction at rest)",
    )


def references(args) -> list[str]:
    refs = ["jop_2006", "staron_2012", "barker_2015", "dolfinx_2023"]
    if getattr(args, "nonlocal_amplitude", None) is not None:
        refs = [*refs[:1], "kamrin_koval_2012", "henann_kamrin_2013", *refs[1:]]
    if getattr(args, "delta_phi", None) is not None:
        refs = [*refs[:1], "da_cruz_2005", "barker_2017", *refs[1:]]
    if getattr(args, "model", "mu-i") != "mu-i":
        rate = ["jop_2006", "chialvo_2012"] if getattr(args, "rate_dependence", False) else []
        refs = ["sun_sundaresan_2011", "sun_sundaresan_2012", *rate, *refs[1:]]
    return refs


def _mesh_study(text):
    if text is None:
        return None
    if text.strip().lower() == "none":
        return ()
    try:
        factors = tuple(float(x) for x in text.split(","))
    except ValueError:
        factors = None
    if (
        factors is None
        or any(not (1 < f <= 8) for f in factors)
        or len(set(factors)) < len(factors)
    ):
        raise InputError(
            f"--mesh-study {text!r}: give distinct coarsening factors in (1, 8] like 1.5 or "
            "1.5,2.25, or none"
        )
    return factors


def _model_inputs(args, material) -> dict:
    """The model's own options, refused where the model does not take them (the particle
    friction of the microstructural model from --mu or the case file's material)."""
    model = args.model
    if model not in MODELS:
        raise InputError(f"unknown model {model!r}; allowed: " + ", ".join(MODELS))
    if model == "mu-i":
        if args.rate_dependence:
            raise InputError(
                "--rate-dependence belongs to the microstructural model (--model nsd or "
                "no-nsd): mu(I) is rate-dependent already"
            )
        for flag, value in (("--mu", args.mu), ("--params", args.params)):
            if value is not None:
                raise InputError(
                    f"{flag} belongs to the microstructural model (--model nsd or no-nsd); "
                    "mu(I), the default model, takes its own constants"
                )
        return {
            "mesh_study": _mesh_study(args.mesh_study),
            "nonlocal_amplitude": args.nonlocal_amplitude,
            "xi_max": args.xi_max,
            "fluidity_outlet": args.fluidity_outlet,
            "fluidity_law": args.fluidity_law,
            "delta_phi": _delta_phi(args),
            "phi_min": args.phi_min,
        }
    _refuse_mu_i_variants(args, model)
    if material.particle_friction is None:
        raise InputError(f"--model {model} needs --mu, the particle friction coefficient")
    rate = {"rate_dependence": True} if args.rate_dependence else {}  # at the set's mu(I)
    if rate:
        _warn_other_grains(getattr(args, "material", None), material.particle_friction)
    if not rate and material.mu_i != JOP_2006_GLASS_BEADS:  # a set's, which it would drop
        raise InputError(
            f"mu(I) constants ({material.mu_i.name}: --material, or the case file's "
            "[material.mu_i] or mu_i_set) are inputs of the mu(I) rheology; "
            f"the {model} model takes the particle friction (--mu) and --params: leave "
            "them out, solve with --model mu-i, or give --rate-dependence (its rate "
            "dependence takes them)"
        )
    return {
        "model": model,
        "mu": material.particle_friction,
        "params": params_of(args),
        "mesh_study": _mesh_study(args.mesh_study),
        **rate,
    }


def _refuse_mu_i_variants(args, model: str) -> None:
    """mu(I)'s dilatancy and nonlocal fluidity, refused for the microstructural model."""
    for flag, dest in (("--dilatancy", "delta_phi"), ("--phi-min", "phi_min")):
        if getattr(args, dest) is not None:
            raise InputError(
                f"{flag} belongs to the dilatancy of mu(I) (--model mu-i); the {model} "
                "model's solids fraction is its own state variable"
            )
    for flag, dest in (("--nonlocal", "nonlocal_amplitude"), ("--xi-max", "xi_max"),
                       ("--fluidity-outlet", "fluidity_outlet"),
                       ("--fluidity-law", "fluidity_law")):  # fmt: skip
        if getattr(args, dest) is not None:
            raise InputError(
                f"{flag} belongs to the nonlocal fluidity of mu(I) (--model mu-i); it is "
                f"not solved with the {model} model (with or without --rate-dependence)"
            )


def _warn_other_grains(name, mu: float) -> None:
    """A warning where ``--material``'s mu(I) was measured on grains of another particle
    friction than the model's ``--mu`` (the rate dependence would mix two materials)."""
    import warnings

    from ..continuum.inputs import other_grains
    from ..errors import PlausibilityWarning

    said = other_grains(name, mu)
    if said is not None:
        warnings.warn(PlausibilityWarning("--rate-dependence: " + said), stacklevel=2)


def _delta_phi(args):
    """``--dilatancy``'s slope: given, or the material set's measured one (``--material``,
    or the case file's ``mu_i_set``)."""
    if args.delta_phi is not FROM_SET:
        return args.delta_phi
    from ..materials.sets import load

    spec = args.material
    if spec is None and getattr(args, "case", None):
        from ..case import read_case

        spec = read_case(args.case).tables.get("material", {}).get("mu_i_set")
    if spec is None:
        raise InputError(
            "--dilatancy without a value takes the material set's measured phi(I): give "
            "--material (e.g. dem-hertz-mu0.3), or the slope itself, --dilatancy 0.14"
        )
    phi_i = load(spec).phi_i
    if phi_i is None:
        raise InputError(
            f"material set {spec!r} has no measured phi(I) ([phi_i]); give the slope "
            "itself, --dilatancy DPHI"
        )
    return phi_i.delta_phi


#: How the inputs' messages name the nonlocal fluidity's and the dilatancy's options.
SPELLINGS = {"nonlocal_amplitude": "--nonlocal", "xi_max": "--xi-max",
             "fluidity_outlet": "--fluidity-outlet", "fluidity_law": "--fluidity-law",
             "delta_phi": "--dilatancy", "phi_min": "--phi-min", "mesh_size": "--mesh-size",
             "surcharge": "--surcharge"}  # fmt: skip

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
    in_bin = hopper.bin is not None and hopper.fill_height > hopper.transition_height
    if args.janssen_k is not None and not in_bin:
        raise InputError("--janssen-k applies with the fill in a silo's bin (Janssen's stress)")
    section = hopper.replace(fill_height=hopper.transition_height) if in_bin else hopper
    inputs = ContinuumInputs.from_domain(
        section, material, **numerics, **_model_inputs(args, material)
    )
    if in_bin and "surcharge" not in numerics:
        inputs = dataclasses.replace(
            inputs, surcharge=_janssen_at_transition(hopper, material, inputs, args.janssen_k)
        )
    return inputs, hopper, material, numerics


def _janssen_at_transition(hopper, material, inputs, K) -> float:
    """Janssen's vertical stress [Pa] at the hopper's top under the fill in the bin (the
    solve's bulk density; K given or Jaky's), refused in one line where not known."""
    from ..stress_field.janssen import jaky_K, janssen

    why = "the fill stands in the bin: the hopper section's top carries Janssen's stress"
    if hopper.wall_friction is None:
        raise InputError(f"{why}, which needs the wall friction (--wall-friction), or give "
                         "--surcharge")  # fmt: skip
    if K is None and material.delta_deg is None:
        raise InputError(f"{why}, which needs --delta (Jaky's K) or --janssen-k, or give "
                         "--surcharge")  # fmt: skip
    K = jaky_K(material.delta_deg) if K is None else K
    depth = hopper.fill_height - hopper.transition_height
    s = janssen(depth, inputs.rho_b, hopper.bin, hopper.wall_friction, K,
                hopper.geometry.axisymmetric, hopper.g)  # fmt: skip
    return float(s.vertical)


def silo_note(hopper, inputs, numerics) -> str | None:
    """What the solve took of a silo's bin (None without a bin)."""
    if hopper.bin is None:
        return None
    top = hopper.transition_height
    if hopper.fill_height <= top:
        return (
            f"the fill stands in the hopper section (its top at {top:.4g} m): the bin plays no part"
        )
    where = (
        "the --surcharge given"
        if "surcharge" in numerics
        else "Janssen's vertical stress at the transition"
    )
    return (
        f"the fill's surface at {hopper.fill_height:.4g} m stands in the bin: solved the hopper "
        f"section (up to its top at {top:.4g} m) with {where}, {inputs.surcharge:.4g} Pa, as its "
        "top's normal stress (the bin's own flow not solved)"
    )


def dem_runs(args, inputs) -> tuple:
    """The DEM runs of ``--dem``, read (and checked) before any work, of this hopper."""
    if not args.dem:
        return ()
    from ..dem import load

    given = _options.dem_runs(args.dem)
    runs = tuple(load(d) for d in given)
    for d, run in zip(given, runs, strict=True):
        if not run.complete:
            from ..dem.result import not_finished

            raise not_finished(run, f"--dem {d!r}")
    for d, run in zip(given, runs, strict=True):
        p = run.inputs
        mine = {"geometry": inputs.geometry, "half-angle": inputs.alpha_deg,
                "outlet": inputs.outlet, "d": inputs.particle_diameter}  # fmt: skip
        theirs = {"geometry": p.geometry, "half-angle": p.alpha_deg, "outlet": p.outlet,
                  "d": p.particle_diameter}  # fmt: skip
        if inputs.model != "mu-i":
            mine["mu"], theirs["mu"] = inputs.mu, p.mu
        for key, a in mine.items():
            b = theirs[key]
            same = a == b if isinstance(a, str) else abs(float(a) - float(b)) <= 1e-9 * abs(a)
            if not same:
                raise InputError(
                    f"--dem {d!r} is a run of another hopper or material ({key} {b} against "
                    f"{a} here); give runs of this hopper"
                )
    return runs


STAGE_TEXT = {
    "stokes": lambda st: "Stokes guess",
    "friction": lambda st: f"friction, eps = {st.eps:g}",
    "transport": lambda st: f"fabric alone, eps = {st.eps:g}",
    "fabric": lambda st: f"fabric on, eps = {st.eps:g}",
    "eps": lambda st: f"eps = {st.eps:g}",
    "eta_min": lambda st: f"eta_min = {st.eta_min:g}",
    "mesh_study": lambda st: f"mesh study, {st.eps:g} h",
}


def _stage_line(st) -> None:
    if not sys.stderr.isatty():
        return
    state = f"C = {st.C:.5f}" if st.converged else "no convergence"
    print(
        f"continuum: {STAGE_TEXT[st.kind](st):<22} {state}  "
        f"({st.newton_iterations} Newton, {st.seconds:.2f} s)",
        file=sys.stderr,
    )


def run(args) -> int:
    from ..continuum._engine import modules
    from ..continuum.run import claim
    from ..continuum.run import run as solve_and_write

    inputs, hopper, material, numerics = inputs_of(args)
    runs = dem_runs(args, inputs)
    claimed = claim(args.out) if args.out is not None else None  # before any work
    if claimed is not None and claimed.holds is not None and not args.force:
        _refuse_other_inputs(claimed.path, inputs)
    modules()  # the missing extra or Python version is named before any work
    from ..continuum.solver import NotConverged

    MPI = modules()[4]
    try:
        res = solve_and_write(
            inputs, claimed, progress=_stage_line, fields=not args.no_fields, dem=runs
        )
    except NotConverged as exc:  # --json: the partial result on stdout, then the one line
        partial = getattr(exc, "result", None)
        if args.json and partial is not None and MPI.COMM_WORLD.rank == 0:
            _print_json(partial, hopper, material, numerics)
        raise
    if MPI.COMM_WORLD.rank != 0:
        return 0  # under mpiexec only rank 0 reports
    if args.json:
        _print_json(res, hopper, material, numerics)
        return 0
    _print_summary(res, args, hopper, material, numerics)
    return 0


def _refuse_other_inputs(path, inputs) -> None:
    """A directory holding a solve is updated only by a solve of the same inputs (what it
    holds is not replaced without ``--force``)."""
    from ..continuum.result import load

    try:
        held = load(path).inputs.to_dict()
    except InputError:
        held = None
    if held is None and (path / "result.json").exists():
        raise InputError(
            f"{str(path)!r} holds a damaged continuum result; give another --out, or "
            "--force to replace it"
        )
    if held is None:  # interrupted before a result was written: nothing to keep
        return
    mine = inputs.to_dict()
    # both dicts' keys: a variant's inputs (dilatancy, nonlocal) are left out of a plain
    # solve's dict, and a plain solve must not replace a variant's unasked
    diff = [k for k in {**held, **mine} if held.get(k) != mine.get(k)]
    variants = ("model", "rate_dependence", "nonlocal_amplitude", "delta_phi")
    diff.sort(key=lambda k: k not in variants)  # the switch a user flipped, named first
    if diff:
        raise InputError(
            f"{str(path)!r} holds a continuum solve of other inputs ({diff[0]} "
            f"{held.get(diff[0])!r} there, {mine.get(diff[0])!r} here); give another --out, or "
            "--force to replace it"
        )


def _print_json(res, hopper, material, numerics) -> None:
    from ..case import to_case

    data = res.to_json()
    data["inputs"]["case"] = to_case(hopper, material, {"continuum": numerics})
    data["inputs"]["phi_source"] = material.solids_fraction_source
    if hopper.bin is not None:
        data["inputs"]["silo"] = {
            "fill_height_m": hopper.fill_height,
            "transition_height_m": hopper.transition_height,
            "note": silo_note(hopper, res.inputs, numerics),
        }
    print_json(data)


def _nonlocal_line(P) -> str:
    """The summary's line of the nonlocal fluidity's inputs."""
    b = (P.mu_2 - P.mu_s) / P.I0
    law = "Jop's mu(I)" if P.fluidity_law == "jop" else f"mu = mu_s + b I with b = {b:.4g}"
    return (
        f"nonlocal fluidity (Henann & Kamrin 2013): A = {P.nonlocal_amplitude:g}, local "
        f"law {law}, xi = A d / sqrt|mu - mu_s| <= {P.xi_cap:.3g} m, fluidity on the "
        f"outlet: {P.fluidity_outlet}"
    )


def _print_summary(res, args, hopper, material, numerics) -> None:
    P = res.inputs
    unit = "kg/(s m)" if P.geometry == "wedge" else "kg/s"
    ex = res.eta_min_extrapolated
    model = "mu(I)" if P.model == "mu-i" else f"{P.model} (mu = {P.mu:g})"
    model += ", nonlocal" if P.nonlocal_amplitude is not None else ""
    model += ", dilatant" if P.delta_phi is not None else ""
    model += ", rate-dependent" if P.rate_dependence else ""
    h = P.hopper
    print(
        f"continuum {model}: {P.alpha_deg:g}-degree {P.geometry}, outlet {P.outlet:g} m, "
        f"fill height {P.height:g} m (its top meets the walls at r1 = {h.r1:.4g}, crosses the "
        f"axis at {h.r1_axis:.4g}), d = {P.particle_diameter:g} m, {P.wall} walls"
    )
    if P.model == "mu-i":
        print(f"mu(I) constants: {P.mu_i.describe()}")
    elif P.rate_dependence:
        print(f"rate dependence (mu_2 - mu_s) I/(I0 + I) of mu(I): {P.mu_i.describe()}")
    if P.nonlocal_amplitude is not None:
        print(_nonlocal_line(P))
    floor = [s["eta_min"] for s in res.stages if s["converged"] and s["eta_min"] is not None]
    floor = floor[-1] if floor else P.eta_min
    print(f"W = {res.W:.5g} {unit}, C = {res.C:.4f} at eta_min = {floor:g} ({res.status})")
    if ex.get("W") is not None:
        print(f"eta_min -> 0: W = {ex['W']:.5g} {unit}, C = {ex['C']:.4f} ({ex['method']})")
    from ..continuum.uncertainty import describe

    print(f"numerical error: {describe(res.uncertainty, res.C)}")
    mesh = (res.uncertainty or {}).get("mesh_study") or {}
    if mesh.get("C_richardson") is not None:
        print(f"mesh size -> 0 (Richardson, order {mesh['order']:.2g}): C = "
              f"{mesh['C_richardson']:.4f}")  # fmt: skip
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
    if res.rigid_fraction is not None:
        rf = res.rigid_fraction
        print(
            f"near-rigid (|D| < eps/2 = {rf['strain_rate_below_per_s']:.3g} 1/s, the fabric's "
            f"isotropic stand-in): {100 * rf['fraction']:.2f} % of the hopper"
        )
    for row in res.mesh_study:
        W = f"W = {row['W']:.5g} {unit}, C = {row['C']:.4f}" if row["W"] is not None else "no W"
        state = "" if row["converged"] else f" (not converged: {row.get('failure', 'its solve')})"
        print(f"mesh study: h = {row['mesh_size']:.3g} m, {row['dofs']} dofs: {W}{state}")
    phi = material.solids_fraction_source
    silo = [silo_note(hopper, P, numerics)] if hopper.bin is not None else []
    for n in [*silo, *res.notes, *([f"phi = {P.phi:g}, {phi}"] if phi else [])]:
        print(f"note: {n}")
    if args.out is not None:
        print(f"wrote {args.out}")
