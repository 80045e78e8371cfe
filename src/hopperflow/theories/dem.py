"""DEM runs as an entry of the table (:mod:`hopperflow.dem`, the dem extra): each run of
this hopper and material is reported as measured, its C from its own measured bulk
density; a run of another hopper or material is refused."""

from __future__ import annotations

from .._names import source
from ._base import Basis, Prediction


def applies(hopper, material, run=None, **options):
    if run is None:
        return f"no DEM run given ({source('dem')})"
    return None


def _check_same(run, hopper, material) -> None:
    """The run is of this hopper and material (:func:`hopperflow.dem.compare.check_matches`:
    geometry, half-angle, outlet, particle diameter, friction, and where given here the
    particle density and wall friction), with a measured rate."""
    from ..dem.compare import check_matches

    check_matches(
        run, geometry=hopper.name, alpha_deg=hopper.half_angle_deg, outlet=hopper.outlet,
        particle_diameter=material.particle_diameter, mu=material.mu,
        particle_density=material.particle_density, wall_friction=hopper.wall_friction,
    )  # fmt: skip


def predict(hopper, material, run=None):
    b = Basis.of(hopper, material)
    _check_same(run, b.hopper, b.material)
    p, geo = run.inputs, b.geometry
    W = run.W if not geo.per_length else run.W / p.slot * geo.length
    err = run.W_err if not geo.per_length else run.W_err / p.slot * geo.length
    per_density = b.scale / b.rho_b
    C = W / (run.bulk_density * per_density)
    C0 = W / (run.bulk_density * b.scale0 / b.rho_b)
    notes = (
        f"measured: W = {W:.4g} +- {err:.2g} kg/s, C +- {C * err / W:.2g}",
        f"rho_b = {run.bulk_density:.5g} kg/m^3 measured ("
        + ("no bulk region for phi" if run.phi_bulk is None else f"phi = {run.phi_bulk:.4f}")
        + ")",
        f"{p.particles} particles, {p.protocol} protocol, wall friction {p.mu_wall:g}",
        _surface_note(run, b.r1),
    )
    cautions = b.cautions()
    if run.clogged_at is not None and p.protocol != "drain":
        cautions = (*cautions, f"the DEM run CLOGGED at t = {run.clogged_at:.3g} s: its rate is "
                               "the flow's before the clog")  # fmt: skip
    return Prediction(float(W), float(C), float(C0), (), notes, float(C * err / W),
                      cautions=cautions)  # fmt: skip


def _surface_note(run, r1) -> str:
    """Where the run's free surface is beside the r1 of the radial theories here."""
    if run.r1_hat is None:
        return "free surface: not measured (the radial theories cannot be at the run's r1)"
    note = f"free surface r1/r0 = {run.r1_hat:.3f}"
    if abs(run.r1_hat - r1) > 0.05 * r1:
        note += (
            f" (the radial theories here are at r1 = {r1:g}: give {source('r1')} "
            f"{run.r1_hat:.3g} to match, or see `dem compare`)"
        )
    return note
