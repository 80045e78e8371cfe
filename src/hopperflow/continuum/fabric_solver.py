"""The hopper with the microstructural model: flow and fabric solved together.

Unknowns: velocity ``u`` (P2), pressure ``p`` (P1) and the fabric's in-plane components
``a = (A_xx, A_xz, A_zz)`` (DG1; ``A_33 = -A_xx - A_zz``), in the units of
:mod:`.solver`. The momentum balance is that of the mu(I) solver with the model's stress,

.. math::  \\int \\big[(\\nabla u\\,u)\\cdot v - p_+\\Sigma : D(v) + 2\\eta_{min} D(u):D(v)
           - p\\,\\nabla\\cdot v - q\\,\\nabla\\cdot u - g\\cdot v\\big]\\, r\\,dx = 0,

``Sigma = sigma/p - I`` of :func:`.fabric.stress_over_p` at ``A`` and
``S_hat = S/|D|_eps`` with ``|D|_eps = sqrt(|D|^2 + (eps/2)^2)`` -- ``eps`` regularises
the shear rate ``|gamma| = 2|D|`` as in the mu(I) solver, so that with
``b2 = a3 = a4 = 0`` the two weak forms agree term by term (up to the discrete
divergence in ``S = D - tr(D)/3 I``) when ``mu_s = mu_2 = b1``. The fabric obeys the
steady fabric law of :mod:`.fabric` (upwind DG, isotropic on the top) with the same
``|D|_eps`` in its relaxation ``c2 |D|_eps A``: where the grains are near-rigid
(``|D| < eps/2``) it relaxes the fabric towards isotropy, the documented stand-in for
the fabric a dead zone keeps from its filling.

The model is quasi-static, its stress independent of the shear rate. With
``rate_dependence`` its friction ``b1`` gains the rate-dependent part of a mu(I) law,
``(mu_2 - mu_s) I / (I0 + I)`` (Jop, Forterre & Pouliquen 2006, the constants of a
measured material: :meth:`FabricSolver.rate_friction`), so that the stress ratio rises
above its quasi-static value where the inertial number is large, as Chialvo, Sun &
Sundaresan (2012, Phys. Rev. E 85, 021305) measure for frictional spheres in simple
shear: a first, additive form of the quasi-static-to-inertial blend, not their own
blend (which sets the pressure from the solids fraction; here the flow is
incompressible and the pressure the balance's).

Continuation: a Stokes guess; a constant-friction stage, ``eta = b1 + b2 chi`` without
NSD (the fabric solved on that flow but not yet acting on it, ``chi`` the steady
``A:S_hat`` of extensional flow); the fabric switched on; then ``eps`` and ``eta_min``
as in the mu(I) solver. Newton on all three fields at once (the full Jacobian), the mu(I)
solver's step cutting and a Picard fallback in which the stress's coefficients
(``p_+ / |D|_eps``, ``A``) and the transport's velocity are frozen at the iterate.
"""

from __future__ import annotations

import math
import time

from .fabric import (
    ModelConstants,
    deviator,
    fabric_source,
    fabric_tensor,
    half_norm,
    in_plane,
    spin_tensor,
    stress_over_p,
    transport_residual,
)
from .solver import (
    PRESSURE_SMOOTHING,
    QUADRATURE_DEGREE,
    TOP,
    Fields,
    HopperSolver,
    NotConverged,
    Solution,
    Stage,
    strain_rate,
)

#: Steps of the coupling theta (0: constant friction, 1: the fabric acts on the flow).
COUPLING_STEPS = (1.0,)
#: Newton iterations with the line search before the trust region takes over (Newton
#: converges in 3-8 where it converges at all).
NEWTON_ITERATIONS = 12
#: Iterations of the trust-region Newton.
TRUST_ITERATIONS = 30
#: The top's layer of the mesh (``top_layer``): the element size there over the far size,
#: and the layer's depth over the top's distance from the virtual apex on the axis (0.16
#: of it is a strain of about 0.3 in radial flow, where the fabric has grown most of the
#: way from isotropic).
TOP_LAYER_MIN = 0.3
TOP_LAYER_DEPTH = 0.16


