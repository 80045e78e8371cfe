"""Reproduce the published results of Sun & Sundaresan (2012) for the 30-degree cone.

Published numbers: the mu = 0.3 results of the paper's Table and Figure 2 (flow rates,
K at the outlet, f at the top and the outlet, C), and the flow rates at mu = 0.1 and
1.0 of its Figure 3 and text, with the NSD gain in V_hat ("from about 11 % to 26 %").
Each has the tolerance of about one unit in its last printed digit: 0.002 for V_hat
and f (0.02 for the HGT 1.83), 0.05 for K (printed to one decimal), 0.005 for C (two
decimals) and for the gains (whole per cent). HGT's published flow rates do not
follow from the literal mean K; they are reported with their gap, not counted.

References
----------
Sun, J. & Sundaresan, S. (2012). Radial hopper flow prediction using a constitutive
model with microstructure evolution. arXiv:1207.1751; Powder Technol. 242 (2013) 81-85.

Potapov, A. V. & Campbell, C. S. (1996). Computer simulation of hopper flow.
Phys. Fluids 8, 2884-2894. doi:10.1063/1.869069
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .. import radial
from ..discharge import beverloo_coefficient
from ..errors import UnboundedFlowWarning
from ..radial import R1_DEFAULT, RadialSolution, solve

MU_PAPER = 0.3
ALPHA_PAPER = 30.0
MU_OTHERS = (0.1, 1.0)
HGT_V_HAT_PAPER = 1.992
#: HGT flow rates as published (mu -> V_hat): reported with their gap, not counted.
HGT_PUBLISHED = {0.1: 2.545, 0.3: HGT_V_HAT_PAPER, 1.0: 1.83}
DEM_F_RANGE = (0.150, 0.389)  # Potapov & Campbell (1996), 30 deg, polydisperse mu = 0.3


@dataclass(frozen=True)
class Published:
    quantity: str
    model: str
    value: float
    tolerance: float
    decimals: int
    note: str = ""
    mu: float = MU_PAPER

    @property
    def printed(self) -> str:
        """The value as the paper prints it."""
        return f"{self.value:.{self.decimals}f}"


#: Published values (Sun & Sundaresan 2012: mu = 0.3 table and Figure 2; Figure 3 and text).
PUBLISHED = (
    Published("V_hat", "no-nsd", 1.550, 0.002, 3),
    Published("V_hat", "nsd", 1.867, 0.002, 3),
    Published("K_bottom", "no-nsd", 2.1, 0.05, 1),
    Published("K_bottom", "nsd", 1.8, 0.05, 1),
    Published("f_top", "no-nsd", 0.121, 0.002, 3),
    Published("f_top", "nsd", 0.121, 0.002, 3),
    Published("f_bottom", "no-nsd", 0.382, 0.002, 3),
    Published("f_bottom", "nsd", 0.300, 0.002, 3),
    Published("C_small_angle", "no-nsd", 1.22, 0.005, 2, "paper: C >= 1.22 from V_hat = 1.550"),
    Published("V_hat", "no-nsd", 2.161, 0.002, 3, "Figure 3", mu=0.1),
    Published("V_hat", "nsd", 2.403, 0.002, 3, "Figure 3", mu=0.1),
    Published("V_hat", "no-nsd", 1.365, 0.002, 3, "Figure 3", mu=1.0),
    Published("V_hat", "nsd", 1.718, 0.002, 3, "Figure 3", mu=1.0),
    Published("NSD_gain", "nsd", 0.11, 0.005, 2, "V_hat(NSD)/V_hat(no NSD) - 1", mu=0.1),
    Published("NSD_gain", "nsd", 0.26, 0.005, 2, "V_hat(NSD)/V_hat(no NSD) - 1", mu=1.0),
)


@dataclass(frozen=True)
class Row:
    published: Published
    computed: float

    @property
    def difference(self) -> float:
        return self.computed - self.published.value

    @property
    def ok(self) -> bool:
        # a hair of slack so that a difference printed as the tolerance is not a miss
        return abs(self.difference) <= self.published.tolerance * (1 + 1e-9)


@dataclass(frozen=True)
class Check:
    finding: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class R1Inference:
    """How the default r1 follows from the published flow rates."""

    r1_from_no_nsd: float
    r1_from_nsd: float
    consistent_range: tuple[float, float]
    chosen: float


def _r1_for(model: str, target: float) -> float:
    from scipy.optimize import brentq

    return brentq(
        lambda r1: radial.flow_rate(MU_PAPER, model, r1=r1) - target, 1.5, 1000.0, xtol=1e-12
    )


def infer_r1() -> R1Inference:
    """Infer the unstated top radius r1 from the published mu = 0.3 flow rates.

    V_hat grows monotonically with r1 for both models, so each published
    V_hat fixes one r1 and its tolerance (+-0.002) an interval; the default
    :data:`~hopperflow.radial.R1_DEFAULT` is the round value inside both.
    """
    ranges, point = [], {}
    for p in PUBLISHED:
        if p.quantity != "V_hat" or p.mu != MU_PAPER:
            continue
        point[p.model] = _r1_for(p.model, p.value)
        ranges.append(
            (_r1_for(p.model, p.value - p.tolerance), _r1_for(p.model, p.value + p.tolerance))
        )
    lo = max(r[0] for r in ranges)
    hi = min(r[1] for r in ranges)
    return R1Inference(point["no-nsd"], point["nsd"], (lo, hi), R1_DEFAULT)


def hgt_K_for_V_hat(V_hat: float, r1: float = R1_DEFAULT) -> float:
    """The constant K whose HGT flow rate is ``V_hat`` (to locate the paper's HGT number)."""
    from scipy.optimize import brentq

    from ..radial.hourglass import hgt_flow_rate

    return brentq(lambda K: hgt_flow_rate(K, r1) - V_hat, 1.0, 20.0, xtol=1e-12)


@dataclass(frozen=True)
class Reproduction:
    solutions: dict[float, dict[str, RadialSolution]]
    rows: tuple[Row, ...]
    checks: tuple[Check, ...]
    r1: R1Inference
    hgt_gap: float
    hgt_K_paper: float
    overrides: dict | None = None  # material-constant overrides the run was made with
    hgt_gaps: dict | None = None  # mu -> computed minus published HGT V_hat
    notes: tuple[str, ...] = ()  # warnings raised by the solutions, labelled

    @property
    def main(self) -> dict[str, RadialSolution]:
        return self.solutions[MU_PAPER]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows) and all(c.passed for c in self.checks)


