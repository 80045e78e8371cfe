"""A continuum solve's result: numbers, axis profiles, figures, the output directory.

Numpy and matplotlib only: a result written by the solver (Python >= 3.12 with the
continuum extra) can be read and drawn anywhere.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..store import open_result
from .inputs import ContinuumInputs
from .validate import check_result


def well_posed_window(mu_s: float, mu_2: float, I0: float):
    """The inertial numbers ``(I_lo, I_hi)`` between which mu(I) is well posed.

    Barker, Schaeffer, Bohorquez & Gray (J. Fluid Mech. 779, 794, 2015,
    doi:10.1017/jfm.2015.412): the incompressible mu(I) equations are ill posed where
    ``4 C^2 - 4 C + mu^2 (1 - C/2)^2 > 0`` with ``C = I mu'(I) / mu(I)``, which happens as
    ``I -> 0`` and ``I -> inf``. Returns ``None`` when no I is well posed.

    Examples
    --------
    >>> lo, hi = well_posed_window(0.38, 0.64, 0.279)   # Jop et al.'s glass beads
    >>> round(lo, 3), round(hi, 2)
    (0.019, 0.86)
    """
    inertial = np.logspace(-8, 4, 24001)
    q = barker_q(inertial, mu_s, mu_2, I0)
    ok = q < 0
    if not ok.any():
        return None
    i, j = int(np.argmax(ok)), len(ok) - 1 - int(np.argmax(ok[::-1]))
    return float(inertial[i]), float(inertial[j])


def barker_q(inertial, mu_s, mu_2, I0):
    """``4 C^2 - 4 C + mu^2 (1 - C/2)^2``, ``C = I mu'/mu``: positive where ill posed."""
    x = np.asarray(inertial, dtype=float)
    mu = mu_s + (mu_2 - mu_s) * x / (x + I0)
    dmu = (mu_2 - mu_s) * I0 / (x + I0) ** 2
    C = x * dmu / mu
    return 4 * C**2 - 4 * C + mu**2 * (1 - C / 2) ** 2


@dataclass
class ContinuumResult:
    """What a continuum solve gives (see :func:`hopperflow.continuum.solve`)."""

    inputs: ContinuumInputs
    W: float | None
    C: float | None
    converged: bool
    eta_min_extrapolated: dict
    mass_balance_rel: float | None
    wall_flux_rel: float | None
    dofs: int
    cells: int
    ranks: int
    stages: list
    axis_profiles: dict
    ill_posed_fraction: dict
    timings: dict
    versions: dict
    status: str
    notes: list = field(default_factory=list)
    rigid_fraction: dict | None = None
    mesh_study: list = field(default_factory=list)
    radial_models: dict = field(default_factory=dict)
    #: the measured numerical errors of W, each relative to W (:mod:`.uncertainty`)
    uncertainty: dict = field(default_factory=dict)

    @property
    def model(self) -> str:
        return self.inputs.model

    @property
    def eps_final(self) -> float | None:
        """The last eps the continuation converged at."""
        eps = [s["eps"] for s in self.stages if s["kind"] == "eps" and s["converged"]]
        return eps[-1] if eps else None

    @property
    def W_per_length(self):
        return self.W if self.inputs.geometry == "wedge" else None

    def to_json(self) -> dict:
        return {
            "inputs": self.inputs.to_dict(),
            "W": self.W,
            "W_units": "kg/(s m)" if self.inputs.geometry == "wedge" else "kg/s",
            "C": self.C,
            "converged": self.converged,
            "eta_min_extrapolated": self.eta_min_extrapolated,
            "mass_balance_rel": self.mass_balance_rel,
            "wall_flux_rel": self.wall_flux_rel,
            "dofs": self.dofs,
            "cells": self.cells,
            "mesh_size": self.inputs.h_outlet,
            "ranks": self.ranks,
            "stages": self.stages,
            "axis_profiles": {k: [float(x) for x in v] for k, v in self.axis_profiles.items()},
            "ill_posed_fraction": self.ill_posed_fraction,
            "timings": self.timings,
            "versions": self.versions,
            "status": self.status,
            "notes": list(self.notes),
            "model": self.inputs.model,
            "rigid_fraction": self.rigid_fraction,
            "mesh_study": [dict(row) for row in self.mesh_study],
            "radial_models": {
                name: {k: _plain(v) for k, v in m.items()} for name, m in self.radial_models.items()
            },
            "uncertainty": self.uncertainty,
        }

    @classmethod
    def from_json(cls, data: dict) -> ContinuumResult:
        """A result from its JSON, unchecked (:func:`load` checks a stored one first)."""
        return cls(
            inputs=ContinuumInputs.from_dict(data["inputs"]),
            W=data["W"],
            C=data["C"],
            converged=data["converged"],
            eta_min_extrapolated=data["eta_min_extrapolated"],
            mass_balance_rel=data["mass_balance_rel"],
            wall_flux_rel=data["wall_flux_rel"],
            dofs=data["dofs"],
            cells=data["cells"],
            ranks=data["ranks"],
            stages=data["stages"],
            axis_profiles={k: np.asarray(v, dtype=float) for k, v in data["axis_profiles"].items()},
            ill_posed_fraction=data["ill_posed_fraction"],
            timings=data["timings"],
            versions=data["versions"],
            status=data["status"],
            notes=data.get("notes", []),
            rigid_fraction=data.get("rigid_fraction"),
            mesh_study=list(data.get("mesh_study") or []),
            radial_models={
                name: {
                    k: (np.asarray(v, dtype=float) if isinstance(v, list) else v)
                    for k, v in m.items()
                }
                for name, m in (data.get("radial_models") or {}).items()
            },
            uncertainty=dict(data.get("uncertainty") or {}),
        )


