"""Every hopper theory on one hopper: W and Beverloo's C side by side.

For one hopper (cone or wedge, half-angle, outlet) and one material (particle density,
friction coefficient, diameter), :func:`compare` evaluates each theory that applies
and reduces its rate to Beverloo's coefficient with the same bulk density its W used,

.. math::  C = \\frac{W}{\\rho_b\\sqrt g\\,(D_o - k d)^{5/2}}\\ \\text{(cone)},\\qquad
           C = \\frac{W}{\\rho_b\\sqrt g\\,L\\,(B - k d)^{3/2}}\\ \\text{(wedge)},

``rho_b = phi rho_p`` and the documented ``k`` (1.5 by default). Theories that are not
available for the inputs are left out with the reason, never approximated.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from . import _validate, correlations
from .discharge import BEVERLOO_K, G_STANDARD, discharge_rate, outlet_size
from .errors import InputError, SolverError, UnboundedFlowWarning
from .geometry import resolve as resolve_geometry
from .materials.mu_i import JOP_2006_GLASS_BEADS
from .materials.sun_sundaresan import sun_sundaresan_parameters
from .radial import MODELS, R1_DEFAULT, flow_rate
from .radial import mu_i as mu_i_model

#: The theories :func:`compare` knows, in the order they are reported.
THEORIES = (
    "nsd",
    "no-nsd",
    "hgt",
    "hgt-delta",
    "rough-nsd",
    "rough-no-nsd",
    "mu-i",
    "beverloo",
    "rose-tanaka",
    "brown-richards",
    "continuum",
    "continuum-nsd",
    "continuum-no-nsd",
    "dem",
)


#: Rows that depend on mu but are solved at the compared mu only: drawn as points.
POINT_ROWS = {
    "continuum-nsd": "2-D continuum, with NSD",
    "continuum-no-nsd": "2-D continuum, without NSD",
}


@dataclass(frozen=True)
class Theory:
    """One theory's rate: ``W`` [kg/s], ``C`` [-] and what it assumed."""

    W: float
    C: float
    notes: tuple[str, ...] = ()
    C_err: float | None = None  # a measurement's standard error (DEM)


@dataclass(frozen=True)
class Comparison:
    inputs: dict
    theories: dict[str, Theory]
    left_out: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "inputs": self.inputs,
            "theories": {
                k: {"W": t.W, "C": t.C, "notes": list(t.notes)}
                | ({} if t.C_err is None else {"C_err": t.C_err})
                for k, t in self.theories.items()
            },
            "left_out": dict(self.left_out),
        }


def _c_scale(bulk_density, size, particle_diameter, k, g, geometry):
    """``rho_b sqrt(g) (size - k d)^(m + 1/2)`` times the extent: C = W / this."""
    return (
        correlations.beverloo_core(
            bulk_density, size, particle_diameter, 1.0, k, g, geometry.m + 0.5, geometry.outlet_name
        )
        * geometry.extent
    )


