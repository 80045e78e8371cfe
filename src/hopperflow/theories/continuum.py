"""The 2-D steady continuum solves as entries of the table (:mod:`hopperflow.continuum`,
the continuum extra on Python >= 3.12): the same hopper, filled to its flat top; no-slip
walls, Coulomb walls where the hopper has a wall friction. Three rheologies, three rows:
``continuum`` (mu(I)), ``continuum-nsd`` and ``continuum-no-nsd`` (the microstructural
model of Sun & Sundaresan 2011 at the material's particle friction, its fabric
transported from an isotropic top); and, asked for apart (``--grain-scale``), μ(I) with a
grain scale: ``continuum-ngf`` (the nonlocal granular fluidity of Henann & Kamrin
2013 at their glass-bead amplitude 0.48) and ``continuum-phi-i`` (the material set's
measured dilatancy phi(I)), and the microstructural model with mu(I)'s rate dependence:
``continuum-nsd-mi`` (with NSD, the material's mu(I) constants). Each row's ``C_err``
is the solve's measured numerical error (eps, eta_min, the default three-mesh study,
the walls' leak: see :mod:`hopperflow.continuum.uncertainty`), not a standard error. A
solve that does not converge leaves its row out with the reason."""

from __future__ import annotations

from functools import partial

from ..errors import SolverError
from ._base import Basis, NotApplicable, Prediction

OPT_IN = "a 2-D finite-element solve"
#: The input that asks for these rows (``--continuum``; ``continuum=True`` from Python).
ASKED_BY = "continuum"
#: The input that asks for the grain-scale rows (``--grain-scale``; ``grain_scale=True``).
ASKED_BY_GRAIN_SCALE = "grain_scale"
#: The rows, by the model each solves (``nonlocal`` and ``dilatant``: mu(I)'s variants;
#: ``nsd-rate`` the microstructural model with NSD and rate dependence).
ROWS = {"continuum": "mu-i", "continuum-nsd": "nsd", "continuum-no-nsd": "no-nsd",
        "continuum-ngf": "nonlocal", "continuum-phi-i": "dilatant",
        "continuum-nsd-mi": "nsd-rate"}  # fmt: skip
#: The rows asked for by ``--grain-scale``.
GRAIN_SCALE = ("nonlocal", "dilatant", "nsd-rate")


def applies(hopper, material, **options):
    from .. import continuum

    if not continuum.available():
        return f"needs Python >= 3.12 and the continuum extra: {continuum.install_hint()}"
    return None


def predictor(model: str):
    """``predict(hopper, material, **numerics)`` of the row solving ``model``."""
    return partial(predict, model=model)


def predict(hopper, material, model="mu-i", **numerics):
    from ..continuum import ContinuumInputs, solve
    from ..continuum.inputs import A_GLASS_BEADS

    b = Basis.of(hopper, material)
    h = b.hopper
    if model == "nonlocal":
        numerics = {"nonlocal_amplitude": A_GLASS_BEADS, **numerics}
    elif model == "dilatant":
        if material.phi_i is None:
            raise NotApplicable(
                "needs the material's measured phi(I): a material set with [phi_i] "
                "(--material, e.g. dem-hertz-mu0.3)"
            )
        numerics = {"delta_phi": material.phi_i.delta_phi, **numerics}
    elif model == "nsd-rate":
        numerics = {"model": "nsd", "rate_dependence": True, **numerics}
    elif model != "mu-i":
        numerics = {"model": model, **numerics}
    inputs = ContinuumInputs.from_domain(h, b.material, **numerics)
    try:
        res = solve(inputs)
    except SolverError as exc:
        raise NotApplicable(f"the 2-D solve did not converge: {exc}") from None
    W = float(res.W * (h.slot_length if h.geometry.per_length else 1.0))
    walls = "Coulomb" if inputs.wall == "coulomb" else "no-slip"
    assumptions = (
        f"2-D {_rheology(inputs, material)}, {walls} walls, flat top meeting the walls at "
        f"r1 = {b.r1:g} ({h.r1_axis:.4g} on the axis), fill height {inputs.height:.4g} m",
    )
    u = res.uncertainty or {}
    total = u.get("total") if u.get("complete") else None  # a partial error is no error bar
    C = W / b.scale
    return Prediction(W, C, W / b.scale0, assumptions, _notes(res, inputs, b),
                      C_err=None if total is None else C * total,
                      cautions=(*b.cautions(), *_other_grains(inputs)))  # fmt: skip