def _value(sols, p: Published) -> float:
    sol = sols[p.model]
    if p.quantity == "NSD_gain":
        return sols["nsd"].V_hat / sols["no-nsd"].V_hat - 1
    if p.quantity == "C_small_angle":
        return float(beverloo_coefficient(sol.V_hat, ALPHA_PAPER, "small-angle"))
    return float(getattr(sol, p.quantity))


def _monotone_decreasing(x) -> bool:
    return bool(np.all(np.diff(x) <= 1e-12 * np.max(np.abs(x))))


def _unimodal(y) -> bool:
    d = np.sign(np.diff(y))
    d = d[d != 0]
    return len(d) > 1 and d[0] > 0 and d[-1] < 0 and np.count_nonzero(np.diff(d)) == 1


def qualitative_checks(sols: dict[float, dict[str, RadialSolution]]) -> list[Check]:
    """The qualitative findings of Sun & Sundaresan (2012), each evaluated on computed solutions."""
    return [*_profile_checks(sols[MU_PAPER]), *_friction_checks(sols)]


def _profile_checks(m: dict[str, RadialSolution]) -> list[Check]:
    """The findings on the profiles at the paper's mu: K, A_rr and sigma_rr along the
    flow, and the three models against each other."""
    nsd, no, hgt = m["nsd"], m["no-nsd"], m["hgt"]
    out = []
    out.append(
        Check(
            "K grows along the flow (towards the outlet)",
            _monotone_decreasing(nsd.K)
            and _monotone_decreasing(no.K)
            and nsd.K_bottom > nsd.K_top
            and no.K_bottom > no.K_top,
            f"K top -> bottom: NSD {nsd.K_top:.3f} -> {nsd.K_bottom:.3f}, "
            f"no NSD {no.K_top:.3f} -> {no.K_bottom:.3f}",
        )
    )
    out.append(
        Check(
            "|A_rr| grows along the flow (towards the outlet)",
            _monotone_decreasing(np.abs(nsd.A_rr)) and abs(nsd.A_rr_bottom) > 0,
            f"|A_rr| top -> bottom: {abs(nsd.A_rr[-1]):.4f} -> {abs(nsd.A_rr_bottom):.4f}",
        )
    )
    out.append(
        Check(
            "sigma_rr profiles are similar in shape (zero at both ends, one peak)",
            all(_unimodal(s.sigma_rr) for s in (nsd, no, hgt)),
            "peaks at r = " + ", ".join(f"{s.r_at_sigma_max:.2f} ({k})" for k, s in m.items()),
        )
    )
    out.append(
        Check(
            "HGT's sigma_rr is the largest",
            hgt.sigma_max > max(nsd.sigma_max, no.sigma_max),
            "max sigma_rr: " + ", ".join(f"{s.sigma_max:.3f} ({k})" for k, s in m.items()),
        )
    )
    out.append(
        Check(
            "HGT's sigma_rr peaks lowest",
            hgt.r_at_sigma_max < min(nsd.r_at_sigma_max, no.r_at_sigma_max),
            "r at max: " + ", ".join(f"{s.r_at_sigma_max:.3f} ({k})" for k, s in m.items()),
        )
    )
    by_V = sorted(m, key=lambda k: m[k].V_hat)
    by_s = sorted(m, key=lambda k: m[k].sigma_max)
    out.append(
        Check(
            "larger V_hat goes with larger sigma_rr",
            by_V == by_s,
            "ascending V_hat: " + " < ".join(by_V) + "; ascending max sigma: " + " < ".join(by_s),
        )
    )
    out.append(
        Check(
            "with NSD, sigma_rr and V_hat are higher and K lower than without",
            nsd.V_hat > no.V_hat
            and nsd.sigma_max > no.sigma_max
            and bool(np.all(nsd.K <= no.K))
            and nsd.K_bottom < no.K_bottom,
            f"V_hat {nsd.V_hat:.3f} vs {no.V_hat:.3f}, max sigma {nsd.sigma_max:.3f} "
            f"vs {no.sigma_max:.3f}, K bottom {nsd.K_bottom:.3f} vs {no.K_bottom:.3f}",
        )
    )
    return out


