"""Does the 2-D continuum solver converge wherever it is asked? The standard matrix: every
model (mu(I), the microstructural model with and without NSD at mu = 0.1, 0.3, 1.0), cone
and wedge, no-slip walls and Coulomb walls at mu_w = 0 and mu_w = mu (mu(I): 0.3), in the
DEM runs' hopper (D_o = B = 8 d, d = 4 mm) and a tall one (H = 5 D_o).

    python benchmarks/continuum_matrix.py [--mesh-factor 1] [--out matrix.json]
        [--hoppers dem,tall] [--geometries cone,wedge] [--models mu-i,nsd,no-nsd]
        [--only PATTERNS [--again]] [--table | --findings]

Needs Python >= 3.12 and the continuum extra. A campaign, not a test: each case is solved
in this process with :func:`hopperflow.continuum.solve` (the default eps schedule and
mesh study; ``--mesh-factor`` coarsens the mesh, 2 is the CI's coarse matrix), its row
written to ``--out`` as it comes (a case already there is not solved again), and the
table printed: converged or not, C with its uncertainty, the eps reached, the Newton
iterations and the solver's time; ``--findings`` prints, from the same rows, C by wall
condition beside the radial model's C of the same hopper, with the shares of the radial
model's over-prediction due to the computed flow and to the walls. ``--only`` picks
cases by their keys (``--again`` solves them anew); each row records the commit it was
solved at. Nothing is tuned: the tables are what comes out.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import re
import subprocess
import time
from pathlib import Path

HOPPERS = {
    "dem": dict(alpha_deg=30.0, outlet=0.032, height=0.036, particle_diameter=0.004, phi=0.56),
    "tall": dict(alpha_deg=30.0, outlet=0.032, height=0.16, particle_diameter=0.004, phi=0.56),
}
MUS = (0.1, 0.3, 1.0)
MU_I_WALL = 0.3


def cases(hoppers, geometries, models):
    for hop in hoppers:
        for geo in geometries:
            for model in models:
                for mu in (None,) if model == "mu-i" else MUS:
                    for wall in ("no-slip", "smooth", "rough"):
                        tag = "mu-i" if mu is None else f"{model}/mu{mu:g}"
                        yield f"{hop}/{geo}/{tag}/{wall}", (hop, geo, model, mu, wall)


def inputs_of(hop, geo, model, mu, wall, factor=1.0):
    from hopperflow.continuum import ContinuumInputs

    kw = dict(HOPPERS[hop], geometry=geo)
    if wall != "no-slip":
        mw = 0.0 if wall == "smooth" else (MU_I_WALL if mu is None else mu)
        kw.update(wall="coulomb", wall_friction=mw)
    if model != "mu-i":
        kw.update(model=model, mu=mu)
    P = ContinuumInputs(**kw)
    if factor != 1.0:
        import dataclasses

        P = dataclasses.replace(P, mesh_size=P.h_outlet * factor, mesh_study=None)
    return P


def row_of(res, seconds) -> dict:
    u = res.uncertainty or {}
    done = [s for s in res.stages if s["converged"] and s["kind"] != "stokes"]
    return {
        "converged": res.converged,
        "status": res.status,
        "C": res.C,
        "C_last": done[-1]["C"] if done else None,
        "C_eta_min_0": res.eta_min_extrapolated.get("C"),
        "uncertainty": u,
        "eps": res.eps_final,
        "methods": sorted({s.get("method") or "" for s in done} - {""}),
        "newton": sum(s["newton_iterations"] for s in res.stages),
        "dofs": res.dofs,
        "rigid_fraction": (res.rigid_fraction or {}).get("fraction"),
        "radial_C": {k: v.get("C") for k, v in res.radial_models.items()},
        "solve_s": res.timings.get("solve_s"),
        "mesh_study_s": res.timings.get("mesh_study_s"),
        "wall_s": seconds,
    }


def table(done) -> str:
    """Converged or not; C (the last converged stage's in brackets where the solve did
    not converge) with its measured error; the eps reached; where the continuation
    stopped short (eps, eta_min); how the stages converged;
    Newton iterations, dofs, the solve's and the mesh study's time, the commit (– for
    rows from before it was recorded)."""
    head = ("| case | converged | C | error [%] | eps | stopped at | by | Newton | dofs "
            "| solve [s] | mesh study [s] | commit |")  # fmt: skip
    rows = [head, "|" + "---|" * 12]
    for key, r in done.items():
        total = (r.get("uncertainty") or {}).get("total") if r.get("converged") else None
        err = "–" if total is None else f"{100 * total:.2g}"
        if r.get("converged"):
            c = f"{r['C']:.4f}"
        else:
            c = "–" if r.get("C_last") is None else f"[{r['C_last']:.4f}]"
        rows.append(
            f"| {key} | {'yes' if r['converged'] else 'NO'} | {c} | {err} | "
            f"{r.get('eps', '–')} | {_stopped(r)} | {', '.join(r.get('methods') or []) or '–'} | "
            f"{r.get('newton', '–')} | {r.get('dofs', '–')} | "
            f"{(r.get('solve_s') or 0):.0f} | {(r.get('mesh_study_s') or 0):.0f} | "
            f"{r.get('commit') or '–'} |"
        )
    ok = sum(r["converged"] for r in done.values())
    rows.append(f"\n{ok} of {len(done)} converged.")
    return "\n".join(rows)


def _stopped(r) -> str:
    """Where a converged solve's continuation stopped short, from its status: ``eps 0.01``
    (its eps stages), ``eta_min 0.0025`` (its halvings); – where neither did."""
    said = re.findall(r"(eps|eta_min) stopped at ([0-9.e+-]+)", r.get("status") or "")
    return ", ".join(f"{k} {v}" for k, v in said) if r.get("converged") and said else "–"


def _c(r) -> str:
    """C (k = 0) with its measured error; [C] the last converged stage of a solve that
    did not converge; – where there is no row."""
    if not r:
        return "–"
    if not r.get("converged"):
        return "–" if r.get("C_last") is None else f"[{r['C_last']:.3f}]"
    total = (r.get("uncertainty") or {}).get("total")
    return f"{r['C']:.3f}" + ("" if total is None else f" ± {r['C'] * total:.2g}")


def _share(a, b) -> str:
    """1 - C(a)/C(b) in per cent, both converged."""
    ok = a and b and a.get("converged") and b.get("converged")
    return f"{100 * (1 - a['C'] / b['C']):+.0f} %" if ok else "–"


def findings(done) -> str:
    """The findings: per hopper and geometry, C of each model with smooth walls (the
    radial model's own condition), Coulomb walls at mu_w = mu and no-slip walls, the
    radial model's C of the same hopper, and the two shares of the radial model's
    over-prediction: the computed flow's (1 - C_smooth / C_radial) and the walls'
    (1 - C_rough / C_smooth)."""
    head = ("| hopper | geometry | model | mu | C smooth | C mu_w = mu | C no-slip | radial C "
            "| computed flow: 1 - smooth/radial | walls: 1 - rough/smooth |")  # fmt: skip
    rows = [head, "|" + "---|" * 10]
    for hop in HOPPERS:
        for geo in ("cone", "wedge"):
            for model in ("nsd", "no-nsd", "mu-i"):
                for mu in (None,) if model == "mu-i" else MUS:
                    tag = "mu-i" if mu is None else f"{model}/mu{mu:g}"
                    r = {
                        w: done.get(f"{hop}/{geo}/{tag}/{w}")
                        for w in ("smooth", "rough", "no-slip")
                    }
                    if not any(r.values()):
                        continue
                    any_row = next(v for v in r.values() if v)
                    radial = (any_row.get("radial_C") or {}).get(model)
                    rad = {"converged": True, "C": radial} if radial else None
                    mu_text = "–" if mu is None else f"{mu:g}"
                    rows.append(
                        f"| {hop} | {geo} | {'mu(I)' if mu is None else model} | {mu_text} | "
                        f"{_c(r['smooth'])} | {_c(r['rough'])} | {_c(r['no-slip'])} | "
                        f"{'–' if radial is None else f'{radial:.3f}'} | "
                        f"{_share(r['smooth'], rad)} | {_share(r['rough'], r['smooth'])} |"
                    )
    rows.append("\n[C]: did not converge (its last converged stage's C); C ± its measured "
                "numerical error (eps, eta_min, mesh, wall leak); mu(I)'s rough wall is "
                f"mu_w = {MU_I_WALL:g}.")  # fmt: skip
    return "\n".join(rows)


def _commit() -> str | None:
    """The checkout's commit the row was solved at (None outside a git checkout)."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent, check=True)  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip() or None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh-factor", type=float, default=1.0)
    ap.add_argument("--out", default="continuum_matrix.json")
    ap.add_argument("--hoppers", default="dem,tall")
    ap.add_argument("--geometries", default="cone,wedge")
    ap.add_argument("--models", default="mu-i,nsd,no-nsd")
    ap.add_argument("--only", default="",
                    help="only the cases whose key matches one of these comma-separated "
                    "patterns (fnmatch: 'dem/wedge/*,tall/*/nsd/mu1/*')")  # fmt: skip
    ap.add_argument("--again", action="store_true",
                    help="solve the cases selected again, replacing their rows")  # fmt: skip
    ap.add_argument("--table", action="store_true", help="only print the table of --out")
    ap.add_argument("--findings", action="store_true",
                    help="only print the findings table of --out")  # fmt: skip
    a = ap.parse_args()
    from hopperflow.continuum import solve

    store = Path(a.out)
    done = json.loads(store.read_text()) if store.exists() else {}
    todo = cases(a.hoppers.split(","), a.geometries.split(","), a.models.split(","))
    if a.findings:
        print(findings(done))
        return
    only = [p for p in a.only.split(",") if p]
    for key, case in [] if a.table else todo:
        if only and not any(fnmatch.fnmatchcase(key, p) for p in only):
            continue
        if key in done and not a.again:
            continue
        t0 = time.perf_counter()
        try:
            res = solve(inputs_of(*case, factor=a.mesh_factor), fields=False)
        except Exception as exc:  # a case that does not converge is a row that says so
            res = getattr(exc, "result", None)
            if res is None:
                done[key] = {"converged": False, "status": f"failed: {exc}"}
        if res is not None:
            done[key] = row_of(res, time.perf_counter() - t0)
        done[key]["commit"] = _commit()
        print(f"{key}: {done[key]['status'][:100]}, {time.perf_counter() - t0:.0f} s", flush=True)
        store.write_text(json.dumps(done, indent=1) + "\n")
    print(table(done))


if __name__ == "__main__":
    main()