def strain_rate_3d(ufl, u, mesh, axisymmetric: bool, on_axis: bool = False):
    """The 3x3 strain rate: the in-plane part and the hoop rate ``u_x / x`` (cone; with
    ``on_axis`` its limit on the axis, as :func:`.solver.strain_rate`) or 0 (wedge)."""
    if axisymmetric:
        return strain_rate(ufl, u, mesh, True, on_axis)
    e = ufl.sym(ufl.grad(u))
    return ufl.as_tensor([[e[0, 0], e[0, 1], 0], [e[1, 0], e[1, 1], 0], [0, 0, 0]])


def rate_direction(ufl, D, mag):
    """``S_hat = S / |D|_eps``, ``S = D - tr(D)/3 I``: the model's rate direction from the
    discrete rate. Taylor-Hood's velocity is divergence-free only weakly, so ``tr D`` is
    not 0 at a point and ``S`` differs from ``D`` by a discretisation error: the one
    difference between this solver's stress at ``b2 = a3 = a4 = 0`` and the mu(I)
    solver's at ``mu_s = mu_2 = b1`` (which uses ``D``)."""
    return deviator(ufl, D) / mag


class FabricSolver(HopperSolver):
    """The hopper with the model of Sun & Sundaresan (2011); :meth:`solve` continues."""

    TRIED = (
        "Newton with a critical-point line search, Newton with a trust region, then a "
        "Picard round, each with LU, then pseudo-transient continuation"
    )

    def __init__(self, inputs, comm=None, progress=None, interrupts=None):
        self.material = inputs.fabric_parameters()
        super().__init__(inputs, comm=comm, progress=progress, interrupts=interrupts)

    def _refinements(self, f, lines, h_far) -> list:
        """The top's layer, where the fabric grows from its isotropic inflow fastest: the
        element size ``TOP_LAYER_MIN`` times the far size at the top, back to the far size
        at a depth ``TOP_LAYER_DEPTH`` times the top's distance from the virtual apex on
        the axis (as in the radial-flow check, :mod:`.radial_fabric`)."""
        if not self.p.top_layer:
            return []
        depth = TOP_LAYER_DEPTH * (self.H + 1.0 / math.tan(self.p.alpha))
        f.add("Distance", 3)
        f.setNumbers(3, "CurvesList", [lines[2]])
        f.setNumber(3, "Sampling", 200)
        f.add("Threshold", 4)
        f.setNumber(4, "InField", 3)
        f.setNumber(4, "SizeMin", TOP_LAYER_MIN * h_far)
        f.setNumber(4, "SizeMax", h_far)
        f.setNumber(4, "DistMin", 0.0)
        f.setNumber(4, "DistMax", min(depth, self.H))
        return [4]

    def _partitioner(self):
        m = self.dolfinx.mesh  # interior-facet integrals need the facet-sharing ghosts
        return m.create_cell_partitioner(m.GhostMode.shared_facet, 2)

    def _elements(self, bu, cell) -> list:
        """Taylor-Hood and the fabric's three components, upwind DG1."""
        return [*super()._elements(bu, cell), bu.element("DG", cell, 1, shape=(3,))]

    def D3(self, u, on_axis: bool = False):
        return strain_rate_3d(self.ufl, u, self.mesh, self.axi, on_axis)

    def _constants(self) -> None:
        fem, PETSc, msh = self.dolfinx.fem, self.PETSc, self.mesh
        P = self.p

        def const(v):
            return fem.Constant(msh, PETSc.ScalarType(v))

        self.k = ModelConstants.of(self.material, self.p.nsd, make=const)
        self.chi = const(float(self.material.chi))
        self.theta = const(0.0)
        self.transport = const(0.0)
        self.eps = const(P.eps[0])
        self.eps_wall = const(P.eps[0])  # the Coulomb wall law's (HopperSolver._step)
        self.eta_min = const(P.eta_min_start)

    def flow_constants(self, rate=0.0) -> ModelConstants:
        """The constants the stress sees: constant friction ``b1 + b2 chi`` at
        ``theta = 0``, the model itself at ``theta = 1``; ``rate`` the rate-dependent
        friction added to ``b1`` (:meth:`rate_friction`)."""
        k, th = self.k, self.theta
        return ModelConstants(
            b1=k.b1 + (1 - th) * k.b2 * self.chi + rate,
            b2=th * k.b2,
            a3=th * k.a3,
            a4=th * k.a4,
            c1=k.c1,
            c2=k.c2,
            c3=k.c3,
        )

    def rate_friction(self, D, pp, mag):
        """The rate-dependent friction the quasi-static stress's ``b1`` gains
        (``rate_dependence``; 0 without): ``(mu_2 - mu_s) I / (I0 + I)`` written as the
        mu(I) solver writes it, ``(mu_2 - mu_s) 2|D|_eps / (I0 (R/d) sqrt(phi p_+) +
        |gamma|)`` with ``|gamma| = 2|D|`` (so that at ``b1 = mu_s``, ``b2 = a3 = a4 = 0``
        the stress is the mu(I) solver's, its regularisation included)."""
        P = self.p
        if not P.rate_dependence:
            return 0.0
        ufl = self.ufl
        gam = 2 * half_norm(ufl, D)
        return (P.mu_2 - P.mu_s) * 2 * mag / (self.i0_rate(pp) + gam)

    def stress_parts(self, u, p, a, on_axis: bool = False):
        """``(p_+, |D|_eps, Sigma)``: the deviatoric stress is ``p_+ Sigma`` (compressive
        positive), ``Sigma = sigma/p - I`` at the fabric ``a``."""
        ufl = self.ufl
        pp = 0.5 * (p + ufl.sqrt(p * p + PRESSURE_SMOOTHING**2))
        D = self.D3(u, on_axis)
        mag = half_norm(ufl, D, self.eps / 2)
        S_hat = rate_direction(ufl, D, mag)
        k = self.flow_constants(self.rate_friction(D, pp, mag))
        Sigma = stress_over_p(ufl, fabric_tensor(ufl, a), S_hat, k)
        return pp, mag, Sigma - ufl.Identity(3)

    def secant_viscosity(self, u, p, a):
        """``eta_min + p_+ eta / (2 |D|_eps)``: the viscosity the deviatoric stress would
        have without NSD (the Nitsche terms' scale)."""
        ufl = self.ufl
        pp, mag, _ = self.stress_parts(u, p, a)
        D = self.D3(u)
        S_hat = rate_direction(ufl, D, mag)
        k = self.flow_constants(self.rate_friction(D, pp, mag))
        eta = k.b1 + k.b2 * ufl.inner(fabric_tensor(ufl, a), S_hat)
        return self.eta_min + pp * eta / (2 * mag)

    def _forms(self) -> None:
        fem, ufl = self.dolfinx.fem, self.ufl
        msh = self.mesh
        self._constants()
        u, p, a = ufl.split(self.w)
        v, q, psi = ufl.TestFunctions(self.W)
        x = ufl.SpatialCoordinate(msh)
        r = x[0] if self.axi else 1.0
        md = {"quadrature_degree": QUADRATURE_DEGREE}
        self.dx = ufl.dx(domain=msh, metadata=md)
        self.dS = ufl.dS(domain=msh, metadata=md)
        self.ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facets, metadata=md)
        self.r = r
        self.w_frozen = fem.Function(self.W)
        uf, pf, af = ufl.split(self.w_frozen)
        F = self._residual(u, p, a, v, q, psi, (u, p, a))
        F_frozen = self._residual(u, p, a, v, q, psi, (uf, pf, af))
        self.F = F
        self.bcs = self._bcs()
        self.J_picard = ufl.derivative(F_frozen, self.w, ufl.TrialFunction(self.W))
        self._flux_forms(u)
        rigid = ufl.conditional(ufl.lt(half_norm(ufl, self.D3(u)), self.eps / 2), 1.0, 0.0)
        self.rigid_volume = fem.form(rigid * r * self.dx)
        self.volume = fem.form(r * self.dx)

    def _residual(self, u, p, a, v, q, psi, coef):
        """Momentum, mass and fabric; ``coef = (uc, pc, ac)`` is where the stress's
        coefficients and the transport's velocity are taken (the iterate itself for the
        true residual, a frozen copy for the Picard Jacobian)."""
        ufl, P = self.ufl, self.p
        uc, pc, ac = coef
        r, dx = self.r, self.dx
        pp, mag, Sigma = self.stress_parts(uc, pc, ac)
        frozen = uc is not u
        if frozen:  # linear in u: the rate direction at the iterate, the magnitude frozen
            D = self.D3(u)
            S_hat = rate_direction(ufl, D, mag)
            k = self.flow_constants(self.rate_friction(self.D3(uc), pp, mag))  # frozen too
            Sigma = stress_over_p(ufl, fabric_tensor(ufl, ac), S_hat, k)
            Sigma -= ufl.Identity(3)
        work = -pp * ufl.inner(Sigma, self.D3(v))
        work += 2 * self.eta_min * ufl.inner(self.D3(u), self.D3(v))
        F = self._balance(u, p, v, q, work, r, dx)
        if P.wall == "coulomb":
            F += self._coulomb_fabric(u, p, a, v, q, coef)
        F += self._fabric_residual(a, psi, uc if frozen else u)
        return F

    def _fabric_residual(self, a, psi, u):
        ufl = self.ufl
        A = fabric_tensor(ufl, a)
        src = fabric_source(ufl, A, self.D3(u), spin_tensor(ufl, u), self.k, self.eps / 2)
        zero = ufl.as_vector([0.0, 0.0, 0.0])
        n = ufl.FacetNormal(self.mesh)
        F = transport_residual(
            ufl, a, psi, u, in_plane(ufl, src), self.r, n, self.dx, self.dS, self.ds(TOP), zero
        )
        # transport = 0: the fabric held isotropic (the first stage solves the flow alone)
        return self.transport * F + (1 - self.transport) * ufl.inner(a, psi) * self.dx

    def _coulomb_fabric(self, u, p, a, v, q, coef):
        """Coulomb slip on the walls by Nitsche's method, as in the mu(I) solver, with the
        model's normal stress in the consistency term and its secant viscosity as the
        scale of the symmetric and penalty terms."""
        ufl = self.ufl
        uc, pc, ac = coef
        n = ufl.FacetNormal(self.mesh)
        n3 = ufl.as_vector([n[0], n[1], 0])
        pp, _, Sigma = self.stress_parts(u, p, a) if uc is u else self.stress_parts(uc, pc, ac)
        eta = self.secant_viscosity(uc, pc, ac)
        tau = -p * ufl.Identity(3) - pp * Sigma + 2 * self.eta_min * self.D3(u)
        tau_nn = ufl.dot(n3, ufl.dot(tau, n3))
        sym_nn = -q + 2 * eta * ufl.dot(n, ufl.dot(ufl.sym(ufl.grad(v)), n))
        return self._nitsche(u, v, tau_nn, sym_nn, eta, pp, None if uc is u else uc)

    # --- solving ---------------------------------------------------------------------------
    def _problem(self, prefix: str, **changes):
        from dolfinx.fem.petsc import NonlinearProblem

        opts = {
            "snes_type": "newtonls",
            "snes_linesearch_type": "cp",
            "snes_rtol": 1e-9,
            "snes_atol": 1e-10,
            "snes_stol": 1e-11,
            "snes_max_it": NEWTON_ITERATIONS,
            "ksp_type": "preonly",
            "pc_type": "lu",
            "pc_factor_mat_solver_type": "mumps",
            "mat_mumps_icntl_14": 400,
            **changes,
        }
        if opts["snes_type"] != "newtonls":  # PETSc warns at exit of options never used
            del opts["snes_linesearch_type"]
        return self.watch(
            NonlinearProblem(
                self.F, self.w, bcs=self.bcs, petsc_options_prefix=prefix, petsc_options=opts
            )
        )

    def _newton(self, prefix: str):
        return self._problem(prefix)

    def _trust_region(self):
        """Newton with a trust region instead of a line search: slower, but it converges
        where the line search stalls (small eps, the walls' shear layers)."""
        if getattr(self, "_tr_problem", None) is None:
            self._tr_problem = self._problem(
                "hopperflow_fabric_tr_", snes_type="newtontr", snes_max_it=TRUST_ITERATIONS
            )
        return self._tr_problem

    def _first_attempt(self, problem):
        """From the prediction, the Newton that converged last (the trust region once the
        line search has needed it)."""
        return self._trust_region() if getattr(self, "_trust_first", False) else problem

    def _attempts(self, problem, start, last_resort: bool = True) -> tuple[str, int]:
        """Newton with a line search and Newton with a trust region from ``start`` (the
        one that converged last first), then (with ``last_resort``) a Picard round
        followed by Newton."""
        its = 0
        attempts = ["newton", "trust"]
        if getattr(self, "_trust_first", False):
            attempts.reverse()
        for name in (*attempts, *(["picard"] if last_resort else [])):
            attempt = self._trust_region() if name == "trust" else problem
            if name == "picard":
                ok, more = self._solve_with(self._picard())
                its += more
            ok, more = self._solve_with(attempt)
            its += more
            if ok:
                self._trust_first = name == "trust"
                return name, its
            self._set(start)
        return "", its

    def rigid_fraction(self) -> float:
        """Volume fraction of the hopper where ``|D| < eps/2`` (the fabric's stand-in)."""
        return self.assemble(self.rigid_volume) / self.assemble(self.volume)

    def rigid_report(self) -> dict:
        """The near-rigid fraction at the final eps, with what it means."""
        eps = float(self.eps.value)
        P = self.p
        return {
            "fraction": float(self.rigid_fraction()),
            "eps": eps,
            "strain_rate_below_per_s": eps / 2 * math.sqrt(P.g / P.half),
            "meaning": "volume fraction (of the whole hopper) where |D| < eps/2: the fabric "
            "there relaxes to the isotropic stand-in",
        }

    def fields(self):
        self.phase = "measurements"
        return FabricFields(self)

    def warm_constants(self) -> None:
        """The fabric transported and coupled (theta = 1), as at the end of :meth:`solve`."""
        self.theta.value = 1.0
        self.transport.value = 1.0

    def solve(self) -> Solution:
        P = self.p
        sol = self.solution
        t0 = time.perf_counter()
        self.phase = "Stokes guess"
        st = self.stokes()
        sol.stages.append(st)
        self._report(st)
        self.phase = "Newton's set-up (its forms and matrix pattern)"
        problem = self._newton("hopperflow_fabric_")
        em0 = P.eta_min_start
        try:
            self.theta.value = 0.0
            for kind, on in (("friction", 0.0), ("transport", 1.0)):
                self.transport.value = on
                first = self._step(problem, kind, P.eps[0], em0)
                sol.stages.append(first)
                self._report(first)
                if not first.converged:
                    what = "constant-friction flow" if on == 0 else "fabric on that flow"
                    raise NotConverged(
                        f"Newton did not converge at the first stage ({what}, eps = "
                        f"{P.eps[0]:g}) from the Stokes guess",
                        sol.stages,
                    )
            prev = self._couple(problem, P.eps[0], em0, sol.stages)
            self._eps_and_eta_min(problem, prev, sol)
        finally:
            sol.timings = {"mesh_s": self.t_mesh, "solve_s": time.perf_counter() - t0}
        return sol

    def _couple(self, problem, eps, eta_min, stages) -> Stage:
        """Switch the fabric on: theta from 0 to 1 (halving a failed step, three times)."""
        done, cuts = 0.0, 0
        steps = list(COUPLING_STEPS)
        while steps:
            th = steps[0]
            self.theta.value = th
            st = self._step(problem, "fabric", eps, eta_min)
            if st.converged:
                done = th
                steps.pop(0)
                if not steps:
                    stages.append(st)
                    self._report(st)
                    return st
                continue
            cuts += 1
            if cuts > 3:
                stages.append(st)
                self._report(st)
                raise NotConverged(
                    f"Newton did not converge switching the fabric on (reached theta = "
                    f"{done:g} of 1; tried the step whole and cut in 2, 4 and 8, "
                    f"{self.TRIED})",
                    stages,
                )
            self.theta.value = done
            steps.insert(0, (done + th) / 2)
        raise AssertionError("unreachable")

    def _eps_and_eta_min(self, problem, prev, sol) -> None:
        e_prev, back = self._eps_schedule(problem, prev, sol)
        self.eps_final = self._eta_min_from(problem, e_prev, back, sol)


