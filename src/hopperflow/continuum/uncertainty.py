"""How sure a continuum solve's flow rate is: its numerical errors, each measured.

* ``eps``: W's largest relative change over the last two eps stages of the continuation
  (the regularisation of the rate; the continuation stops once both are below ``rtol``).
* ``eta_min``: W's relative change from the last viscosity floor to the extrapolation
  to ``eta_min = 0`` (:func:`hopperflow.continuum.solver.extrapolate_eta_min`).
* ``mesh``: from the mesh study, the grid convergence index of the solve's mesh (Roache,
  J. Fluids Eng. 116, 405, 1994), with the observed order of convergence and the
  Richardson estimate of W at zero mesh size, by the procedure of Celik, Ghia, Roache,
  Freitas, Coleman & Raad (J. Fluids Eng. 130, 078001, 2008): the order from three
  meshes (any refinement ratios), safety factor 1.25. Where the three meshes do not
  converge monotonically, or the order is outside [0.5, 4] (not in the asymptotic
  range), there is no Richardson estimate and the error is the largest change between
  neighbouring meshes times the two-mesh safety factor 3; with two meshes, that
  factor times their change.
* ``wall_leak``: the flux through the walls over W (Nitsche's impermeability holds to
  the mesh's accuracy only; 0 with no-slip walls, where the velocity is imposed).

``total`` is their root sum of squares (they are independent errors) over those measured;
every entry is relative to W and is None where it was not measured, ``complete`` says
whether all four were and ``missing`` names the others. A solve that did not converge
claims no error at all (an empty ``uncertainty``).
"""

from __future__ import annotations

import itertools
import math

#: Celik et al. (2008): the safety factor of a three-mesh study, of one with two meshes.
SAFETY_THREE = 1.25
SAFETY_TWO = 3.0
ORDER_RANGE = (0.5, 4.0)


def observed_order(h, W) -> float | None:
    """The observed order ``p`` from three meshes ``h[0] < h[1] < h[2]`` and their ``W``:
    the root of ``e32/e21 = r21^p (r32^p - 1)/(r21^p - 1)`` (``W = W0 + c h^p`` through
    the three points; Celik et al. 2008, eqs. 3-5, solved by bracketing instead of their
    fixed-point iteration) in [0.001, 20]; None where the changes have opposite signs,
    one is zero, or no order in that range fits (the changes grow under refinement, or
    shrink faster than any order 20 gives)."""
    from scipy.optimize import brentq

    r21, r32 = h[1] / h[0], h[2] / h[1]
    e21, e32 = W[1] - W[0], W[2] - W[1]
    if e21 == 0 or e32 == 0 or e32 / e21 < 0:
        return None
    target = math.log(e32 / e21)

    def g(p):
        return p * math.log(r21) + math.log((r32**p - 1) / (r21**p - 1)) - target

    lo, hi = 1e-3, 20.0
    if g(lo) > 0 or g(hi) < 0:
        return None
    return float(brentq(g, lo, hi, xtol=1e-14, rtol=1e-13))


def _own(rows) -> dict:
    """The row of the solve's own mesh (``factor`` 1; else the first)."""
    return next((r for r in rows if r.get("factor") == 1.0), rows[0] if rows else {})


def _comparable(rows, key: str, same_floor: bool) -> list:
    """The study's converged rows with a finite positive ``key``, at the eps of the solve's
    own mesh (and, with ``same_floor``, at its viscosity floor), finest first; rows without
    ``eps_last`` (written before it was recorded) are taken as at that eps."""
    own = _own(rows)
    floor, eps = own.get("eta_min"), own.get("eps_last")

    def counts(r) -> bool:
        v = r.get(key)
        if not (r.get("converged") and isinstance(v, (int, float)) and math.isfinite(v)):
            return False
        at_floor = not same_floor or floor is None or r.get("eta_min") in (None, floor)
        return v > 0 and at_floor and (eps is None or r.get("eps_last") in (None, eps))

    return sorted((r for r in rows if counts(r)), key=lambda r: r["mesh_size"])


def _usable(rows) -> list:
    """The study's rows that count, finest first: converged, a finite positive W, and at
    the viscosity floor and eps of the solve's own mesh (a coarse solve whose eta_min
    halvings stopped short, or whose eps schedule settled elsewhere, is at another
    regularisation: not comparable; rows without ``eps_last``, written before it was
    recorded, are taken at their floor alone)."""
    return _comparable(rows, "W", same_floor=True)


def _extrapolated(rows) -> list:
    """The study's converged rows with their W (and C) extrapolated to eta_min = 0, finest
    first: where the meshes' floors differ (a coarse solve's halvings stopped short); at
    the eps of the solve's own mesh, as in :func:`_usable`."""
    return [{**r, "W": r["W_eta_min_0"], "C": r.get("C_eta_min_0")}
            for r in _comparable(rows, "W_eta_min_0", same_floor=False)]  # fmt: skip


def _why_no_order(W) -> str:
    e21, e32 = W[1] - W[0], W[2] - W[1]
    if e21 == 0 and e32 == 0:
        return "W the same on all three"
    if e21 == 0 or e32 == 0 or e32 / e21 < 0:
        return "not monotone"
    if abs(e21) > abs(e32):
        return "the change grows under refinement"
    return "no order in [0.001, 20] fits"


