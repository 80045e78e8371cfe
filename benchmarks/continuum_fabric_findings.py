"""The findings of docs/validation/continuum_fabric.md: C of the 2-D continuum solve with
the microstructural model (with and without NSD, mu = 0.1, 0.3, 1.0, no-slip and Coulomb
walls at mu_w = mu) in the DEM runs' hopper and in a tall one near the paper's
r_hat1 = 10, beside the radial models of the same hopper and the 2-D mu(I) solve.

    python benchmarks/continuum_fabric_findings.py [--out docs/_static/continuum_fabric]
        [--hoppers dem,tall] [--dem RUN ...]

A campaign, not a test: about an hour on one core. Every case is solved in this process
with :func:`hopperflow.continuum.solve` (default mesh and eps schedule, the mesh study at
twice the mesh size); results go to ``OUT/findings.json`` as they come (a case already
there is not solved again), the table to ``OUT/findings.md``, and the axis profiles of
the DEM runs' hopper at mu = 0.3 (Coulomb walls, mu_w = 0.3, beside the DEM runs given
with ``--dem``) to ``OUT/axis_mu0.3.png``. Nothing is tuned: the table is what comes out.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

#: The hoppers: the DEM runs' (30-degree cone, D_o = 8 d = 32 mm, d = 4 mm, the
#: 3000-particle fill of 36 mm, phi = 0.56 as measured there) and a tall one whose top
#: lies at r_hat1 = 10 on the axis.
HOPPERS = {
    "dem": dict(alpha_deg=30.0, outlet=0.032, height=0.036, particle_diameter=0.004, phi=0.56),
    "tall": dict(alpha_deg=30.0, outlet=0.032, height=0.2923, particle_diameter=0.004, phi=0.56),
}
MUS = (0.1, 0.3, 1.0)


def cases(hoppers):
    """Every case, mu = 0.3 (the DEM runs' grains) and mu(I) first, so that a campaign cut
    short has the comparison with the DEM runs."""
    for hop in hoppers:
        for mu in (0.3, None, 1.0, 0.1):
            for model in ("nsd", "no-nsd") if mu is not None else ("mu-i",):
                for wall in ("no-slip", "coulomb"):
                    if mu is None:
                        yield f"{hop}/mu-i/{wall}", hop, "mu-i", 0.3, wall
                    else:
                        yield f"{hop}/{model}/mu{mu:g}/{wall}", hop, model, mu, wall


def inputs_of(hop, model, mu, wall):
    from hopperflow.continuum import ContinuumInputs

    kw = dict(HOPPERS[hop])
    if wall == "coulomb":
        kw.update(wall="coulomb", wall_friction=mu)
    if model != "mu-i":
        kw.update(model=model, mu=mu)
    return ContinuumInputs(**kw)


def solve_case(hop, model, mu, wall, out_dir=None, dem=()):
    from hopperflow.continuum import solve

    return solve(inputs_of(hop, model, mu, wall), out_dir, dem=dem)


def failed_row(exc, P) -> dict:
    """A solve that did not converge: what failed, and the last converged stage's W and C
    (the eps or eta_min stage it reached), beside the radial models of the same hopper."""
    from hopperflow.continuum import comparisons

    done = [s for s in getattr(exc, "stages", []) if s.converged and s.kind != "stokes"]
    last = done[-1] if done else None
    radial = comparisons.radial_models(P)
    return {
        "converged": False,
        "status": f"failed: {exc}",
        "C": None,
        "W_last": last.W if last else None,
        "C_last": last.C if last else None,
        "stage_last": {"kind": last.kind, "eps": last.eps, "eta_min": last.eta_min}
        if last
        else None,
        "radial_C": {k: v["json"]["C"] for k, v in radial.items()},
    }


def row_of(res) -> dict:
    return {
        "W": res.W,
        "C": res.C,
        "C_eta_min_0": res.eta_min_extrapolated.get("C"),
        "converged": res.converged,
        "status": res.status,
        "dofs": res.dofs,
        "eps": [s["eps"] for s in res.stages if s["kind"] == "eps" and s["converged"]][-1:],
        "mesh_study": res.mesh_study,
        "rigid_fraction": res.rigid_fraction,
        "radial_C": {k: v["C"] for k, v in res.radial_models.items()},
        "r1": next(iter(res.radial_models.values()))["r1"] if res.radial_models else None,
        "solve_s": res.timings.get("solve_s"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/_static/continuum_fabric")
    ap.add_argument("--hoppers", default="dem,tall")
    ap.add_argument("--dem", nargs="*", default=[])
    ap.add_argument("--table", action="store_true", help="only write the table of OUT")
    ap.add_argument(
        "--retry-failed",
        action="store_true",
        help="solve the cases that failed again (to record their last stage)",
    )
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / "findings.json"
    done = json.loads(store.read_text()) if store.exists() else {}
    if a.retry_failed:  # solved again with this script, which keeps their last stage
        done = {k: v for k, v in done.items() if v.get("converged") or v.get("C") is not None}
    if a.table:
        (out / "findings.md").write_text(table(done))
        print(table(done))
        return
    for key, hop, model, mu, wall in cases(a.hoppers.split(",")):
        if key in done:
            continue
        t0 = time.perf_counter()
        try:
            done[key] = row_of(solve_case(hop, model, mu, wall))
        except Exception as exc:  # a case that does not converge is reported as such
            done[key] = failed_row(exc, inputs_of(hop, model, mu, wall))
        print(f"{key}: C = {done[key]['C']} ({done[key]['status'][:60]}), "
              f"{time.perf_counter() - t0:.0f} s", flush=True)  # fmt: skip
        store.write_text(json.dumps(done, indent=1) + "\n")
    if "dem" in a.hoppers.split(",") and a.dem:  # the figures need the DEM run they draw
        _axis_figure(out, a.dem)
    (out / "findings.md").write_text(table(done))
    print(table(done))


def _axis_figure(out: Path, dem_dirs) -> None:
    import shutil
    import tempfile

    from hopperflow.dem import load

    runs = tuple(load(d) for d in dem_dirs)
    with tempfile.TemporaryDirectory() as tmp:
        solve_case("dem", "nsd", 0.3, "coulomb", Path(tmp) / "r", dem=runs)
        shutil.copy(Path(tmp) / "r" / "axis_profiles.png", out / "axis_mu0.3.png")
        shutil.copy(Path(tmp) / "r" / "fields.png", out / "fields_mu0.3.png")


def _c(row, key="C"):
    v = row.get(key) if row else None
    if key == "C" and v is None and isinstance((row or {}).get("C_last"), float):
        return f"[{row['C_last']:.3f}]"  # a solve that did not converge: its last stage
    return f"{v:.3f}" if isinstance(v, float) else "–"


def _ratio(row, name):
    """The continuum's C over the radial model's of the same hopper (both k = 0)."""
    v = ((row or {}).get("radial_C") or {}).get(name)
    c = (row or {}).get("C")
    if c is None and isinstance((row or {}).get("C_last"), float) and v:
        return f"[{row['C_last'] / v:.2f}]"
    return f"{c / v:.2f}" if isinstance(c, float) and v else "–"


def _study(row):
    study = (row or {}).get("mesh_study") or []
    if len(study) > 1 and study[0].get("W") and study[1].get("W"):
        return f"{study[1]['W'] / study[0]['W']:.3f}"
    return "–"


def _rigid(row):
    rf = (row or {}).get("rigid_fraction") or {}
    return f"{rf['fraction']:.3f}" if isinstance(rf.get("fraction"), float) else "–"


def table(done) -> str:
    """The findings: C (k = 0 forms) of the continuum solve (at the default eta_min, and
    extrapolated to eta_min -> 0), the radial model of the same hopper at its own r_hat1,
    their ratio, W at 2h over W at h, the near-rigid fraction; then mu(I)."""
    lines = [
        "| hopper | mu | walls | model | continuum C (eta_min -> 0) | radial C | continuum / "
        "radial | W(2h) / W(h) | near-rigid fraction | status |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for hop in HOPPERS:
        for mu in MUS:
            for wall in ("no-slip", "coulomb"):
                w = "no-slip" if wall == "no-slip" else f"Coulomb, mu_w = {mu:g}"
                for model in ("nsd", "no-nsd"):
                    n = done.get(f"{hop}/{model}/mu{mu:g}/{wall}")
                    if n is None:
                        continue
                    lines.append(
                        f"| {hop} | {mu:g} | {w} | {model} | {_c(n)} ({_c(n, 'C_eta_min_0')}) | "
                        f"{_radial(n, model)} | {_ratio(n, model)} | {_study(n)} | {_rigid(n)} "
                        f"| {_status(n)} |"
                    )
        for wall in ("no-slip", "coulomb"):
            n = done.get(f"{hop}/mu-i/{wall}")
            if n is None:
                continue
            w = "no-slip" if wall == "no-slip" else "Coulomb, mu_w = 0.3"
            lines.append(
                f"| {hop} | – | {w} | mu(I) | {_c(n)} ({_c(n, 'C_eta_min_0')}) | "
                f"{_radial(n, 'mu-i')} | {_ratio(n, 'mu-i')} | – | – | {_status(n)} |"
            )
    lines.append("")
    lines.append(
        "[C]: a solve that did not converge, its last converged stage's C (the status says "
        "which stage failed); C (eta_min -> 0) only where the halvings all converged."
    )
    return "\n".join(lines) + "\n"


def _status(row) -> str:
    s = (row or {}).get("status") or "–"
    return s if len(s) < 60 else s[:57] + "..."


def _radial(row, name):
    v = ((row or {}).get("radial_C") or {}).get(name)
    return f"{v:.3f}" if v is not None else "–"


if __name__ == "__main__":
    sys.exit(main())