class FabricFields(Fields):
    """The fields of :class:`~.solver.Fields` with the model's: ``eta`` is its friction
    coefficient ``b1 + b2 A:S_hat`` [-] here (not a viscosity), ``A_xx, A_xz, A_zz, A_33``
    the fabric [-], ``A_S`` = ``A:S_hat`` [-], ``s33`` the hoop (cone) or along-slot
    (wedge) stress [Pa], ``angle`` the major principal stress's angle from the vertical
    [deg] and ``rigid`` 1 where ``|D| < eps/2`` (the fabric's isotropic stand-in), else 0.
    """

    NAMES = (
        *Fields.NAMES, "s33", "A_xx", "A_xz", "A_zz", "A_33", "A_S", "angle", "rigid",
    )  # fmt: skip
    GRID_NAMES = ("speed", "p", "A_S", "rigid", "angle")

    def expressions(self, solver) -> dict:
        ufl, P = solver.ufl, solver.p
        u, p, a = solver.w.split()
        U, S, T = self.scales(P)
        pp, mag, Sigma = solver.stress_parts(u, p, a, on_axis=True)
        D = solver.D3(u, on_axis=True)
        sig = p * ufl.Identity(3) + pp * Sigma - 2 * solver.eta_min * D
        A = fabric_tensor(ufl, a)
        S_hat = rate_direction(ufl, D, mag)
        AS = ufl.inner(A, S_hat)
        k = solver.flow_constants(solver.rate_friction(D, pp, mag))
        gam = 2 * half_norm(ufl, D)
        out = {
            "speed": U * ufl.sqrt(ufl.dot(u, u)),
            "p": S * p,
            "eta": k.b1 + k.b2 * AS,
            "gamma": gam / T,
            "I": gam * (P.particle_diameter / P.half) / ufl.sqrt(P.phi * pp),
            "sxx": S * sig[0, 0],
            "szz": S * sig[1, 1],
            "sxz": S * sig[0, 1],
            "ux": U * u[0],
            "uz": U * u[1],
            "s33": S * sig[2, 2],
            "A_xx": a[0],
            "A_xz": a[1],
            "A_zz": a[2],
            "A_33": -a[0] - a[2],
            "A_S": AS,
            "angle": principal_angle(ufl, sig[0, 0], sig[1, 1], sig[0, 1]),
            "rigid": ufl.conditional(ufl.lt(gam, solver.eps), 1.0, 0.0),
        }
        return out


def principal_angle(ufl, sxx, szz, sxz):
    """Angle [deg] of the major principal (compressive) stress from the vertical."""
    return ufl.atan2(2 * sxz, szz - sxx) / 2 * (180 / math.pi)


__all__ = ["FabricFields", "FabricSolver", "principal_angle", "strain_rate_3d"]