def _plain(v):
    return [float(x) for x in v] if isinstance(v, np.ndarray) else v


#: The kind of result directory (:mod:`hopperflow.store`).
KIND = "continuum"
#: The entries a continuum output directory may hold.
ENTRIES = ("result.json", "axis_profiles.csv", "axis_profiles.png", "fields.png", "fields.bp",
           "field_grid.csv")  # fmt: skip
#: Every other point of the figures' grid goes into ``field_grid.csv``.
GRID_STRIDE = 2
#: The keys that make a ``result.json`` a continuum result (written before manifests).
_SIGNATURE = ("inputs", "W", "C", "converged", "eta_min_extrapolated", "stages", "axis_profiles")
_DEM_FILES = ("result.json", "timeseries.csv", "profiles.csv")


def legacy(directory) -> dict | None:
    """The manifest a result directory written before manifests would have had: a
    continuum result (``result.json`` with the continuum keys), or a DEM run directory
    (refused by a continuum claim as a result of another kind)."""
    d = Path(directory)
    if all((d / f).is_file() for f in _DEM_FILES):
        return {"kind": "dem-run", "complete": None, "entries": list(_DEM_FILES)}
    try:
        data = json.loads((d / "result.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if isinstance(data, dict) and all(k in data for k in _SIGNATURE):
        return {"kind": KIND, "complete": None, "entries": [e for e in ENTRIES if (d / e).exists()]}
    return None


def _legacy_to_read(directory) -> dict | None:
    """:func:`legacy`, and any ``result.json`` read as a continuum result (its content
    then checked field by field): lenient, as a claim to write is not."""
    held = legacy(directory)
    if held is None and (Path(directory) / "result.json").is_file():
        return {"kind": KIND, "complete": None, "entries": ["result.json"]}
    return held


def load(directory) -> ContinuumResult:
    """Read ``result.json`` of a continuum output directory, checked (a damaged or edited
    file is refused naming the file and the field)."""
    open_result(directory, KIND, what="continuum output directory", legacy=_legacy_to_read)
    path = Path(directory) / "result.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{str(path)!r} is not a readable JSON file ({exc})") from None
    return ContinuumResult.from_json(check_result(data, path))


def axis_profiles(samples: dict, z, inputs: ContinuumInputs) -> dict:
    """Radial-theory profiles along the axis from sampled Cartesian stresses.

    On the axis the spherical (cone) or cylindrical (wedge) directions from the virtual
    apex are ``e_r = z`` and ``e_theta = x``: ``sigma_rr = s_zz``, ``sigma_thth = s_xx``,
    ``K = sigma_thth / sigma_rr``, ``f = (K - 1)/(2 sqrt K)`` and
    ``sigma_rr_hat = sigma_rr / (rho_p g r0)`` as in the radial solutions, at
    ``r_hat = (z + apex depth) / r0``; rows where ``sigma_rr <= 0`` (the free fall over the
    outlet) carry no K.
    """
    P = inputs
    z = np.asarray(z, dtype=float)
    srr, stt = samples["szz"], samples["sxx"]
    ok = np.isfinite(srr) & np.isfinite(stt) & (srr > 0) & (stt > 0)
    r_hat = (z + P.apex_depth) / P.r0
    K = np.where(ok, stt / np.where(ok, srr, 1.0), np.nan)
    f = (K - 1) / (2 * np.sqrt(K))
    prof = {
        "r_hat": r_hat[ok],
        "z": z[ok],
        "sigma_rr": srr[ok],
        "sigma_thth": stt[ok],
        "sigma_rr_hat": srr[ok] / (P.density * P.g * P.r0),
        "K": K[ok],
        "f": f[ok],
        "I": samples["I"][ok],
        "u_z": samples["uz"][ok],
        "p": samples["p"][ok],
    }
    if "fluidity" in samples:  # the nonlocal fluidity, its length and the rate it is of
        for key in ("fluidity", "xi", "gamma"):
            prof[key] = samples[key][ok]
    if "phi" in samples:  # the dilatancy's solids fraction
        prof["phi"] = samples["phi"][ok]
    if "A_zz" in samples:  # the microstructural model: its fabric and friction on the axis
        prof["A_rr"] = samples["A_zz"][ok]
        prof["A_33"] = samples["A_33"][ok]
        prof["A_S"] = samples["A_S"][ok]
        prof["eta"] = samples["eta"][ok]
    return prof


def profiles_csv(prof: dict) -> str:
    """The axis profiles as CSV (one column each, full precision)."""
    names = list(prof)
    rows = [",".join(names)]
    rows += [",".join(repr(float(prof[n][i])) for n in names) for i in range(len(prof[names[0]]))]
    return "\n".join(rows) + "\n"


def grid_csv(grid: dict) -> str:
    """The fields on the figures' regular x-z grid of the half domain (every
    ``GRID_STRIDE``-th point each way; x from the axis, z above the outlet, both in m; SI
    units; empty outside the hopper), one row a point, 6 significant digits."""
    names = ["x", "z", *(n for n in grid if n not in ("x", "z"))]
    cols = [np.asarray(grid[n])[::GRID_STRIDE, ::GRID_STRIDE].ravel() for n in names]
    rows = [",".join(names)]
    for i in range(cols[0].size):
        rows.append(",".join("" if not np.isfinite(c[i]) else f"{c[i]:.6g}" for c in cols))
    return "\n".join(rows) + "\n"


def load_grid(directory) -> dict | None:
    """``field_grid.csv`` of a continuum output directory as 2-D arrays (``x``, ``z`` [m]
    and each field, NaN outside the hopper), or None where the solve wrote none (an
    earlier version, or no converged stage); a damaged file is refused."""
    path = Path(directory) / "field_grid.csv"
    if not path.is_file():
        return None
    bad = f"{str(path)!r} is damaged or was edited"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
        names = lines[0].split(",")
        rows = [[float(v) if v else math.nan for v in line.split(",")] for line in lines[1:]]
        data = np.array(rows, dtype=float)
    except (OSError, UnicodeDecodeError, ValueError, IndexError):
        raise InputError(f"{bad} (not a table of numbers)") from None
    if names[:2] != ["x", "z"] or data.ndim != 2 or data.shape[1] != len(names) or not len(data):
        raise InputError(f"{bad} (its columns: x, z and the fields, one row a point)")
    x, z = data[:, 0], data[:, 1]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z)) and np.all(np.isfinite(
            data[:, 2:][~np.isnan(data[:, 2:])]))):  # fmt: skip
        raise InputError(f"{bad} (x and z must be numbers, the fields numbers or empty)")
    nx = int(np.count_nonzero(z == z[0]))
    if nx < 2 or len(x) % nx or not np.allclose(x[:nx], np.unique(x)):
        raise InputError(f"{bad} (not a regular grid)")
    shape = (len(x) // nx, nx)
    return {n: data[:, i].reshape(shape) for i, n in enumerate(names)}


def _mirror(v):
    return np.concatenate([v[:, :0:-1], v], axis=1)  # the half domain and its mirror


def _inertial_number_norm(full, window):
    """A log scale for I: a decade either side of the well-posed window (the colour bar's
    arrows carry the rest), not the thin free-surface and free-fall layers where I grows
    without bound as p -> 0; without a window, the 5th to 95th percentiles."""
    from matplotlib import colors

    if window is not None:
        return colors.LogNorm(vmin=window[0] / 10, vmax=window[1] * 10)
    pos = full[np.isfinite(full) & (full > 0)]
    if not pos.size:
        return None
    lo, hi = np.percentile(pos, [5, 95])
    return colors.LogNorm(vmin=lo, vmax=max(hi, 2 * lo))


def fields_figure(grid: dict, inputs: ContinuumInputs):
    """Speed, pressure and, for mu(I), the inertial number with its well-posed window
    (Barker et al. 2015) outlined; for the microstructural model, the fabric's ``A:S_hat``
    with the near-rigid zone (``|D| < eps/2``) outlined and the major principal stress
    direction on the pressure panel. Mirrored about the axis."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from ..plotting import FIGURE_WIDTH, STYLE

    X, Z = grid["x"], grid["z"]
    extent = [-X.max() * 1e3, X.max() * 1e3, Z.min() * 1e3, Z.max() * 1e3]
    fabric = inputs.model != "mu-i"
    dilatant = getattr(inputs, "delta_phi", None) is not None and "phi" in grid
    third = ("A_S", r"fabric $A:\hat S$ [-]") if fabric else ("I", "inertial number I [-]")
    third = ("phi", r"solids fraction $\phi$ [-]") if dilatant else third
    # Barker et al. (2015)'s window is the local incompressible law's (none for the
    # nonlocal fluidity, another for the compressible law: comparisons.ill_posed)
    local = not fabric and inputs.nonlocal_amplitude is None and inputs.delta_phi is None
    window = well_posed_window(inputs.mu_s, inputs.mu_2, inputs.I0) if local else None
    panels = (("speed", "speed |u| [m/s]"), ("p", "pressure p [Pa]"), third)
    with rc_context(STYLE):
        fig = Figure(figsize=(FIGURE_WIDTH, 2.7), layout="constrained")
        axes = fig.subplots(1, 3, sharey=True)
        for ax, (name, label) in zip(axes, panels, strict=True):
            full = _mirror(grid[name])
            kw, extend = {}, "neither"
            if name == "I":
                norm = _inertial_number_norm(full, window)
                kw = {"norm": norm} if norm is not None else {}
                extend = "both"
            im = ax.imshow(full, origin="lower", extent=extent, aspect="equal", **kw)
            cb = fig.colorbar(im, ax=ax, orientation="horizontal", pad=0.02, extend=extend)
            if name != "I":
                cb.locator = MaxNLocator(3)
                cb.update_ticks()
            cb.set_label(label)
            ax.set_xlabel("x [mm]")
            if name == "I" and window is not None:
                _outline_window(ax, cb, full, extent, window)
                cb.set_label(f"{label}; well posed between\nthe white lines, "
                             f"{window[0]:.2g} < I < {window[1]:.2g}")  # fmt: skip
            if name == "A_S":
                _outline(ax, _mirror(grid["rigid"]), extent, "near-rigid")
            if name == "p" and "angle" in grid:
                _principal_ticks(ax, grid)
        axes[0].set_ylabel("z above the outlet [mm]")
    return fig


def _outline(ax, field, extent, label, levels=(0.5,)):
    finite = np.where(np.isfinite(field), field, 0.0)
    if np.nanmax(finite) > levels[0] > np.nanmin(finite):
        ax.contour(finite, levels=list(levels), colors="white", linewidths=0.6,
                   origin="lower", extent=extent)  # fmt: skip
        ax.text(0.03, 0.97, f"white: {label}", transform=ax.transAxes, color="white", size=5,
                va="top")  # fmt: skip


def _outline_window(ax, cb, full, extent, window):
    """Contours of I at the well-posed window's ends, and the window on the colour bar."""
    logI = np.log10(np.where(np.isfinite(full) & (full > 0), full, np.nan))
    filled = np.where(np.isfinite(logI), logI, np.nanmax(logI) + 1)
    ax.contour(filled, levels=sorted(np.log10(window)), colors="white", linewidths=0.6,
               origin="lower", extent=extent)  # fmt: skip
    for end in window:
        cb.ax.axvline(end, color="white", linewidth=1.0)


def _principal_ticks(ax, grid, n=9):
    """Short bars along the major principal stress direction on a coarse lattice."""
    X, Z, ang = grid["x"] * 1e3, grid["z"] * 1e3, np.radians(grid["angle"])
    iz = np.linspace(0, X.shape[0] - 1, n + 2).astype(int)[1:-1]
    ix = np.linspace(0, X.shape[1] - 1, n + 2).astype(int)[1:-1]
    sub = np.ix_(iz, ix)
    a, x, z = ang[sub], X[sub], Z[sub]
    ok = np.isfinite(a)
    L = 0.35 * (X.max() - X.min()) / n
    dx, dz = L * np.sin(a[ok]), L * np.cos(a[ok])
    for sgn in (1.0, -1.0):  # the half domain and its mirror image
        xs = sgn * x[ok]
        ax.plot([xs - sgn * dx, xs + sgn * dx], [z[ok] - dz, z[ok] + dz], color="white",
                linewidth=0.5)  # fmt: skip


def profiles_figure(result: ContinuumResult, radial=None, dem=()):
    """K, f, sigma_rr_hat (and, for the microstructural model, A_rr) against r/r0 along
    the axis, beside radial solutions of the same hopper and DEM runs (``dem``:
    :class:`hopperflow.dem.DEMResult` objects)."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    from ..plotting import FIGURE_WIDTH, MODEL_STYLE, QUANTITY_LABEL, R_LABEL, STYLE

    prof = result.axis_profiles
    fabric = result.inputs.model != "mu-i"
    panels = [("K", "K"), ("f", "f"), ("sigma_rr_hat", "sigma_rr")]
    if fabric:
        panels.append(("A_rr", "A_rr"))
    label = "continuum mu(I), axis" if not fabric else f"continuum {result.inputs.model}, axis"
    if result.inputs.rate_dependence:
        label = label.replace(", axis", " with mu(I)'s rate dependence, axis")
    with rc_context(STYLE):
        rows = 2 if fabric else 1
        fig = Figure(figsize=(FIGURE_WIDTH, 2.5 * rows + 0.2), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, len(panels) // rows, sharey=True)).ravel()
        for ax, (q, attr) in zip(axes, panels, strict=True):
            ax.plot(prof[q], prof["r_hat"], color="black", label=label)
            for name, sol in (radial or {}).items():
                vals = getattr(sol, attr, None)
                if vals is None and attr == "f":
                    vals = (sol.K - 1) / (2 * np.sqrt(sol.K))
                if vals is None:
                    continue
                style = MODEL_STYLE.get(name, {"color": "#CC79A7", "linestyle": "--"})
                ax.plot(vals, sol.r, **{**style, "label": f"radial {style.get('label', name)}"})
            for i, run in enumerate(dem):
                _dem_profile(ax, run, q, i)
            if q in ("K", "f"):
                _free_fall_off_scale(ax, prof[q], prof["r_hat"])
            ax.set_xlabel(QUANTITY_LABEL["sigma_rr" if q == "sigma_rr_hat" else q])
        for ax in axes[:: len(panels) // rows]:
            ax.set_ylabel(R_LABEL)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper center", ncol=2)
    return fig


DEM_MARKERS = ("o", "s", "^", "v", "D")


def _free_fall_off_scale(ax, values, r_hat):
    """K and f grow without bound where sigma_rr -> 0: below the arch (r_hat < 1, the free
    fall) and in the last few per cent below the free top: the scale is set by the hopper
    between them and by the other curves, and the panel says what is off it."""
    values, r_hat = np.asarray(values, float), np.asarray(r_hat, float)
    top = np.nanmax(r_hat) - 0.05 * (np.nanmax(r_hat) - 1.0) if r_hat.size else 1.0
    above = values[(r_hat >= 1.0) & (r_hat <= top) & np.isfinite(values)]
    others = [np.asarray(line.get_xdata(), float) for line in ax.lines[1:]]
    finite = [v[np.isfinite(v)] for v in (above, *others) if np.size(v)]
    if not finite or not above.size:
        return
    lo = min(float(v.min()) for v in finite)
    hi = max(float(v.max()) for v in finite)
    if np.nanmax(values) <= hi:
        return
    pad = 0.1 * (hi - lo) or 0.1
    ax.set_xlim(lo - pad, hi + pad)
    ax.text(0.97, 0.03, "continuum off scale\nwhere $\\sigma_{rr} \\to 0$\n(free fall, free top)",
            ha="right",
            va="bottom", transform=ax.transAxes, size=5, color="0.3")  # fmt: skip


def _dem_profile(ax, run, q, i):
    prof = run.profiles
    if q not in prof or "r_over_r0" not in prof:
        return
    r, v = np.asarray(prof["r_over_r0"], float), np.asarray(prof[q], float)
    err = np.asarray(prof.get(f"{q}_err", np.zeros_like(v)), float)
    ok = np.isfinite(r) & np.isfinite(v)
    mw = run.inputs.mu_wall
    ax.errorbar(v[ok], r[ok], xerr=np.where(np.isfinite(err[ok]), err[ok], 0.0), fmt="none",
                ecolor="0.5", elinewidth=0.5)  # fmt: skip
    ax.plot(v[ok], r[ok], DEM_MARKERS[i % len(DEM_MARKERS)], color="0.35", markersize=2.5,
            linestyle="none", label=f"DEM, wall friction {mw:g}")  # fmt: skip


def finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)