def mesh_error(rows) -> dict:
    """The mesh study's errors from its rows (``mesh_size``, ``W``, ``converged``,
    ``eta_min``; the solve's own mesh, ``factor`` 1, among them): the observed order, W
    and C at zero mesh size, and the relative error of the finest mesh's W."""
    ok, at = _usable(rows), ""
    if len(ok) < 2 and len(rows) > 1:  # the floors differ: each mesh's W at eta_min -> 0
        ok, at = _extrapolated(rows), ", each mesh's W extrapolated to eta_min = 0"
    out = {"meshes": len(ok), "order": None, "W_richardson": None, "C_richardson": None,
           "relative": None, "method": "no mesh study"}  # fmt: skip
    if len(ok) < 2:
        if len(rows) > 1:
            out["method"] = "fewer than two meshes converged at the solve's floor"
        return out
    h = [r["mesh_size"] for r in ok[:3]]
    W = [r["W"] for r in ok[:3]]
    C = [r.get("C") for r in ok[:3]]
    changes = [abs(b - a) for a, b in itertools.pairwise(W)]
    if len(ok) == 2:
        out.update(relative=SAFETY_TWO * changes[0] / W[0],
                   method="two meshes: 3 |W(h2) - W(h1)| / W(h1)" + at)  # fmt: skip
        return out
    p = observed_order(h, W)
    out["order"] = p
    if p is None or not ORDER_RANGE[0] <= p <= ORDER_RANGE[1]:
        why = _why_no_order(W) if p is None else f"order {p:.2g} outside [0.5, 4]"
        out.update(relative=SAFETY_TWO * max(changes) / W[0],
                   method=f"three meshes, {why}: 3 max |change| / W(h1)" + at)  # fmt: skip
        return out
    grow = (h[1] / h[0]) ** p - 1
    out.update(
        W_richardson=W[0] + (W[0] - W[1]) / grow,
        C_richardson=None if None in C[:2] else C[0] + (C[0] - C[1]) / grow,
        relative=SAFETY_THREE * abs((W[1] - W[0]) / W[0]) / grow,
        method="three meshes: grid convergence index (Celik et al. 2008), Fs = 1.25" + at,
    )
    return out


def eps_error(stages) -> float | None:
    """W's largest relative change over the last two converged eps stages (the two the
    continuation's test looks at; the microstructural model's first eps stage is the one
    that switches the fabric on), or over the last one where there is only one."""
    W = [_get(s, "W") for s in stages
         if _get(s, "kind") in ("eps", "fabric") and _get(s, "converged")]  # fmt: skip
    W = [w for w in W if w is not None and math.isfinite(w) and w > 0]
    if len(W) < 2:
        return None
    return max(abs(b / a - 1) for a, b in itertools.pairwise(W[-3:]))


def budget(stages, W, W_eta_min_0, mesh: dict, wall_leak) -> dict:
    """Every error relative to W, their root sum of squares, and whether all four were
    measured (``complete``; ``missing`` names the others)."""

    def finite(x):
        return x if isinstance(x, (int, float)) and math.isfinite(x) else None

    W, W0 = finite(W), finite(W_eta_min_0)
    parts = {
        "eps": eps_error(stages),
        "eta_min": abs(W0 / W - 1) if W and W0 is not None else None,
        "mesh": finite(mesh.get("relative")),
        "wall_leak": abs(finite(wall_leak)) if finite(wall_leak) is not None else None,
    }
    known = [v for v in parts.values() if v is not None]
    missing = [k for k, v in parts.items() if v is None]
    return {**parts, "total": math.sqrt(sum(v * v for v in known)) if known else None,
            "complete": not missing, "missing": missing, "mesh_study": mesh}  # fmt: skip


def _get(stage, key):
    return stage[key] if isinstance(stage, dict) else getattr(stage, key)


def describe(u: dict, C=None) -> str:
    """One line: the total and each error, in per cent of W (and C's band with ``C``)."""
    if not u or u.get("total") is None:
        return "numerical error not measured"

    def pc(key):
        v = u.get(key)
        return "not measured" if v is None else f"{100 * v:.2g} %"

    head = f"+- {100 * u['total']:.2g} %"
    if C is not None:
        head = f"C = {C:.4f} +- {C * u['total']:.2g} ({100 * u['total']:.2g} %)"
    if u.get("missing"):
        head += f" (without the {', '.join(u['missing'])} error: not measured)"
    mesh = u.get("mesh_study") or {}
    order = f", order {mesh['order']:.2g}" if mesh.get("order") is not None else ""
    method = mesh.get("method") or ""
    if u.get("mesh") is not None and not method.startswith("three meshes: grid"):
        order += " (" + ("two meshes" if mesh.get("meshes") == 2 else
                         "three meshes outside the asymptotic range") + ")"  # fmt: skip
    return (
        f"{head}: eps {pc('eps')}, eta_min {pc('eta_min')}, mesh {pc('mesh')}"
        f"{order}, wall leak {pc('wall_leak')}"
    )