def compare(
    mu,
    alpha_deg,
    particle_diameter,
    density,
    geometry="cone",
    outlet_diameter=None,
    outlet_width=None,
    length=None,
    phi=None,
    r1=R1_DEFAULT,
    delta_deg=None,
    beta_d_deg=correlations.BETA_D_DEFAULT,
    k=BEVERLOO_K,
    g=G_STANDARD,
    tan_phi_w=None,
    dem=None,
    continuum: bool = False,
) -> Comparison:
    """W and C of every theory that applies, for one hopper and one material.

    Parameters
    ----------
    mu : float
        Particle friction coefficient [-] (the microstructural model's input).
    alpha_deg : float
        Hopper half-angle [deg].
    particle_diameter : float
        [m]; sets Beverloo's empty annulus and mu(I)'s ``d/r0``.
    density : float
        Particle density [kg/m^3]; ``rho_b = phi rho_p``.
    geometry : 'cone' or 'wedge'
    outlet_diameter, outlet_width, length : float
        The cone's outlet diameter, or the wedge's slot width and length [m].
    phi : float, optional
        Solids volume fraction; default ``phi_c(mu)`` of Sun & Sundaresan (2011).
    r1 : float
        Top radius over the arch radius of the radial theories.
    delta_deg : float, optional
        Effective angle of internal friction for HGT with Mohr-Coulomb K (``hgt-delta``;
        left out without it).
    beta_d_deg, k, g : float
        Rose & Tanaka's stagnant-zone angle (45), Beverloo's k (1.5), gravity.
    tan_phi_w : float, optional
        Wall friction coefficient for the rough-wall theories (left out without it): W from
        the slice balance, the perturbation estimate and the spread in the notes.
    dem : sequence of DEMResult, optional
        DEM runs of this hopper and material (:func:`hopperflow.dem.run` or
        :func:`hopperflow.dem.load`): each is reported as measured (``dem``, ``dem-2``, ...)
        with its C from its own measured bulk density; a run of another hopper or material
        is refused.
    continuum : bool
        Add the 2-D finite-element solves (:mod:`hopperflow.continuum`, the continuum extra
        on Python >= 3.12) of this hopper -- ``continuum`` (mu(I)), ``continuum-nsd`` and
        ``continuum-no-nsd`` (the microstructural model at ``mu``, its fabric transported
        from an isotropic top) -- the walls' top rim at ``r1`` from the virtual apex,
        no-slip walls (Coulomb with ``tan_phi_w``), W at the default ``eta_min`` with the
        extrapolation to 0 in the notes; each row left out with its reason when its solve
        does not converge or the extra is missing (:func:`hopperflow.continuum.theory_row`).
    """
    name = geometry if isinstance(geometry, str) else resolve_geometry(geometry).name
    geo = resolve_geometry(name, alpha_deg)
    if length is not None:
        if not geo.per_length:
            raise InputError("length is the slot length of a wedge; a cone has none")
        geo = type(geo)(geo.half_angle_deg, length=length)
    elif geo.per_length:
        raise InputError("a wedge needs its slot length (length / --length) for W in kg/s")
    size = float(outlet_size(geo, outlet_diameter, outlet_width))
    d = float(_validate.as_finite("particle diameter", particle_diameter))
    if d <= 0:
        raise InputError(f"particle diameter must be > 0 m; got {particle_diameter!r}")
    rho_p = float(_validate.positive("density", density, " kg/m^3"))
    g = float(_validate.positive("g", g, " m/s^2"))
    params = sun_sundaresan_parameters(mu)
    phi = float(params.phi_c) if phi is None else phi
    phi = float(_validate.in_open_interval("phi (solids volume fraction)", phi, 0, 1))
    rho_b = rho_p * phi
    scale = float(_c_scale(rho_b, size, d, k, g, geo))
    r0 = float(geo.arch_radius(size))
    outlet = {geo.outlet_option: size}
    theories: dict[str, Theory] = {}
    left_out: dict[str, str] = {}
    common = (f"rho_b = phi rho_p = {rho_b:.5g} kg/m^3", f"C with k = {k:g}")

    def radial(name, V, notes):
        W = float(discharge_rate(V, rho_p, phi, g=g, geometry=geo, **outlet))
        theories[name] = Theory(W, W / scale, (*notes, *common))

    smooth = ("smooth walls, gravity along -r", f"r1 = {r1:g}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnboundedFlowWarning)
        for model in MODELS:
            V = float(flow_rate(mu, model, r1=r1, geometry=geo))
            extra = ("K: arithmetic mean of the NSD profile",) if model == "hgt" else ()
            radial(model, V, (*smooth, *extra, MODELS[model].description))
    for w in caught:
        for model in MODELS:
            theories[model] = Theory(
                theories[model].W, theories[model].C, (*theories[model].notes, str(w.message))
            )
    if delta_deg is None:
        left_out["hgt-delta"] = "needs the effective angle of internal friction (delta)"
    else:
        W, V = correlations.hgt_delta(rho_b, size, delta_deg, geo, r1=r1, g=g)
        theories["hgt-delta"] = Theory(
            float(W), float(W) / scale, (*smooth, f"K from delta = {delta_deg:g} deg", *common)
        )
    if tan_phi_w is None:
        for rough in ("rough-nsd", "rough-no-nsd"):
            left_out[rough] = "needs the wall friction (tan_phi_w)"
    else:
        from .stress_field import rough_wall

        res = rough_wall.rough(
            mu, alpha_deg, tan_phi_w, ("nsd", "no-nsd"), geo.name, "vertical", r1
        )
        for model, m in res.items():
            Vb = m["methods"]["slice"]["V_hat"]
            Va = m["methods"]["perturbation"]["V_hat"]
            Wa = float(discharge_rate(Va, rho_p, phi, g=g, geometry=geo, **outlet))
            radial(
                f"rough-{model}",
                Vb,
                (
                    f"wall friction tan(phi_w) = {tan_phi_w:g}, vertical gravity, r1 = {r1:g}",
                    "W from the slice balance; the perturbation gives "
                    f"W = {Wa:.5g} kg/s (C = {Wa / scale:.4f}), spread {m['spread']:.1%}",
                    f"wall/mean velocity {m['wall_velocity_ratio']:.3f}",
                ),
            )
    d_over_r0 = d / r0
    try:
        sol = mu_i_model.solve(d_over_r0, r1=r1, geometry=geo, phi=phi)
        radial(
            "mu-i",
            sol.V_hat,
            (*smooth, f"{JOP_2006_GLASS_BEADS.name}", f"d/r0 = {d_over_r0:.4g}"),
        )
    except InputError as exc:
        left_out["mu-i"] = str(exc)
    if geo.per_length:
        W = float(correlations.beverloo_slot(rho_b, size, geo.length, d, k=k, g=g))
        theories["beverloo"] = Theory(
            W, W / scale, ("slot form, C = 0.58 (circular value)", *common)
        )
        left_out["rose-tanaka"] = "a hopper factor for conical hoppers; not for slots"
        left_out["brown-richards"] = "the minimum-energy rate given here is for cones"
    else:
        W = float(correlations.beverloo(rho_b, size, d, k=k, g=g))
        theories["beverloo"] = Theory(W, W / scale, ("flat-bottomed bin, C = 0.58", *common))
        W = float(correlations.rose_tanaka(rho_b, size, alpha_deg, d, beta_d_deg, k=k, g=g))
        theories["rose-tanaka"] = Theory(
            W, W / scale, (f"beta_d = {beta_d_deg:g} deg", "hopper factor times Beverloo", *common)
        )
        W = float(correlations.brown_richards(rho_b, size, alpha_deg, g=g))
        theories["brown-richards"] = Theory(
            W, W / scale, ("minimum energy, arch on the outlet, no empty annulus", *common)
        )
    _continuum_rows(continuum, theories, left_out, geo, size, d, rho_p, phi, mu, r1,
                    tan_phi_w, g, scale, k)  # fmt: skip
    if not dem:
        left_out["dem"] = "no DEM run given (--dem DIR)"
    for i, run in enumerate(dem or ()):
        theories["dem" if i == 0 else f"dem-{i + 1}"] = _dem_theory(
            run, mu, geo, size, d, scale / rho_b, r1
        )
    ordered = {k2: theories[k2] for k2 in THEORIES if k2 in theories}
    ordered.update({k2: t for k2, t in theories.items() if k2.startswith("dem-")})
    inputs = {
        "mu": mu,
        "geometry": geo.name,
        "alpha_deg": geo.half_angle_deg,
        geo.outlet_option: size,
        "length": geo.length if geo.per_length else None,
        "particle_diameter": d,
        "density": rho_p,
        "phi": phi,
        "bulk_density": rho_b,
        "r1": r1,
        "r0": r0,
        "delta_deg": delta_deg,
        "beta_d_deg": beta_d_deg,
        "k": k,
        "g": g,
        "tan_phi_w": tan_phi_w,
    }
    return Comparison(inputs, ordered, left_out)


def _continuum_rows(asked, theories, left_out, geo, size, d, rho_p, phi, mu, r1, tan_phi_w,
                    g, scale, k) -> None:  # fmt: skip
    """The continuum rows (mu(I), the microstructural model with and without NSD), or
    each one's reason for being left out."""
    from . import continuum as cont
    from .continuum.rows import ROWS

    for name, model in ROWS.items():
        if not asked:
            left_out[name] = "not asked for (--continuum: a 2-D finite-element solve)"
        elif not cont.available():
            left_out[name] = f"needs Python >= 3.12 and the continuum extra: {cont.install_hint()}"
        else:
            try:
                W, notes, _ = cont.theory_row(
                    model, geo, size, d, rho_p, phi, mu=mu, r1=r1, g=g,
                    wall_friction=tan_phi_w, length=geo.length if geo.per_length else None, k=k,
                )  # fmt: skip
                theories[name] = Theory(W, W / scale, notes)
            except SolverError as exc:
                left_out[name] = f"the 2-D solve did not converge: {exc}"


def _dem_theory(run, mu, geo, size, d, scale_per_density, r1) -> Theory:
    """A DEM run as a row of the comparison, after checking that it is this hopper."""
    p = run.inputs
    mine = {
        "geometry": geo.name,
        "half-angle": geo.half_angle_deg,
        "outlet": size,
        "d": d,
        "mu": mu,
    }
    theirs = {"geometry": p.geometry, "half-angle": p.alpha_deg, "outlet": p.outlet,
              "d": p.particle_diameter, "mu": p.mu}  # fmt: skip
    for key, a in mine.items():
        b = theirs[key]
        same = a == b if isinstance(a, str) else abs(float(a) - float(b)) <= 1e-9 * abs(float(a))
        if not same:
            raise InputError(
                f"the DEM run is of another hopper or material ({key} {b} against {a} here); "
                "give runs of the compared hopper"
            )
    if run.W is None or run.bulk_density is None:
        raise InputError(f"the DEM run has no measured rate ({run.status}); run it again")
    W = run.W if not geo.per_length else run.W / p.slot * geo.length
    err = run.W_err if not geo.per_length else run.W_err / p.slot * geo.length
    C = W / (run.bulk_density * scale_per_density)
    notes = (
        f"measured: W = {W:.4g} +- {err:.2g} kg/s, C +- {C * err / W:.2g}",
        f"rho_b = {run.bulk_density:.5g} kg/m^3 measured (phi = {run.phi_bulk:.4f})",
        f"{p.particles} particles, {p.protocol} protocol, wall friction {p.mu_wall:g}",
        f"free surface r1/r0 = {run.r1_hat:.3f}"
        + (
            f" (the radial theories here are at r1 = {r1:g}: give --r1 {run.r1_hat:.3g} to "
            "match, or see `dem compare`)"
            if abs(run.r1_hat - r1) > 0.05 * r1
            else ""
        ),
    )
    return Theory(float(W), float(C), notes, float(C * err / W))


def format_text(cmp: Comparison) -> str:
    inp = cmp.inputs
    size_key = "outlet_diameter" if "outlet_diameter" in inp else "outlet_width"
    lines = [
        f"mu = {inp['mu']:g}, {inp['alpha_deg']:g}-degree {inp['geometry']}, "
        f"{size_key.replace('_', ' ')} = {inp[size_key]:g} m, d = {inp['particle_diameter']:g} m, "
        f"rho_p = {inp['density']:g} kg/m^3, phi = {inp['phi']:.4f}",
        f"{'theory':<16}{'W [kg/s]':>14}{'C':>9}  assumptions",
    ]
    for name, t in cmp.theories.items():
        lines.append(f"{name:<16}{t.W:>14.5g}{t.C:>9.4f}  " + "; ".join(t.notes[:3]))
    for name, why in cmp.left_out.items():
        lines.append(f"{name:<16}{'-':>14}{'-':>9}  left out: {why}")
    return "\n".join(lines)


def C_against_mu(cmp: Comparison, mu_grid=None) -> dict[str, np.ndarray]:
    """C of each theory over mu in [0, 1] for the same hopper: the microstructural models
    and their HGT vary with mu (vectorised); the others do not take mu and keep the value
    of the comparison (their C does not depend on the bulk density either)."""
    mu = np.linspace(0.0, 1.0, 41) if mu_grid is None else np.asarray(mu_grid, dtype=float)
    inp = cmp.inputs
    geo = resolve_geometry(inp["geometry"], inp["alpha_deg"])
    if geo.per_length:
        geo = type(geo)(geo.half_angle_deg, length=inp["length"])
    size = inp[geo.outlet_option]
    scale = float(
        _c_scale(1.0, size, inp["particle_diameter"], inp["k"], inp["g"], geo)
    )  # per unit bulk density: C = W / (rho_b * scale)
    r0 = float(geo.arch_radius(size))
    factor = geo.flux_factor() * geo.velocity_scale(r0, inp["g"]) * geo.extent / scale
    out = {"mu": mu}
    rough_mu = np.linspace(float(mu.min()), float(mu.max()), 6)  # a table (~0.4 s) each
    for name, t in cmp.theories.items():
        if name.startswith("dem") or name in POINT_ROWS:  # at one mu: a point, not a curve
            continue
        if name in MODELS:
            out[name] = factor * np.asarray(flow_rate(mu, name, r1=inp["r1"], geometry=geo))
        elif name.startswith("rough-"):  # depends on mu too: on a coarser grid
            from .stress_field import rough_wall

            model = name.removeprefix("rough-")
            C = []
            for m in rough_mu:
                try:
                    fld = rough_wall.field(
                        float(m), geo.half_angle_deg, inp["tan_phi_w"], model, geo.name
                    )
                    C.append(factor * rough_wall.slice_rate(fld, inp["r1"]))
                except (InputError, SolverError):  # above that mu's cap: no value
                    C.append(np.nan)
            out[name] = np.interp(mu, rough_mu, np.array(C), left=np.nan, right=np.nan)
        else:
            out[name] = np.full(mu.shape, t.C)
    return out


def figure(curves: dict, mu_value: float, points=None):
    """C against mu for every theory, the compared mu marked; ``points`` are measured
    ``{label: (mu, C, C_err)}`` (DEM runs), drawn with error bars."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    from .plotting import FIGURE_WIDTH, MODEL_STYLE, STYLE

    extra = {
        "hgt-delta": ("#56B4E9", "-.", r"HGT, K($\delta$)"),
        "mu-i": ("#CC79A7", "-", r"$\mu(I)$, glass beads"),
        "beverloo": ("0.2", "-", "Beverloo"),
        "rough-nsd": ("#0072B2", "-.", "with NSD, rough walls"),
        "rough-no-nsd": ("#D55E00", "-.", "without NSD, rough walls"),
        "rose-tanaka": ("#E69F00", "--", "Rose & Tanaka"),
        "brown-richards": ("0.5", ":", "Brown & Richards"),
        "continuum": ("#009E73", "--", r"2-D $\mu(I)$ continuum"),
    }
    with rc_context(STYLE):
        fig = Figure(figsize=(FIGURE_WIDTH, 2.9), layout="constrained")
        ax = fig.subplots()
        for name, C in curves.items():
            if name == "mu":
                continue
            style = MODEL_STYLE.get(name)
            if style is None:
                colour, ls, label = extra.get(name, ("0.4", "-", name))
                style = {"color": colour, "linestyle": ls, "label": label}
            ax.plot(curves["mu"], C, **style)
        for label, (m, C, err) in (points or {}).items():
            ax.errorbar([m], [C], yerr=[err], fmt="o", ms=3, color="black", capsize=1.5,
                        elinewidth=0.6, label=label, zorder=5)  # fmt: skip
        ax.axvline(mu_value, color="0.7", linewidth=0.6)
        ax.set_xlabel(r"particle friction coefficient $\mu$ [-]")
        ax.set_ylabel(r"Beverloo coefficient $C$ [-]")
        ax.set_xlim(-0.02, 1.0)
        ax.set_ylim(0, None)
        fig.legend(loc="outside upper center", ncol=2)
    return fig


def write_report(cmp: Comparison, out, formats=("png", "pdf")) -> list:
    """The C-against-mu figure, ``compare.md`` and a self-contained ``compare.html``."""
    import base64
    import html

    from ._io import output_dir, write_text_atomic
    from .plotting import save_figure
    from .validation.report import _CSS, _png_bytes

    out = output_dir(out)
    curves = C_against_mu(cmp)
    points = {}
    for name, t in cmp.theories.items():
        if name.startswith("dem"):
            points[name.upper()] = (cmp.inputs["mu"], t.C, t.C_err)
        elif name in POINT_ROWS:  # solved at the compared mu only
            points[POINT_ROWS[name]] = (cmp.inputs["mu"], t.C, 0.0)
    fig = figure(curves, cmp.inputs["mu"], points)
    paths = save_figure(fig, out / "compare_C", formats)
    head = ("theory", "W [kg/s]", "C", "assumptions")
    rows = [(n, f"{t.W:.5g}", f"{t.C:.4f}", "; ".join(t.notes)) for n, t in cmp.theories.items()]
    rows += [(n, "-", "-", "left out: " + why) for n, why in cmp.left_out.items()]
    inputs = ", ".join(f"{k} = {v}" for k, v in cmp.inputs.items() if v is not None)
    md = ["# hopperflow comparison", "", inputs, "", "| " + " | ".join(head) + " |"]
    md += ["|" + "---|" * len(head)]
    md += ["| " + " | ".join(x.replace("|", "\\|") for x in r) + " |" for r in rows]
    md += ["", "![C against mu](compare_C.png)", ""]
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
        "</tbody></table>",
        f'<figure><img alt="C against mu" src="data:image/png;base64,{data}">',
        "<figcaption>Beverloo coefficient of every theory against the particle friction "
        "coefficient, for this hopper; the vertical line marks the compared mu.</figcaption>",
        "</figure></body></html>",
        "",
    ]
    paths.append(write_text_atomic(out / "compare.html", "\n".join(page)))
    return paths


__all__ = ["THEORIES", "Comparison", "Theory", "compare", "format_text"]
