"""Rough walls for the microstructural model as entries of the table
(:mod:`hopperflow.stress_field.rough_wall`): W from the slice balance, the perturbation
estimate and their spread in the notes; vertical gravity."""

from __future__ import annotations

import functools

import numpy as np

from ..errors import InputError, SolverError
from ._base import Basis, NotApplicable, Theory


def _applies(model: str, hopper, material, **options):
    from ..stress_field import rough_wall

    if hopper.half_angle_deg < rough_wall.MIN_ALPHA_DEG:
        return (
            f"the rough-wall field needs a half-angle of at least {rough_wall.MIN_ALPHA_DEG:g} deg"
        )
    cap = rough_wall.wall_friction_cap(material.mu, model, hopper.geometry)
    if hopper.wall_friction >= cap:
        return (
            f"the wall friction tan(phi_w) = {hopper.wall_friction:g} is at or above the "
            f"cap {cap:.4g} of the {model} model at mu = {material.mu:g} (a slipping wall "
            "carries no more shear)"
        )
    return None


def _predict(model: str, hopper, material):
    from ..discharge import discharge_rate
    from ..stress_field import rough_wall

    b = Basis.of(hopper, material)
    tpw = hopper.wall_friction
    try:
        res = rough_wall.rough(material.mu, hopper.half_angle_deg, tpw, (model,),
                               b.geometry.name, "vertical", b.r1)[model]  # fmt: skip
    except (InputError, SolverError) as exc:  # no field, or no perturbation mode
        raise NotApplicable(" ".join(str(exc).split())) from None
    Vb = res["methods"]["slice"]["V_hat"]
    Va = res["methods"]["perturbation"]["V_hat"]
    Wa = float(discharge_rate(Va, b.rho_p, b.phi, g=b.g, geometry=b.geometry, **b.outlet))
    Wb = float(discharge_rate(Vb, b.rho_p, b.phi, g=b.g, geometry=b.geometry, **b.outlet))
    assumptions = (
        f"wall friction tan(phi_w) = {tpw:g}, vertical gravity, r1 = {b.r1:g}",
        "W from the slice balance; the perturbation gives "
        f"W = {Wa:.5g} kg/s (C = {Wa / b.scale:.4f}), spread {res['spread']:.1%}",
        f"wall/mean velocity {res['wall_velocity_ratio']:.3f}",
    )
    values = {"V_hat": Vb, "V_hat_perturbation": Va, "W_perturbation": Wa}
    return b.rate(Wb, assumptions, values=values)


def _C_of_mu(model: str, hopper, material, mu):
    """C of the slice balance on a coarse grid of mu (a fixed-point table, ~0.4 s, each),
    interpolated; NaN above a mu's cap."""
    from ..stress_field import rough_wall

    b = Basis.of(hopper, material)
    factor = b.C_factor()
    grid = np.linspace(float(np.min(mu)), float(np.max(mu)), 6)
    C = []
    for m in grid:
        try:
            fld = rough_wall.field(float(m), hopper.half_angle_deg, hopper.wall_friction, model,
                                   b.geometry.name)  # fmt: skip
            C.append(factor * rough_wall.slice_rate(fld, b.r1))
        except (InputError, SolverError):  # above that mu's cap: no value
            C.append(np.nan)
    return np.interp(mu, grid, np.array(C), left=np.nan, right=np.nan)


def entry(model: str, label: str, color: str) -> Theory:
    return Theory(
        f"rough-{model}",
        label,
        color,
        "-.",
        predict=functools.partial(_predict, model),
        applies=functools.partial(_applies, model),
        needs=("particle_friction", "wall_friction"),
        C_of_mu=functools.partial(_C_of_mu, model),
        references=("sun_sundaresan_2011", "sun_sundaresan_2012", "brennen_pearce_1978"),
        description=f"the microstructural model {'with' if model == 'nsd' else 'without'} "
        "normal-stress differences with wall friction (slice balance; perturbation in the "
        "notes)",
    )