def _friction_checks(sols: dict[float, dict[str, RadialSolution]]) -> list[Check]:
    """The findings on the particle friction: the trends with mu and the NSD gap."""
    out = []
    mus = sorted(sols)
    for label, attr, sign in (
        ("higher K", "K_bottom", 1),
        ("lower sigma_rr", "sigma_max", -1),
        ("lower flow rate", "V_hat", -1),
    ):
        ok = all(
            sign * np.diff([getattr(sols[u][k], attr) for u in mus]).min() > 0
            for k in ("nsd", "no-nsd")
        )
        vals = "; ".join(
            k + " " + ", ".join(f"{getattr(sols[u][k], attr):.3f}" for u in mus)
            for k in ("nsd", "no-nsd")
        )
        out.append(
            Check(
                f"larger mu gives {label}",
                ok,
                f"{attr} at mu = {', '.join(f'{u:g}' for u in mus)}: {vals}",
            )
        )
    dV = [sols[u]["nsd"].V_hat - sols[u]["no-nsd"].V_hat for u in mus]
    dK = [sols[u]["no-nsd"].K_bottom - sols[u]["nsd"].K_bottom for u in mus]
    out.append(
        Check(
            "larger mu widens the NSD / no-NSD difference",
            bool(np.all(np.diff(dV) > 0) and np.all(np.diff(dK) > 0)),
            "V_hat(NSD) - V_hat(no NSD): "
            + ", ".join(f"{x:.3f}" for x in dV)
            + "; K_bottom gap: "
            + ", ".join(f"{x:.3f}" for x in dK),
        )
    )
    return out


