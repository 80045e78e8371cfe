"""The smooth-wall radial theories as entries of the table: the microstructural model
with and without normal-stress differences and the hour-glass theory (the models of
:data:`hopperflow.radial.MODELS`), and HGT with the Mohr-Coulomb K of a given delta."""

from __future__ import annotations

import functools

from .. import correlations
from ..discharge import discharge_rate
from ..radial import MODELS, flow_rate
from ._base import Basis, Theory, unbounded_warnings


def _predict(model: str, hopper, material):
    b = Basis.of(hopper, material)
    V, unbounded = unbounded_warnings(
        lambda: float(flow_rate(b.material.mu, model, r1=b.r1, geometry=b.geometry))
    )
    W = discharge_rate(V, b.rho_p, b.phi, g=b.g, geometry=b.geometry, **b.outlet)
    extra = ("K: arithmetic mean of the NSD profile",) if model == "hgt" else ()
    assumptions = (*b.smooth, *extra, MODELS[model].description)
    return b.rate(W, assumptions, unbounded, values={"V_hat": V})


def _C_of_mu(model: str, hopper, material, mu):
    b = Basis.of(hopper, material)
    return b.C_factor() * flow_rate(mu, model, r1=b.r1, geometry=b.geometry)


def model_entry(model: str) -> Theory:
    """The table entry of a radial model (its label, style and references are the
    model's own)."""
    m = MODELS[model]
    return Theory(
        model,
        m.label,
        m.color,
        m.linestyle,
        predict=functools.partial(_predict, model),
        needs=("particle_friction",),
        C_of_mu=functools.partial(_C_of_mu, model),
        references=m.references,
        description=m.description + " in the smooth-walled radial flow",
    )


def predict_hgt_delta(hopper, material):
    b = Basis.of(hopper, material)
    delta = material.delta_deg
    W, V = correlations.hgt_delta(b.rho_b, b.size, delta, b.geometry, r1=b.r1, g=b.g)
    return b.rate(W, (*b.smooth, f"K from delta = {delta:g} deg"), values={"V_hat": V})
