"""DEM runs as an entry of the table (:mod:`hopperflow.dem`, the dem extra): each run of
this hopper and material is reported as measured, its C from its own measured bulk
density; a run of another hopper or material is refused."""

from __future__ import annotations

from .._names import source
from ..errors import InputError
from ._base import Basis, Prediction


def applies(hopper, material, run=None, **options):
    if run is None:
        return f"no DEM run given ({source('dem')})"
    return None


def _check_same(run, hopper, material) -> None:
    p = run.inputs
    mine = {"geometry": hopper.name, "half-angle": hopper.half_angle_deg,
            "outlet": hopper.outlet, "d": material.particle_diameter, "mu": material.mu,
            "particle density": material.particle_density,
            "wall friction": hopper.wall_friction}  # fmt: skip
    theirs = {"geometry": p.geometry, "half-angle": p.alpha_deg, "outlet": p.outlet,
              "d": p.particle_diameter, "mu": p.mu, "particle density": p.density,
              "wall friction": p.mu_wall}  # fmt: skip
    for key, a in mine.items():
        if a is None:  # not given here: nothing to compare
            continue
        b = theirs[key]
        same = a == b if isinstance(a, str) else abs(float(a) - float(b)) <= 1e-9 * abs(float(a))
        if not same:
            raise InputError(
                f"the DEM run is of another hopper or material ({key} {b} against {a} here); "
                "give runs of the compared hopper"
            )


def predict(hopper, material, run=None):
    b = Basis.of(hopper, material)
    _check_same(run, b.hopper, b.material)
    p, geo = run.inputs, b.geometry
    if run.W is None or run.bulk_density is None:
        raise InputError(f"the DEM run has no measured rate ({run.status}); run it again")
    W = run.W if not geo.per_length else run.W / p.slot * geo.length
    err = run.W_err if not geo.per_length else run.W_err / p.slot * geo.length
    per_density = b.scale / b.rho_b
    C = W / (run.bulk_density * per_density)
    C0 = W / (run.bulk_density * b.scale0 / b.rho_b)
    r1 = b.r1
    notes = (
        f"measured: W = {W:.4g} +- {err:.2g} kg/s, C +- {C * err / W:.2g}",
        f"rho_b = {run.bulk_density:.5g} kg/m^3 measured (phi = {run.phi_bulk:.4f})",
        f"{p.particles} particles, {p.protocol} protocol, wall friction {p.mu_wall:g}",
        f"free surface r1/r0 = {run.r1_hat:.3f}"
        + (
            f" (the radial theories here are at r1 = {r1:g}: give {source('r1')} "
            f"{run.r1_hat:.3g} to match, or see `dem compare`)"
            if abs(run.r1_hat - r1) > 0.05 * r1
            else ""
        ),
    )
    return Prediction(float(W), float(C), float(C0), (), notes, float(C * err / W))