def run(r1: float = R1_DEFAULT, phi=None, params=None) -> Reproduction:
    """Compute the paper's results and compare them with the published values.

    ``params`` is an optional mapping of material-constant overrides, applied at each mu.
    """
    notes: list[str] = []
    sols = solutions(r1=r1, phi=phi, params=params, notes=notes)
    rows = tuple(Row(p, _value(sols[p.mu], p)) for p in PUBLISHED)
    hgt = sols[MU_PAPER]["hgt"]
    return Reproduction(
        solutions=sols,
        rows=rows,
        checks=tuple(qualitative_checks(sols)),
        r1=infer_r1(),
        hgt_gap=hgt.V_hat - HGT_V_HAT_PAPER,
        hgt_K_paper=hgt_K_for_V_hat(HGT_V_HAT_PAPER, r1),
        overrides=None if params is None else dict(params),
        hgt_gaps={mu: sols[mu]["hgt"].V_hat - v for mu, v in HGT_PUBLISHED.items()},
        notes=tuple(notes),
    )


def solutions(geometry=None, r1: float = R1_DEFAULT, phi=None, params=None, notes=None):
    """``{mu: {model: RadialSolution}}`` at the paper's mu = 0.1, 0.3, 1.0 for every model
    of :data:`hopperflow.MODELS` (the paper's 30-degree cone by default, or a wedge).

    With a list ``notes``, the warnings of the solutions (e.g. K below the smooth-wall
    limit) are appended to it, labelled by mu and model, instead of being issued."""
    out = {}
    for mu in sorted((MU_PAPER, *MU_OTHERS)):
        out[mu] = {}
        for model in radial.MODELS:
            with warnings.catch_warnings(record=notes is not None) as caught:
                if notes is not None:
                    warnings.simplefilter("always", UnboundedFlowWarning)
                out[mu][model] = solve(mu, model, r1=r1, phi=phi, params=params, geometry=geometry)
            for w in caught or ():
                notes.append(f"mu = {mu:g}: {w.message}")  # the message names the model
    return out


def open_choices(rep: Reproduction) -> list[tuple[str, str]]:
    """Every choice the paper leaves open, with the value used."""
    m = rep.main
    inf = rep.r1
    return [
        (
            "top radius r1",
            f"{m['nsd'].r1:g}: the published V_hat = 1.550 (no NSD) alone gives "
            f"r1 = {inf.r1_from_no_nsd:.3f}, V_hat = 1.867 (NSD) gives {inf.r1_from_nsd:.3f}; "
            f"both are met within 0.002 for r1 in [{inf.consistent_range[0]:.3f}, "
            f"{inf.consistent_range[1]:.3f}], and {inf.chosen:g} is the round value inside",
        ),
        ("volume fraction phi", f"{m['nsd'].phi:.4f} = phi_c(mu) (scales sigma_rr only)"),
        ("norms |A|, |S|", "sqrt(A:A/2), like |D| (not used by the radial reduction)"),
        (
            "HGT constant K",
            f"{m['hgt'].hgt_K:.4f}, the arithmetic mean over r in [1, r1] of the "
            "NSD K profile (the paper's literal reading)",
        ),
        (
            "gap to the paper's HGT",
            f"V_hat {m['hgt'].V_hat:.3f} vs published {HGT_V_HAT_PAPER}: "
            f"{rep.hgt_gap:+.3f} ({100 * rep.hgt_gap / HGT_V_HAT_PAPER:+.1f} %); "
            f"the published value would need a constant K = {rep.hgt_K_paper:.3f}, "
            "below the NSD K over "
            f"{_fraction_above(m['nsd'], rep.hgt_K_paper):.0f} % of the height",
        ),
    ]


def _fraction_above(sol: RadialSolution, K: float) -> float:
    return 100.0 * float(np.mean(sol.K > K))


def hgt_rows(rep: Reproduction):
    """``(mu, published HGT V_hat)`` for every mu of the run that the paper gives HGT at."""
    return [(mu, HGT_PUBLISHED[mu]) for mu in sorted(rep.solutions) if mu in HGT_PUBLISHED]


