"""The 2-D steady mu(I) continuum solve as an entry of the table
(:mod:`hopperflow.continuum`, the continuum extra on Python >= 3.12): the same hopper,
filled to its flat top; no-slip walls, Coulomb walls where the hopper has a wall friction."""

from __future__ import annotations

from ..errors import SolverError
from ..materials.mu_i import JOP_2006_GLASS_BEADS
from ._base import Basis, NotApplicable, Prediction

OPT_IN = "a 2-D finite-element solve"


def applies(hopper, material, **options):
    from .. import continuum

    if not continuum.available():
        return 'needs Python >= 3.12 and the continuum extra: pip install "hopperflow[continuum]"'
    return None


def predict(hopper, material, **numerics):
    from ..continuum import ContinuumInputs, solve

    b = Basis.of(hopper, material)
    h = b.hopper
    inputs = ContinuumInputs.from_domain(h, b.material, **numerics)
    try:
        res = solve(inputs)
    except SolverError as exc:
        raise NotApplicable(f"the 2-D solve did not converge: {exc}") from None
    W = float(res.W * (h.slot_length if h.geometry.per_length else 1.0))
    ex = res.eta_min_extrapolated
    rheology = (
        "Jop et al. 2006 glass beads" if material.mu_i == JOP_2006_GLASS_BEADS
        else material.mu_i.name
    )  # fmt: skip
    walls = "Coulomb" if inputs.wall == "coulomb" else "no-slip"
    assumptions = (
        f"2-D mu(I) ({rheology}), {walls} walls, flat top meeting the walls at r1 = {b.r1:g} "
        f"({h.r1_axis:.4g} on the axis), fill height {inputs.height:.4g} m",
    )
    notes = (
        f"eta_min = {inputs.eta_min:g}; extrapolated to 0: C (k = 0 form) "
        f"{ex['C']:.4f} against {res.C:.4f}"
        if ex.get("C") is not None
        else "no extrapolation",
        f"{res.dofs} dofs; {res.status}",
        f"rho_b = phi rho_p; C with k = {b.k:g}",
    )
    return Prediction(W, W / b.scale, W / b.scale0, assumptions, notes)
