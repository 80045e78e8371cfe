"""The 2-D continuum hopper: steady mu(I) discharge on FEniCSx (the continuum extra).

Planar (wedge) and axisymmetric (cone) hoppers with the free-fall region over the
outlet, the dead zones and the walls in the solution instead of assumed: see
:mod:`hopperflow.continuum.solver` for the model, the regularisations and the boundary
conditions. An optional extra for Python >= 3.12, ``pip install
"hopperflow[continuum]"`` (DOLFINx 0.11 with PETSc, MUMPS and MPICH; gmsh); only
:mod:`hopperflow.continuum._engine` imports it, so the rest of hopperflow runs on 3.11.

>>> from hopperflow.continuum import ContinuumInputs
>>> p = ContinuumInputs(alpha_deg=30, outlet=0.02, height=0.1, particle_diameter=0.001)
>>> round(p.r0, 4), p.h_outlet < p.outlet / 8
(0.02, True)

References: Jop, Forterre & Pouliquen, Nature 441, 727 (2006); Staron, Lagree &
Popinet, Phys. Fluids 24, 103301 (2012); Barker, Schaeffer, Bohorquez & Gray, J. Fluid
Mech. 779, 794 (2015); Baratta et al., DOLFINx: the next generation FEniCS problem
solving environment (2023), doi:10.5281/zenodo.10447666.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..errors import InputError
from ._engine import EXTRA, available
from .inputs import ContinuumInputs
from .result import ContinuumResult, load, well_posed_window

__all__ = [
    "EXTRA",
    "ContinuumInputs",
    "ContinuumResult",
    "available",
    "load",
    "solve",
    "well_posed_window",
]

GRID = 160  # points across the hopper's width for the figures and the ill-posed fraction


def solve(inputs: ContinuumInputs, out=None, *, progress=None, fields: bool = True, comm=None):
    """Solve one hopper; write ``out`` (result.json, axis_profiles.csv, the fields for
    ParaView and the figures) when given. Returns a :class:`ContinuumResult`.

    Newton failing at a stage raises :class:`~hopperflow.errors.SolverError` after the
    partial result (``converged: false``, the stages that did converge) is written.
    """
    from ._engine import modules, versions
    from .solver import HopperSolver, NotConverged, extrapolate_eta_min

    if not isinstance(inputs, ContinuumInputs):
        raise InputError("solve() takes a ContinuumInputs; build one with ContinuumInputs(...)")
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise InputError(f"output {str(out)!r} is a file; give a directory")
        if not out.parent.is_dir():
            raise InputError(f"the parent of {str(out)!r} does not exist")
    modules()
    solver = HopperSolver(inputs, comm=comm, progress=progress)
    failure = None
    try:
        sol = solver.solve()
    except NotConverged as exc:
        failure = exc
        from .solver import Solution

        sol = Solution(inputs, stages=exc.stages, dofs=solver.dofs, cells=solver.cells,
                       ranks=solver.comm.size)  # fmt: skip
    result, extras = _measure(solver, sol, failure, versions(), extrapolate_eta_min)
    if out is not None:
        _write(solver, result, extras, out, fields)
    if failure is not None:
        raise failure
    return result


def _measure(solver, sol, failure, versions, extrapolate):
    from .result import axis_profiles, finite_or_none

    P = solver.p
    stages = sol.stages
    done = [s for s in stages if s.converged and s.kind != "stokes"]
    last = done[-1] if done else None
    rates = solver.rates()
    out, top, wall = rates["out"], rates["top"], rates["wall"]
    fields = None
    notes = []
    if last is not None:
        from .solver import Fields

        fields = Fields(solver)
    # the axis, from the outlet to the top
    tiny = 1e-7 * P.half  # just inside: points on the boundary may miss every cell
    z = np.linspace(tiny, P.height - tiny, 241)
    prof, grid, ill = {}, None, {}
    if fields is not None:
        s = fields.sample(np.stack([np.full_like(z, tiny), z], axis=1))
        prof = axis_profiles(s, z, P)
        grid = _grid(solver, fields)
        ill = _ill_posed(grid, P)
    extrap = (
        extrapolate(stages) if failure is None else {"W": None, "C": None, "method": "unconverged"}
    )
    converged = failure is None and sol.eps_converged is not None
    if failure is None and sol.eps_converged is None:
        notes.append(
            f"W still changed by more than rtol = {P.rtol:g} at the last eps stage ({P.eps[-1]:g})"
        )
    status = (
        "converged"
        if converged
        else ("unconverged: " + str(failure) if failure else "eps not converged")
    )
    W, C = (last.W, last.C) if last is not None else (None, None)
    if W is not None and P.geometry == "cone":
        from ..correlations import beverloo

        Wb = float(beverloo(P.rho_b, P.outlet, P.particle_diameter))
        notes.append(
            f"Beverloo (C = 0.58, k = 1.5): W = {Wb:.4g} kg/s; this solve: {W / Wb:.3g}x that"
        )
    radial = _radial_mu_i(P) if W is not None else None
    if radial is not None:
        notes.append(
            "the radial mu(I) flow of this hopper (smooth walls, its top at r1/r0 = "
            f"{radial['r1']:.3g} on the axis, the same rheology): C = {radial['C']:.4g}"
        )
    res = ContinuumResult(
        inputs=P,
        W=finite_or_none(W),
        C=finite_or_none(C),
        converged=converged,
        eta_min_extrapolated={
            k: (finite_or_none(v) if isinstance(v, float) else v) for k, v in extrap.items()
        },
        mass_balance_rel=finite_or_none((out - top) / out) if out else None,
        wall_flux_rel=finite_or_none(wall / out) if out else None,
        dofs=sol.dofs,
        cells=sol.cells,
        ranks=sol.ranks,
        stages=[s.as_dict() for s in stages],
        axis_profiles=prof,
        ill_posed_fraction=ill,
        timings=sol.timings,
        versions=versions,
        status=status,
        notes=notes,
    )
    # what the output directory draws and writes, computed once here
    return res, {"grid": grid, "fields": fields, "radial": radial}


def _grid(solver, fields) -> dict:
    P = solver.p
    top = P.half + P.height * math.tan(P.alpha)
    nx = GRID
    nz = max(2, round(GRID * P.height / top))
    tiny = 1e-7 * P.half
    xs = np.linspace(tiny, top - tiny, nx)
    zs = np.linspace(tiny, P.height - tiny, nz)
    X, Z = np.meshgrid(xs, zs)
    vals = fields.sample(np.stack([X.ravel(), Z.ravel()], axis=1), ("speed", "p", "I"))
    grid = {k: v.reshape(X.shape) for k, v in vals.items()}
    grid["x"], grid["z"] = X, Z
    return grid


def _ill_posed(grid, P) -> dict:
    """Volume fractions of the hopper where mu(I) is ill posed (Barker et al. 2015)."""
    window = well_posed_window(P.mu_s, P.mu_2, P.I0)
    inertial = grid["I"]
    inside = np.isfinite(inertial)
    wgt = np.where(inside, grid["x"] if P.geometry == "cone" else 1.0, 0.0)
    total = float(wgt.sum())
    if window is None or total == 0:
        return {"window": None, "below": None, "above": None}
    lo, hi = window
    below = float(wgt[inside & (inertial < lo)].sum() / total)
    above = float(wgt[inside & (inertial > hi)].sum() / total)
    return {"window": [lo, hi], "below": below, "above": above}


def _write(solver, result, extras: dict, out: Path, fields: bool) -> None:
    import json

    from .._io import new_temporary_dir, replace_dir, write_text_atomic
    from ..plotting import save_figure
    from .result import fields_figure, profiles_figure

    comm = solver.comm
    tmp = new_temporary_dir(out) if comm.rank == 0 else None
    tmp = Path(comm.bcast(str(tmp) if tmp else None, root=0))
    try:
        grid, radial = extras["grid"], extras["radial"]
        if fields and extras["fields"] is not None:
            extras["fields"].write_vtx(tmp)
        if comm.rank == 0:
            text = json.dumps(result.to_json(), indent=2, allow_nan=False) + "\n"
            write_text_atomic(tmp / "result.json", text)
            prof = result.axis_profiles
            if prof:
                names = list(prof)
                rows = [",".join(names)]
                rows += [
                    ",".join(repr(float(prof[n][i])) for n in names)
                    for i in range(len(prof[names[0]]))
                ]
                write_text_atomic(tmp / "axis_profiles.csv", "\n".join(rows) + "\n")
            if grid is not None:
                save_figure(fields_figure(grid, result.inputs), tmp / "fields", ("png",))
                save_figure(
                    profiles_figure(result, {} if radial is None else {"mu-i": radial["solution"]}),
                    tmp / "axis_profiles",
                    ("png",),
                )
            replace_dir(tmp, out)
    except BaseException:
        if comm.rank == 0:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    comm.barrier()


def _radial_mu_i(P):
    """The radial mu(I) flow of the same hopper (smooth walls, the top at the walls' top,
    the same rheology): ``{"solution", "C", "r1"}``, or None where it has no solution."""
    try:
        from ..geometry import Cone, Wedge
        from ..materials.mu_i import MuIParameters
        from ..radial import mu_i as radial_mu_i

        geo = Cone(P.alpha_deg) if P.geometry == "cone" else Wedge(P.alpha_deg)
        r1 = (P.height + P.apex_depth) / P.r0
        params = MuIParameters(P.mu_s, P.mu_2, P.I0, "continuum inputs")
        sol = radial_mu_i.solve(
            P.particle_diameter / P.r0, r1=r1, geometry=geo, phi=P.phi, params=params
        )
        return {"solution": sol, "C": float(geo.beverloo_coefficient(sol.V_hat, "exact")), "r1": r1}
    except Exception:  # a comparison only: drawn and noted where it exists
        return None