def format_text(rep: Reproduction) -> str:
    lines = [
        "hopperflow reproduce: Sun & Sundaresan (arXiv:1207.1751), "
        f"mu = {', '.join(f'{mu:g}' for mu in sorted(rep.solutions))}, "
        f"alpha = {ALPHA_PAPER:g} deg",
        "",
    ]
    lines.append(
        f"{'mu':<5}{'quantity':<15}{'model':<8}{'published':>10}{'computed':>11}{'diff':>10}"
        f"{'tol':>8}  status"
    )
    for r in rep.rows:
        p = r.published
        lines.append(
            f"{p.mu:<5g}{p.quantity:<15}{p.model:<8}{p.printed:>10}{r.computed:>11.4f}"
            f"{r.difference:>+10.4f}{p.tolerance:>8.3f}  {'ok' if r.ok else 'MISS'}"
        )
    for mu, value in hgt_rows(rep):
        lines.append(
            f"{mu:<5g}{'V_hat':<15}{'hgt':<8}{value:>10g}{rep.solutions[mu]['hgt'].V_hat:>11.4f}"
            f"{rep.hgt_gaps[mu]:>+10.4f}{'-':>8}  gap (not counted, see below)"
        )
    lines += ["", "qualitative findings"]
    for c in rep.checks:
        lines.append(f"  [{'pass' if c.passed else 'FAIL'}] {c.finding}")
        lines.append(f"         {c.detail}")
    f_no, f_nsd = rep.main["no-nsd"], rep.main["nsd"]
    lines.append(
        f"  [info] f along the flow: no NSD {f_no.f_top:.3f} -> {f_no.f_bottom:.3f}, "
        f"NSD {f_nsd.f_top:.3f} -> {f_nsd.f_bottom:.3f}; DEM (Potapov & Campbell 1996) "
        f"{DEM_F_RANGE[0]:.3f} -> {DEM_F_RANGE[1]:.3f}"
    )
    if rep.notes:
        lines += ["", "notes"]
        lines += [f"  {n}" for n in rep.notes]
    lines += ["", "choices the paper leaves open"]
    lines += [f"  {name}: {text}" for name, text in open_choices(rep)]
    n_miss = sum(not r.ok for r in rep.rows)
    n_fail = sum(not c.passed for c in rep.checks)
    lines += [
        "",
        f"{len(rep.rows) - n_miss}/{len(rep.rows)} published numbers matched, "
        f"{len(rep.checks) - n_fail}/{len(rep.checks)} qualitative findings pass",
    ]
    return "\n".join(lines)


def to_dict(rep: Reproduction) -> dict:
    """JSON-ready form of a reproduction."""
    return {
        "ok": rep.ok,
        "published": [
            {
                "mu": r.published.mu,
                "quantity": r.published.quantity,
                "model": r.published.model,
                "published": r.published.value,
                "computed": r.computed,
                "difference": r.difference,
                "tolerance": r.published.tolerance,
                "ok": r.ok,
            }
            for r in rep.rows
        ],
        "hgt": {
            "published": HGT_V_HAT_PAPER,
            "computed": rep.main["hgt"].V_hat,
            "gap": rep.hgt_gap,
            "K_used": rep.main["hgt"].hgt_K,
            "K_matching_published": rep.hgt_K_paper,
            "by_mu": {
                f"{mu:g}": {
                    "published": value,
                    "computed": rep.solutions[mu]["hgt"].V_hat,
                    "gap": rep.hgt_gaps[mu],
                    "K_used": rep.solutions[mu]["hgt"].hgt_K,
                }
                for mu, value in hgt_rows(rep)
            },
        },
        "checks": [
            {"finding": c.finding, "passed": c.passed, "detail": c.detail} for c in rep.checks
        ],
        "open_choices": dict(open_choices(rep)),
        "notes": list(rep.notes),
        "models": {
            f"{mu:g}": {k: s.summary() for k, s in d.items()} for mu, d in rep.solutions.items()
        },
    }
