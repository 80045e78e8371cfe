"""Every hopper theory on one hopper: W and Beverloo's C side by side.

For one :class:`~hopperflow.domain.Hopper` and one :class:`~hopperflow.domain.Material`,
:func:`compare` runs down the table :data:`hopperflow.theories.THEORIES`, evaluates each
theory that applies and reduces its rate to Beverloo's coefficient with the same bulk
density its W used,

.. math::  C = \\frac{W}{\\rho_b\\sqrt g\\,(D_o - k d)^{5/2}}\\ \\text{(cone)},\\qquad
           C = \\frac{W}{\\rho_b\\sqrt g\\,L\\,(B - k d)^{3/2}}\\ \\text{(wedge)},

``rho_b = phi rho_p`` and the documented ``k`` (1.5 by default). Theories that are not
available for the inputs are left out with the reason, never approximated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from . import evidence
from ._names import source
from ._text import column
from .domain import Hopper, Material
from .errors import InputError
from .theories import THEORIES, NotApplicable, Prediction, resolve


@dataclass(frozen=True)
class Comparison:
    """The predictions of every theory that applies (``theories``, by name, in the
    order of :data:`~hopperflow.theories.THEORIES`; DEM runs as ``dem``, ``dem-2``, ...),
    the reason for each that does not (``left_out``) and the resolved ``inputs``.

    Attributes
    ----------
    inputs : dict
        The resolved inputs and the case they make.
    theories : dict of str to Prediction
        The prediction of each theory that applies, by name.
    left_out : dict of str to str
        The reason of each theory that does not apply.
    hopper : Hopper or None
        The hopper compared (its defaults filled in).
    material : Material or None
        The material compared (its defaults filled in).
    dem_runs : dict
        The DEM runs behind the rows ``dem``, ``dem-2``, ... (not in :meth:`to_dict`).
    vs_dem : hopperflow.evidence.Match or None
        The stored DEM case each rate's ``vs_dem`` is measured against
        (:func:`hopperflow.evidence.match`; its ``group`` None, with the reason, where no
        case is close).
    """

    inputs: dict
    theories: dict[str, Prediction]
    left_out: dict[str, str] = field(default_factory=dict)
    hopper: Hopper | None = None
    material: Material | None = None
    #: The DEM runs behind the rows ``dem``, ``dem-2``, ... (not in :meth:`to_dict`).
    dem_runs: dict = field(default_factory=dict)
    vs_dem: object | None = None

    def to_dict(self) -> dict:
        return {
            "inputs": self.inputs,
            "theories": {k: evidence.theory_json(t) for k, t in self.theories.items()},
            "left_out": dict(self.left_out),
            "vs_dem": None if self.vs_dem is None else self.vs_dem.to_dict(),
        }


def compare(
    hopper: Hopper,
    material: Material,
    *,
    continuum: bool = False,
    grain_scale: bool = False,
    dem: Sequence | None = None,
    theories: Sequence[str] | None = None,
) -> Comparison:
    """W and C of every theory that applies, for one hopper and one material.

    A loop over :data:`hopperflow.theories.THEORIES`: each theory that applies is
    predicted; each that does not is left out with the reason, never approximated. The
    comparison fills in what the paper it starts from leaves open where the inputs do not
    give it: ``r1 = 10`` and the solids fraction ``phi_c(mu)`` (Sun & Sundaresan 2011).

    Parameters
    ----------
    hopper : Hopper
        Needs its outlet (and a wedge its slot length, W being in kg/s).
    material : Material
        Needs its particle diameter [m] (Beverloo's empty annulus, mu(I)'s ``d/r0``) and a
        density (``rho_b = phi rho_p``); the theories say what more they need.
    continuum : bool
        Add the 2-D finite-element solves of this hopper (the continuum extra on Python
        >= 3.12): ``continuum`` (mu(I)), ``continuum-nsd`` and ``continuum-no-nsd`` (the
        microstructural model at the particle friction, its fabric transported from an
        isotropic top); each left out with its reason when its solve does not converge.
    grain_scale : bool
        Add the 2-D mu(I) solves with a grain scale: ``continuum-ngf`` (the nonlocal
        fluidity, A = 0.48) and ``continuum-phi-i`` (the material's measured phi(I),
        ``material.phi_i``: a material set's), and ``continuum-nsd-mi`` (the
        microstructural model with mu(I)'s rate dependence at the material's constants).
    dem : sequence of DEMResult, optional
        DEM runs of this hopper and material (:func:`hopperflow.dem.load`), each a row.
    theories : sequence of str, optional
        The names to evaluate (default: all of the table).

    Examples
    --------
    >>> from hopperflow import Hopper, Material
    >>> c = compare(Hopper.cone(30.0, outlet_diameter=0.032),
    ...             Material(particle_diameter=0.004, particle_density=2500.0,
    ...                      particle_friction=0.3), theories=["nsd", "beverloo"])
    >>> round(c.theories["nsd"].C, 4), c.inputs["r1"]
    (2.6423, 10.0)
    """
    hopper, material = resolve(hopper, material)
    _check(hopper, material)
    names = list(THEORIES) if theories is None else list(theories)
    for n in names:
        if n not in THEORIES:
            raise InputError(f"unknown theory {n!r}; allowed: " + ", ".join(THEORIES))
    asked = {"continuum": continuum, "grain_scale": grain_scale}
    predictions, left_out, dem_runs = _evaluate(hopper, material, names, asked, dem)
    dem_runs = {k: v for k, v in dem_runs.items() if k in predictions}
    predictions = _bin_cautions(_funnel_cautions(predictions), hopper)
    predictions, vs_dem = evidence.attach(predictions, hopper, material)
    return Comparison(_inputs(hopper, material), predictions, left_out, hopper, material, dem_runs,
                      vs_dem)  # fmt: skip


def _evaluate(hopper, material, names, asked, dem):
    """Each named theory's prediction (a row a DEM run), or the reason it is left out;
    ``asked`` the opt-in rows asked for, by the input that asks for them."""
    predictions: dict[str, Prediction] = {}
    left_out: dict[str, str] = {}
    dem_runs: dict = {}
    for n in names:
        entry = THEORIES[n]
        asked_by = entry.asked_by or n
        if entry.opt_in and not asked.get(asked_by):
            left_out[n] = f"not asked for ({source(asked_by)}: {entry.opt_in})"
            continue
        runs = list(dem or ()) if "run" in entry.options else [None]
        for i, run in enumerate(runs or [None]):
            options = {"run": run} if "run" in entry.options else {}
            row = n if i == 0 else f"{n}-{i + 1}"
            if run is not None:
                dem_runs[row] = run
            why = entry.reason(hopper, material, **options)
            if why is None:
                try:
                    predictions[row] = entry.predict(hopper, material, **options)
                    continue
                except NotApplicable as exc:
                    why = str(exc)
            left_out[row] = why
    return predictions, left_out, dem_runs


#: The theories whose rate assumes the radial flow of a mass-flow hopper: the whole bulk
#: moving, sliding along the walls (the 2-D continuum computes its own flow, dead zones
#: included; the correlations and DEM assume no flow pattern).
RADIAL_FLOW = ("nsd", "no-nsd", "hgt", "hgt-delta", "rough-nsd", "rough-no-nsd", "mu-i")


def _funnel_cautions(predictions: dict) -> dict:
    """Where Jenike's check answers funnel flow, each radial-flow rate says that the flow
    it assumes may not form (a caution of its row)."""
    jenike = predictions.get("jenike")
    if jenike is None or jenike.values.get("flow_pattern") != "funnel":
        return predictions
    limit = jenike.values["mass_flow_limit_deg"]["exact"]
    text = (
        f"funnel flow by Jenike's check (alpha beyond the mass-flow limit {limit:.4g} deg): "
        "the radial flow this rate assumes may not form"
    )
    return {
        name: replace(p, cautions=(*p.cautions, text)) if name in RADIAL_FLOW else p
        for name, p in predictions.items()
    }


def _bin_cautions(predictions: dict, hopper: Hopper) -> dict:
    """A fill standing in a silo's bin: the radial-flow rates take the top where the
    hopper's cone, extended, would meet it, free of stress (``hopperflow empty`` puts the
    bin's Janssen stress on the hopper's top instead)."""
    from .silo import fill_in_bin_note

    text = fill_in_bin_note(hopper)
    if text is None:
        return predictions
    return {n: replace(p, cautions=(*p.cautions, text)) if n in RADIAL_FLOW else p
            for n, p in predictions.items()}  # fmt: skip


def _check(hopper: Hopper, material: Material) -> None:
    """What every rate and C of a comparison needs."""
    if hopper.outlet is None:
        raise InputError(
            f"a comparison needs the outlet: give {source('outlet_diameter')} (a cone) or "
            f"{source('outlet_width')} (a wedge)"
        )
    if material.particle_diameter is None:
        raise InputError(
            f"a comparison needs the particle diameter ({source('particle_diameter')})"
        )
    if material.bulk_density is None:
        have = material.particle_density is not None or material.bulk_density is not None
        raise InputError(
            "a comparison needs the bulk density: give "
            + (
                f"{source('solids_fraction')}, or {source('particle_friction')} for phi_c(mu)"
                if have
                else f"{source('particle_density')} or {source('bulk_density')}"
            )
        )
    if hopper.geometry.per_length and hopper.slot_length is None:
        raise InputError(f"a wedge needs its slot length ({source('slot_length')}) for W in kg/s")


def _inputs(hopper: Hopper, material: Material) -> dict:
    """The resolved inputs, under the keys of earlier versions, and the case they make."""
    from .case import to_case
    from .correlations import BETA_D_DEFAULT

    geo = hopper.geometry
    beta = material.stagnant_zone_angle_deg
    return {
        "mu": material.mu,
        "geometry": geo.name,
        "alpha_deg": geo.half_angle_deg,
        geo.outlet_option: hopper.outlet,
        "length": hopper.slot_length,
        "particle_diameter": material.particle_diameter,
        "density": material.particle_density,
        "phi": material.solids_fraction,
        "phi_source": material.solids_fraction_source,
        "bulk_density": material.bulk_density,
        "r1": hopper.r1,
        "r1_axis": hopper.r1_axis,
        "fill_height": hopper.fill_height,
        "r0": hopper.r0,
        "delta_deg": material.delta_deg,
        "beta_d_deg": BETA_D_DEFAULT if beta is None else beta,
        "k": material.beverloo_k,
        "g": hopper.g,
        "tan_phi_w": hopper.wall_friction,
        "case": to_case(hopper, material),
    }


def _cell(x, fmt) -> str:
    return "-" if x is None else format(x, fmt)


def format_text(cmp: Comparison) -> str:
    inp = cmp.inputs
    h = cmp.hopper
    vs = evidence.cells(cmp.theories)
    w = max([len("vs DEM"), *map(len, vs.values())])
    phi = _cell(inp["phi"], ".4f") + (f" ({inp['phi_source']})" if inp.get("phi_source") else "")
    lines = [
        f"mu = {_cell(inp['mu'], 'g')}, {h.describe()}, d = {inp['particle_diameter']:g} m, "
        f"rho_p = {_cell(inp['density'], 'g')} kg/m^3, phi = {phi}, "
        f"r1 = {h.r1:g} at the wall ({h.r1_axis:.4g} on the axis)",
        f"{'theory':<16}{'W [kg/s]':>14}{'C':>9}  {'vs DEM':<{w}}  assumptions",
    ]
    for name, t in cmp.theories.items():
        # a DEM row keeps every note: the last says where its free surface is beside the
        # r1 of the theories above it
        # (and every row its cautions: clogging, a correlation's fitted range)
        notes = t.all_notes if name.split("-")[0] == "dem" else t.all_notes[: 3 + len(t.cautions)]
        lines.append(f"{name:<16}{column(_cell(t.W, '.5g'), 14)}{column(_cell(t.C, '.4f'), 9)}  "
                     f"{vs[name]:<{w}}  " + "; ".join(notes))  # fmt: skip
    for name, why in cmp.left_out.items():
        lines.append(f"{name:<16}{'-':>14}{'-':>9}  {'-':<{w}}  left out: {why}")
    foot = evidence.footer(cmp.vs_dem, inp, cmp.theories)
    return "\n".join([*lines, foot] if foot else lines)


def C_against_mu(cmp: Comparison, mu_grid=None) -> dict[str, np.ndarray]:
    """C of each theory over mu in [0, 1] for the same hopper: the theories whose entry
    has a ``C_of_mu`` vary with mu (the microstructural models and their HGT, vectorised;
    the rough walls on a coarse grid); the others do not take mu and keep the value of the
    comparison (their C does not depend on the bulk density either). Theories without a
    rate and DEM runs (a point at one mu) are not curves."""
    mu = np.linspace(0.0, 1.0, 41) if mu_grid is None else np.asarray(mu_grid, dtype=float)
    out = {"mu": mu}
    for name, t in cmp.theories.items():
        entry = THEORIES.get(name)
        if entry is None or name == "dem" or t.C is None or entry.at_one_mu:
            continue
        if entry.C_of_mu is not None:
            out[name] = np.asarray(entry.C_of_mu(cmp.hopper, cmp.material, mu), dtype=float)
        else:
            out[name] = np.full(mu.shape, t.C)
    return out


def figure(curves: dict, mu_value: float, points=None, *, k=None, geometry=None, title=None):
    """C against mu for every theory (the styles of its table entry), the compared mu
    marked; ``points`` are measured ``{label: (mu, C, C_err)}`` (DEM runs), with error
    bars. Every C is in one Beverloo form, ``k`` (named in the axis label and the legend's
    title when given; ``geometry`` a cone or wedge for the form's size term); ``title``
    heads the legend."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    from .plotting import FIGURE_WIDTH, STYLE

    with rc_context(STYLE):
        fig = Figure(figsize=(FIGURE_WIDTH, 3.1), layout="constrained")
        ax = fig.subplots()
        for name, C in curves.items():
            if name == "mu":
                continue
            entry = THEORIES.get(name)
            style = entry.style if entry else {"color": "0.4", "linestyle": "-", "label": name}
            ax.plot(curves["mu"], C, **style)
        for label, (m, C, err) in (points or {}).items():
            ax.errorbar([m], [C], yerr=[err], fmt="o", ms=3, color="black", capsize=1.5,
                        elinewidth=0.6, label=label, zorder=5)  # fmt: skip
        if mu_value is not None:
            ax.axvline(mu_value, color="0.7", linewidth=0.6)
        ax.set_xlabel(r"particle friction coefficient $\mu$ [-]")
        ax.set_ylabel(beverloo_label(k, geometry))
        ax.set_xlim(-0.02, 1.0)
        ax.set_ylim(0, None)
        form = None if k is None else f"every C in Beverloo's form with k = {k:g}"
        legend_title = "\n".join(t for t in (title, form) if t) or None
        fig.legend(loc="outside upper center", ncol=2, title=legend_title,
                   title_fontsize="small")  # fmt: skip
    return fig


def beverloo_label(k=None, geometry=None) -> str:
    """The axis label of C in Beverloo's form with ``k`` (its size term a cone's or a
    wedge's), or the bare name where ``k`` is not given."""
    if k is None:
        return r"Beverloo coefficient $C$ [-]"
    per_length = geometry is not None and geometry.per_length
    size = r"L\,(B - k d)^{3/2}" if per_length else r"(D_o - k d)^{5/2}"
    return rf"$C = W/(\rho_b\sqrt{{g}}\,{size})$, $k = {k:g}$ [-]"


#: A DEM run is drawn on the curves only within this relative distance of their r1.
R1_MATCH = 0.05


def dem_points(cmp: Comparison) -> tuple[dict, list[str]]:
    """``({label: (mu, C, C_err)}, notes)``: the DEM runs that the curves of ``cmp`` are
    for (their r1 within :data:`R1_MATCH`, the same wall friction: the hopper's, smooth
    where it gives none; the material is the compared one, checked with the rows), and
    one note for each run left off the curves, saying why."""
    h = cmp.hopper
    wall = 0.0 if h is None or h.wall_friction is None else float(h.wall_friction)
    r1 = cmp.inputs.get("r1")
    points, notes = {}, []
    for name, run in cmp.dem_runs.items():
        t = cmp.theories[name]
        label = f"{name.upper()} (N = {run.inputs.particles}, r1 = {_r1_text(run)})"
        if run.r1_hat is None or r1 is None or abs(run.r1_hat - r1) > R1_MATCH * r1:
            notes.append(
                f"{name.upper()} not drawn: its free surface r1/r0 = {_r1_text(run)}, the "
                f"curves' r1 = {r1:g} (`hopperflow dem compare` draws a run beside models at "
                "its own r1)"
            )
        elif abs(run.inputs.mu_wall - wall) > 1e-9 * max(1.0, wall):
            notes.append(f"{name.upper()} not drawn: its walls have tan φw = "
                         f"{run.inputs.mu_wall:g}, the curves' {wall:g}")  # fmt: skip
        else:
            points[label] = (run.inputs.mu, t.C, t.C_err)
    return points, notes


def _r1_text(run) -> str:
    return "not measured" if run.r1_hat is None else f"{run.r1_hat:.3g}"


def caption(cmp: Comparison, notes=()) -> str:
    """What the C-against-mu figure shows: mu, the hopper, tan phi_w, r1, the models and
    the Beverloo form, and the DEM runs left off it."""
    inp, h = cmp.inputs, cmp.hopper
    wall = "smooth walls" if not inp.get("tan_phi_w") else f"tan φw = {inp['tan_phi_w']:g}"
    models = ", ".join(n for n in cmp.theories if n.split("-")[0] != "dem" and
                       cmp.theories[n].C is not None)  # fmt: skip
    text = (
        f"Beverloo coefficient against the particle friction for the {h.describe()}; "
        f"μ = {_cell(inp['mu'], 'g')} marked; {wall} (the radial models smooth-walled, the "
        f"rough-wall models at the hopper's tan φw); r1 = {_cell(inp['r1'], 'g')} at the "
        f"wall; models: {models}; every C (theories and DEM) in Beverloo's form with "
        f"k = {inp['k']:g}."
    )
    return " ".join([text, *notes])


#: The kind of output directory ``compare --out`` writes (:mod:`hopperflow.store`).
REPORT_KIND = "comparison"


def claim_report(out):
    """Check ``compare --out DIR`` before any work (:func:`hopperflow.store.claim`)."""
    from . import store

    return out if isinstance(out, store.Claim) else store.claim(out, REPORT_KIND)


def write_report(cmp: Comparison, out, formats=("png", "pdf")) -> list:
    """The C-against-mu figure, ``compare.md`` and a self-contained ``compare.html`` in
    ``out`` (a path or a :func:`claim_report`), built in staging and installed whole."""
    from . import store

    claimed = claim_report(out)
    with store.building(claimed) as tmp:
        names = [p.name for p in _report_files(cmp, tmp, formats)]
    return [claimed.path / n for n in names]


def _report_files(cmp: Comparison, out, formats) -> list:
    import base64
    import html

    from .plotting import save_figure
    from .store import write_text_atomic
    from .validation.report import _CSS, _png_bytes

    curves = C_against_mu(cmp)
    points, notes = dem_points(cmp)
    for name, t in cmp.theories.items():  # the solves at the compared mu alone
        if name in THEORIES and THEORIES[name].at_one_mu and t.C is not None:
            points[THEORIES[name].label] = (cmp.inputs["mu"], t.C, 0.0)
    text = caption(cmp, notes)
    inp = cmp.inputs
    tpw = inp.get("tan_phi_w") or 0.0
    smooth = " (smooth)" if tpw == 0 else ""
    title = (f"μ = {_cell(inp['mu'], 'g')}, {cmp.hopper.geometry.describe()}, "
             f"tan φw = {tpw:g}{smooth}, r1 = {_cell(inp['r1'], 'g')} at the wall")  # fmt: skip
    fig = figure(curves, inp["mu"], points, k=inp["k"], geometry=cmp.hopper.geometry,
                 title=title)  # fmt: skip
    paths = save_figure(fig, out / "compare_C", formats)
    head = ("theory", "W [kg/s]", "C", "vs DEM", "assumptions")
    vs = evidence.cells(cmp.theories)
    rows = [(n, _cell(t.W, ".5g"), _c_cell(t), vs[n], "; ".join(t.all_notes))
            for n, t in cmp.theories.items()]  # fmt: skip
    rows += [(n, "-", "-", "-", "left out: " + why) for n, why in cmp.left_out.items()]
    foot = evidence.footer(cmp.vs_dem, inp, cmp.theories)
    inputs = ", ".join(f"{k} = {v}" for k, v in cmp.inputs.items() if v is not None and k != "case")
    md = ["# hopperflow comparison", "", inputs, "", "| " + " | ".join(head) + " |"]
    md += ["|" + "---|" * len(head)]
    md += ["| " + " | ".join(x.replace("|", "\\|") for x in r) + " |" for r in rows]
    md += ["", foot, "", "![C against mu](compare_C.png)", "", text, ""]
    paths.append(write_text_atomic(out / "compare.md", "\n".join(md) + "\n"))
    e = html.escape
    page = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8"><title>hopperflow comparison</title>',
        f"<style>{_CSS}</style></head><body><h1>hopperflow comparison</h1>",
        f"<p>{e(inputs)}</p>",
        '<table id="theories"><thead><tr>' + "".join(f"<th>{h}</th>" for h in head),
        "</tr></thead><tbody>",
    ]
    page += ["<tr>" + "".join(f"<td>{e(x)}</td>" for x in r) + "</tr>" for r in rows]
    data = base64.b64encode(_png_bytes(fig)).decode("ascii")
    page += [
        f"</tbody></table><p>{e(foot)}</p>",
        f'<figure><img alt="C against mu" src="data:image/png;base64,{data}">',
        f"<figcaption>{e(text)}</figcaption>",
        "</figure></body></html>",
        "",
    ]
    paths.append(write_text_atomic(out / "compare.html", "\n".join(page)))
    return paths


def _c_cell(t) -> str:
    """C, with its error where the row has one (a DEM run's standard error, a continuum
    solve's measured numerical error)."""
    if t.C is None or t.C_err is None:
        return _cell(t.C, ".4f")
    return f"{t.C:.4f} ± {t.C_err:.2g}"


__all__ = ["THEORIES", "Comparison", "caption", "compare", "dem_points", "format_text"]