def _other_grains(inputs) -> tuple[str, ...]:
    """A caution where the rate dependence's mu(I) was measured on other grains."""
    from ..continuum.inputs import other_grains

    said = other_grains(inputs.mu_i_name, inputs.mu) if inputs.rate_dependence else None
    return () if said is None else (said,)


def _rheology(inputs, material) -> str:
    if inputs.model == "mu-i" and inputs.nonlocal_amplitude is not None:
        return (f"mu(I) with the nonlocal fluidity (A = {inputs.nonlocal_amplitude:g}, local "
                f"law {inputs.fluidity_law}; {inputs.mu_i.describe()})")  # fmt: skip
    if inputs.model == "mu-i" and inputs.delta_phi is not None:
        return (f"mu(I) with dilatancy phi = {inputs.phi:.4g} - {inputs.delta_phi:.4g} I "
                f"(floor {inputs.phi_min:.4g}; {inputs.mu_i.describe()})")  # fmt: skip
    if inputs.model == "mu-i":
        return f"mu(I) ({inputs.mu_i.describe()})"
    nsd = "with" if inputs.model == "nsd" else "without"
    rate = f", mu(I)'s rate dependence ({inputs.mu_i.describe()})" if inputs.rate_dependence else ""
    return (
        f"microstructural model {nsd} NSD (mu = {inputs.mu:g}){rate}, fabric transported "
        "from an isotropic top"
    )


#: The solve's notes a compare row repeats (how its continuation stopped, its dilatancy).
SAID = ("eps stopped", "eta_min stopped", "dilatancy phi(I)")


def _notes(res, inputs, b) -> tuple[str, ...]:
    from ..continuum.uncertainty import describe

    ex = res.eta_min_extrapolated
    notes = [
        f"numerical error {describe(res.uncertainty)}",
        f"eta_min = {_floor(res, inputs):g}; extrapolated to 0: C (k = 0 form) "
        f"{ex['C']:.4f} against {res.C:.4f}"
        if ex.get("C") is not None
        else "no extrapolation",
        f"{res.dofs} dofs; {res.status}",
        *(n for n in res.notes if n.startswith(SAID)),
    ]
    rigid = res.rigid_fraction if inputs.model != "mu-i" else None
    if rigid:
        notes.append(
            f"near-rigid (|D| < eps/2: the fabric's isotropic stand-in): "
            f"{rigid['fraction']:.3g} of the hopper"
        )
    notes.append(f"rho_b = phi rho_p; C with k = {b.k:g}")
    return tuple(notes)


def _floor(res, inputs) -> float:
    """The last viscosity floor the solve converged at (its target unless it stopped)."""
    floors = [s["eta_min"] for s in res.stages if s["converged"] and s["eta_min"] is not None]
    return floors[-1] if floors else inputs.eta_min


def entry(name: str, label: str, color: str, linestyle: str, **kw):
    """The table entry of the row ``name`` (one of :data:`ROWS`)."""
    from ._base import Theory

    grain = ROWS[name] in GRAIN_SCALE
    return Theory(
        name, label, color, linestyle,
        predict=predictor(ROWS[name]),
        applies=applies,
        opt_in=OPT_IN,
        asked_by=ASKED_BY_GRAIN_SCALE if grain else ASKED_BY,
        **kw,
    )  # fmt: skip
