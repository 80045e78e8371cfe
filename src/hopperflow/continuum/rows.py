"""A continuum solve as one row of the ``compare`` table.

:func:`theory_row` is all :func:`hopperflow.compare.compare` needs: the hopper, the
material and the model in, W [kg/s] and the row's notes out, or a
:class:`~hopperflow.errors.SolverError` saying why the solve did not converge (the row
is then left out with that reason). No output directory is written.
"""

from __future__ import annotations

import math

#: The compare rows of the continuum solver, by model.
ROWS = {"continuum": "mu-i", "continuum-nsd": "nsd", "continuum-no-nsd": "no-nsd"}


def hopper_height(geometry, outlet: float, r1: float) -> float:
    """The walls' height above the outlet whose top rim lies at ``r1`` (over the outlet
    rim's radius ``r0``) from the virtual apex, along the wall [m] (on the axis the top
    then lies at ``r1 cos(alpha)``)."""
    r0 = outlet / 2 / math.sin(geometry.alpha)
    return r1 * r0 * math.cos(geometry.alpha) - outlet / 2 / math.tan(geometry.alpha)


def theory_row(
    model, geometry, outlet, particle_diameter, density, phi, *, mu=None, r1, g,
    wall_friction=None, params=None, length=None, k=1.5, progress=None,
):  # fmt: skip
    """W [kg/s] (times ``length`` for a wedge) of the continuum solve of this hopper with
    ``model`` (``'mu-i'``, ``'nsd'`` or ``'no-nsd'``), and the notes of its row.

    The walls' top rim lies at ``r1`` from the virtual apex (:func:`hopper_height`);
    walls no-slip, or Coulomb with ``wall_friction``; the microstructural model at ``mu``
    with ``params`` overrides, without the mesh study.
    Returns ``(W, notes, result)``.
    """
    from . import solve
    from .inputs import ContinuumInputs

    height = hopper_height(geometry, outlet, r1)
    wall = {}
    if wall_friction is not None:
        wall = {"wall": "coulomb", "wall_friction": wall_friction}
    fabric = {} if model == "mu-i" else {"mu": mu, "params": params, "mesh_study": ()}
    res = solve(
        ContinuumInputs(
            alpha_deg=geometry.half_angle_deg, outlet=outlet, height=height,
            particle_diameter=particle_diameter, geometry=geometry.name, density=density,
            phi=phi, g=g, model=model, **wall, **fabric,
        ),
        progress=progress,
    )  # fmt: skip
    W = res.W * (length if geometry.per_length else 1.0)
    ex = res.eta_min_extrapolated
    what = (
        "2-D mu(I) (Jop et al. 2006 glass beads)"
        if model == "mu-i"
        else f"2-D microstructural model, {'with' if model == 'nsd' else 'without'} NSD, "
        f"mu = {mu:g}, fabric transported from an isotropic top"
    )
    notes = (
        f"{what}, {'Coulomb' if wall else 'no-slip'} walls, "
        f"top at r1 = {r1:g} on the axis (height {height:.4g} m)",
        f"eta_min = {res.inputs.eta_min:g}; extrapolated to 0: C (k = 0 form) "
        f"{ex['C']:.4f} against {res.C:.4f}"
        if ex.get("C") is not None
        else "no extrapolation",
        f"{res.dofs} dofs; {res.status}",
        f"rho_b = phi rho_p; C with k = {k:g}",
    )
    return float(W), notes, res
