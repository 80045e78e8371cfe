"""DEM campaigns: the product of friction, wall friction, seeds, geometries and sizes, each
case its own run directory, skipped when finished and resumed when interrupted.

A campaign directory (a hopperflow result of kind ``dem-campaign``) holds ``plan.json``
(the cases and their inputs), ``cases/NAME.json`` (one case's inputs) and
``cases/NAME/`` (its run directory), and the summary ``campaign.csv`` /
``campaign.json``: one row per case (inputs, W with its error, C with k = 0 and 1.5,
r1/r0, the bulk solids fraction, K and A_rr, and for a wedge Kz) and, per parameter set,
the mean over the seeds with their spread. Each case runs as ``[mpiexec -n R] python -m
hopperflow dem rerun cases/NAME.json --out cases/NAME``, so a crash or a kill ends only
that case, and a signal to the campaign is passed on to it (which checkpoints and stops);
:mod:`hopperflow.campaign` runs the cases, one after another or on Dask workers.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import store
from ..errors import InputError, SolverError
from .inputs import AUTO_RANDOM_FILL_MAX, DEMInputs

KIND = "dem-campaign"


@dataclass(frozen=True)
class Case:
    name: str
    inputs: DEMInputs
    wall: str  # "same" (the wall friction is mu) or the number given


ALLOWED = {float: "numbers", int: "whole numbers", str: "names"}


def parse_list(text: str, option: str, convert=float) -> list:
    """A comma list of an option; an empty, invalid or repeated value is refused (the
    message says what is allowed: ``convert.allowed`` or the kind of ``convert``)."""
    items = [s.strip() for s in str(text).split(",")]
    if any(s == "" for s in items):
        raise InputError(f"{option} {text!r} has an empty value; give a comma list like 0.1,0.3")
    values = []
    for s in items:
        try:
            v = convert(s)
        except ValueError:
            allowed = getattr(convert, "allowed", ALLOWED.get(convert, "values"))
            raise InputError(
                f"{option}: {s!r} is not a valid value; allowed: a comma list of {allowed}"
            ) from None
        if v in values:
            raise InputError(f"{option} {text!r} repeats {s}; give each value once")
        values.append(v)
    return values


def wall_value(s: str):
    """``'same'`` (the wall friction is mu) or a number >= 0."""
    if s == "same":
        return s
    v = float(s)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(s)
    return v


wall_value.allowed = "'same' (the wall friction is mu) and numbers >= 0"


#: The power of the outlet's size that a size sweep's particle count grows with: the
#: hopper's volume below a given r_hat (a cone's ~ D_o^3; a periodic slot of fixed depth
#: in grains, ~ B^2), so that every size fills to the same r1 / r0.
SWEEP_POWER = {"cone": 3, "wedge": 2}


def sweep_sizes(geo: str, grains, outlet: float, particles: int, d: float) -> list:
    """A size sweep's ``(outlet, particles)`` pairs: the outlet ``N d`` for each ``N`` of
    ``grains``, the count scaled from ``particles`` at ``outlet`` by
    :data:`SWEEP_POWER`."""
    return [(N * d, max(1, round(particles * (N * d / outlet) ** SWEEP_POWER[geo])))
            for N in grains]  # fmt: skip


def cases(mu, walls, seeds: int, geometries, particles, outlet_grains=None, **common) -> list[Case]:
    """The product, in the order geometry, particles (or size), mu, wall friction, seed;
    ``common`` are the other DEMInputs fields (``outlet`` is a cone's diameter and a
    wedge's slot, or a mapping ``{geometry: outlet}``). ``outlet_grains`` makes it a size
    sweep: the outlets ``N d`` with the one count of ``particles`` scaled to each
    (:func:`sweep_sizes`), named ``GEO-D{N}d-n{count}-...``, filled alike (``fill='auto'``
    resolved once, for the largest count, so that the fill's method does not change with
    the size)."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= 100:
        raise InputError(f"--seeds must be a whole number in [1, 100]; got {seeds!r}")
    if outlet_grains and len(particles) != 1:
        raise InputError(
            f"--outlet-grains scales one --particles count (the count at the outlet given) "
            f"to each size; got {len(particles)} counts"
        )
    out = []
    for geo in geometries:
        if geo not in ("cone", "wedge"):
            raise InputError(f"unknown geometry {geo!r}; allowed: cone, wedge")
        base = common.get("outlet")
        base = base[geo] if isinstance(base, dict) else base
        kw = dict(common)
        if outlet_grains:
            d = common["particle_diameter"]
            sizes = [(o, n, f"D{N:g}d-") for N, (o, n) in
                     zip(outlet_grains, sweep_sizes(geo, outlet_grains, base, particles[0], d),
                         strict=True)]  # fmt: skip
            if kw.get("fill", "auto") == "auto":  # one fill for every size: the largest's
                most = max(n for _, n, _ in sizes)
                kw["fill"] = "random" if most <= AUTO_RANDOM_FILL_MAX else "pack"
        else:
            sizes = [(base, n, "") for n in particles]
        for (outlet, n, size), m, w, s in itertools.product(sizes, mu, walls, range(1, seeds + 1)):
            wall = None if w == "same" else float(w)
            kw["outlet"] = outlet
            p = DEMInputs(mu=m, geometry=geo, particles=n, seed=s, wall_friction=wall, **kw)
            tag = "same" if w == "same" else f"{w:g}"
            out.append(
                Case(f"{geo}-{size}n{n}-mu{m:g}-w{tag}-s{s}", p, "same" if w == "same" else tag)
            )
    for i, a in enumerate(out):  # 'same' and the number mu spell one wall: one run
        twin = next((b for b in out[:i] if b.inputs.same_run(a.inputs)), None)
        if twin is not None:
            raise InputError(
                f"--wall-friction {twin.wall} and {a.wall} are the same wall at mu = "
                f"{a.inputs.mu:g} (cases {twin.name} and {a.name}); give each wall once"
            )
    return out


# --- the directory ---------------------------------------------------------------------
def plan_of(case_list) -> dict:
    return {"cases": [{"name": c.name, "wall": c.wall, "inputs": c.inputs.to_dict()}
                      for c in case_list]}  # fmt: skip


def claim(out, case_list) -> store.Claim:
    """Check the campaign directory before any work: new, empty, or a campaign whose
    cases are all in this one with the same inputs (this one may add cases: more seeds,
    another friction)."""
    from .reference import refuse_as_output

    refuse_as_output(out)
    claimed = store.claim(out, KIND, what="campaign directory")
    if claimed.holds is not None:
        a = {c["name"]: c["inputs"] for c in _plan(claimed.path).get("cases", [])}
        b = {c.name: c.inputs for c in case_list}
        diff = sorted(k for k in a if k not in b or not _same(a[k], b[k]))
        if diff:
            raise InputError(
                f"{str(claimed.path)!r} holds another campaign (its case {diff[0]} is not in "
                f"this one{' or differs' if diff[0] in b else ''}); give another --out"
            )
    return claimed


def _same(recorded: dict, inputs: DEMInputs) -> bool:
    """Whether a case of the plan (as recorded, perhaps by an earlier version with other
    key names) simulates the run of ``inputs``."""
    try:
        return DEMInputs.from_dict(recorded).same_run(inputs)
    except (InputError, TypeError, ValueError):
        return False


def _plan(d: Path) -> dict:
    try:
        return json.loads((d / "plan.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise InputError(
            f"{str(d)!r}: plan.json is missing or damaged (the cases under cases/ are "
            "untouched); restore it, or give another --out"
        ) from None


def prepare(claimed: store.Claim, case_list, command: list[str]) -> Path:
    d = claimed.path
    (d / "cases").mkdir(parents=True, exist_ok=True)
    plan = {**plan_of(case_list), "command": command}
    if (d / "plan.json").is_file():  # a campaign extended: its commands kept, in order
        old = _plan(d)
        before = old.get("commands", [old["command"]] if "command" in old else [])
        plan["commands"] = [*before, command] if command not in before else before
    else:
        plan["commands"] = [command]
    store.write_text_atomic(d / "plan.json", json.dumps(plan, indent=1) + "\n")
    for c in case_list:
        f = d / "cases" / f"{c.name}.json"
        if not f.is_file():
            store.write_text_atomic(f, json.dumps({"inputs": c.inputs.to_dict()}, indent=1) + "\n")
    _manifest(d, complete=False)
    return d


def _manifest(d: Path, complete: bool) -> None:
    entries = sorted(n for n in ("plan.json", "cases", "campaign.csv", "campaign.json")
                     if (d / n).exists())  # fmt: skip
    store.write_manifest(d, {"kind": KIND, "complete": complete, "entries": entries})


def case_state(run_dir: Path) -> str:
    """``'done'``, ``'partial'`` (something to resume), ``'failed'`` or ``'pending'`` (the
    summary's row of a ``'done'`` case whose results do not load says ``'damaged'``)."""
    m = store.read_manifest(run_dir)
    if m is None:
        return "pending"
    if m.get("complete"):
        return "done"
    if (run_dir / "checkpoints").is_dir():
        return "partial"
    return "failed"


def checked_state(run_dir: Path) -> str:
    """:func:`case_state`, with ``'damaged'`` for a finished case whose results do not
    load (it is never rerun over: what it measured may be mended by hand) and
    ``'clogged'`` for a finished one that clogged."""
    from .result import load

    state = case_state(run_dir)
    if state == "done":
        try:
            res = load(run_dir)
        except InputError:
            return "damaged"
        return "clogged" if res.clogged_at is not None else state
    return state


# --- running ---------------------------------------------------------------------------
def command_for(case_file: Path, run_dir: Path, ranks: int) -> list[str]:
    cmd = [sys.executable, "-m", "hopperflow", "dem", "rerun", str(case_file), "--out",
           str(run_dir), "--json"]  # fmt: skip
    if ranks > 1:
        from shutil import which

        mpiexec = which("mpiexec", path=str(Path(sys.executable).parent)) or "mpiexec"
        cmd = [mpiexec, "-n", str(ranks), *cmd]
    return cmd


# --- the summary -----------------------------------------------------------------------
ROW = ("case", "geometry", "particles", "outlet", "particle_diameter", "mu", "wall",
       "wall_friction", "seed", "status", "W", "W_err", "C", "C_err", "C_no_annulus",
       "r1_hat", "phi_bulk", "bulk_density", "K_bulk",
       "K_bulk_err", "A_rr_bulk", "A_rr_bulk_err", "Kz_bulk", "Kz_bulk_err", "steady",
       "wall_s", "ranks", "clogged_at", "problem")  # fmt: skip
#: A case's states that are results: ``clogged`` a run that stopped where nothing left
#: the outlet for its clog time (its time recorded; never in the means or the fits).
FINISHED = ("done", "clogged")
GROUPED = ("W", "C", "C_no_annulus", "r1_hat", "phi_bulk", "K_bulk", "A_rr_bulk", "Kz_bulk")


def row(case: Case, run_dir: Path, problem: str | None = None) -> dict:
    """The summary's row of a case; ``problem`` is why its last run failed (the row's
    status is then ``failed`` unless the run directory holds a finished run)."""
    from .result import load

    p = case.inputs
    out = dict.fromkeys(ROW)
    out.update(case=case.name, geometry=p.geometry, particles=p.particles, outlet=p.outlet,
               particle_diameter=p.particle_diameter, mu=p.mu, wall=case.wall,
               wall_friction=p.mu_wall, seed=p.seed, status=case_state(run_dir))  # fmt: skip
    if out["status"] != "done":
        if problem is not None:
            out.update(status="failed", problem=problem)
        return out
    try:
        res = load(run_dir)
    except InputError as exc:  # kept as it is, never rerun over: the row says why
        out.update(status="damaged", problem=str(exc))
        return out
    b = res.to_json()["bulk"] or {}
    out.update(W=res.W, W_err=res.W_err, C=res.C, C_err=res.C_err, C_no_annulus=res.C_no_annulus,
               r1_hat=res.r1_hat, phi_bulk=res.phi_bulk, bulk_density=res.bulk_density,
               K_bulk=b.get("K"),
               K_bulk_err=b.get("K_err"), A_rr_bulk=b.get("A_rr"),
               A_rr_bulk_err=b.get("A_rr_err"), steady=res.steady,
               wall_s=res.timings.get("wall_s"), ranks=res.timings.get("ranks"))  # fmt: skip
    if p.geometry == "wedge":
        out.update(Kz_bulk=b.get("K3"), Kz_bulk_err=b.get("K3_err"))
    if res.clogged_at is not None:
        out.update(status="clogged", clogged_at=res.clogged_at)
    return out


def groups(rows: list[dict]) -> list[dict]:
    """Per parameter set (geometry, particles, mu, wall): the seeds' mean and spread
    (standard deviation) of each quantity, over the finished cases."""
    out = {}
    for r in rows:
        key = (r["geometry"], r["particles"], r["mu"], r["wall"])
        out.setdefault(key, []).append(r)
    result = []
    for (geo, n, mu, wall), rs in out.items():
        done = [r for r in rs if r["status"] == "done"]
        g = {"geometry": geo, "particles": n, "mu": mu, "wall": wall, "seeds": len(rs),
             "finished": len(done),
             "clogged": sum(r["status"] == "clogged" for r in rs)}  # fmt: skip
        for q in GROUPED:
            v = np.array([r[q] for r in done if r[q] is not None], dtype=float)
            g[q] = float(v.mean()) if v.size else None
            g[q + "_spread"] = float(v.std(ddof=1)) if v.size > 1 else None
        result.append(g)
    return result


def beverloo_fits(rows: list[dict], case_list) -> list[dict]:
    """Per geometry, mu and wall with finished runs at three or more outlet sizes (a size
    sweep): Beverloo's C and k fitted to their rates, each with its measured bulk density
    and weighted by its error (:func:`hopperflow.correlations.fit_beverloo`; a wedge's
    rates are through its periodic depth, the slot form's length). Runs that did not
    finish, and those that clogged (their times in ``clogged``), are not in the fit; the
    runs left out are named."""
    from ..correlations import fit_beverloo

    depth = {c.name: c.inputs.slot for c in case_list if c.inputs.geometry == "wedge"}
    sets = {}
    for r in rows:
        sets.setdefault((r["geometry"], r["mu"], r["wall"]), []).append(r)
    out = []
    for (geo, mu, wall), rs in sets.items():
        if len({r["outlet"] for r in rs}) < 3:
            continue
        ok = [r for r in rs if r["status"] == "done" and r["W"] and r["bulk_density"]]
        fit = {"geometry": geo, "mu": mu, "wall": wall, "runs": len(ok),
               "sizes": sorted({r["outlet"] / r["particle_diameter"] for r in ok}),
               "left_out": sorted({r["case"] for r in rs} - {r["case"] for r in ok}),
               "clogged": {r["case"]: r["clogged_at"] for r in rs
                           if r["status"] == "clogged"}}  # fmt: skip
        try:
            f = fit_beverloo(
                [r["outlet"] for r in ok], [r["W"] for r in ok], ok[0]["particle_diameter"],
                [r["bulk_density"] for r in ok], geometry=geo,
                W_err=[r["W_err"] for r in ok] if all(r["W_err"] for r in ok) else None,
                length=depth.get(ok[0]["case"], 1.0),
            )  # fmt: skip
            fit.update(f.as_dict(), geometry=geo)
        except (InputError, SolverError, IndexError) as exc:  # the summary is still written
            fit["problem"] = str(exc) if str(exc) else "no finished runs"
        out.append(fit)
    return out


def write_summary(d: Path, case_list, problems: dict | None = None) -> dict:
    """Write ``campaign.csv`` and ``campaign.json`` (``problems``: why a case's last run
    failed, by name) and return the summary: the rows, the seeds' groups and, for a size
    sweep, the Beverloo fits (:func:`beverloo_fits`)."""
    problems = problems or {}
    rows = [row(c, d / "cases" / c.name, problems.get(c.name)) for c in case_list]
    data = {"cases": rows, "groups": groups(rows), "beverloo": beverloo_fits(rows, case_list)}
    store.write_text_atomic(d / "campaign.json", json.dumps(data, indent=1, allow_nan=False) + "\n")
    cols = {k: [_cell(r[k]) for r in rows] for k in ROW}
    store.write_text_atomic(d / "campaign.csv", _table(cols))
    _manifest(d, complete=all(r["status"] in FINISHED for r in rows))
    return data


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _table(cols: dict) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    for i in range(len(next(iter(cols.values())))):
        w.writerow([cols[k][i] for k in cols])
    return buf.getvalue()


__all__ = ["KIND", "Case", "cases", "claim", "groups", "parse_list", "prepare", "write_summary"]
