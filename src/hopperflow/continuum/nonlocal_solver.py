"""mu(I) with a grain scale: the nonlocal granular fluidity in the hopper.

The model of Kamrin & Koval (2012, Phys. Rev. Lett. 108, 178301,
doi:10.1103/PhysRevLett.108.178301) in the three-dimensional form of Henann & Kamrin
(2013, Proc. Natl. Acad. Sci. USA 110, 6730, doi:10.1073/pnas.1219153110): the
deviatoric stress is ``tau = (p / g) 2 D`` (so that ``mu = |tau| / p = |gamma| / g``),
and the granular fluidity ``g`` obeys, steady,

.. math::  \\xi^2 \\nabla^2 g = g - g_{loc}(\\mu, p),\\qquad
           \\xi = \\frac{A\\,d}{\\sqrt{|\\mu - \\mu_s|}},\\qquad
           g_{loc} = \\sqrt{\\frac{p}{\\rho_p d^2}}\\,\\frac{\\mu - \\mu_s}{\\mu\\, b}
           \\ (\\mu > \\mu_s),\\ 0\\ \\text{otherwise},

the local law ``g = g_loc`` being the linear ``mu = mu_s + b I`` (Henann & Kamrin's
local rheology), with ``b = (mu_2 - mu_s) / I0`` the initial slope of the
Jop et al. (2006) constants of the material; ``A`` the nonlocal amplitude (the default
0.48, Henann & Kamrin's glass-bead calibration on split-bottom cells: an input, stated
beside every result).

Written for Newton, in the mu(I) solver's units (:mod:`.solver`; the fluidity in
``sqrt(g / R)``), the fluidity is a third field (P1 beside the Taylor-Hood pair), the
equation multiplied by ``|mu - mu_s|``,

.. math::  \\int A^2 d^2\\,\\nabla g\\cdot\\nabla w
           + m(\\mu)\\,(g - g_{loc})\\,w \\;r\\,dx = 0,\\qquad
           m = \\sqrt{(\\mu-\\mu_s)^2 + \\delta^2 + \\epsilon^2},\\ \\delta = (A d/\\xi_{max})^2,

so that ``A -> 0`` is the local law itself and ``xi <= xi_max`` (the cap, default the
hopper's width at the top, where ``xi`` diverges at ``mu = mu_s``). Boundary conditions:
``grad g . n = 0`` on the walls and the free top as Henann & Kamrin (and Kamrin &
Henann 2015, Soft Matter 11, 179, doi:10.1039/C4SM01838A, on free surfaces), on the axis
by symmetry; on the outlet (open in the literature) ``fluidity_outlet``: ``'local'``
(``g = g_loc`` weakly, by a penalty ``100 (A d)^2 / h``: the grains leave in free fall,
where the local law holds) or ``'zero-flux'``. ``fluidity_law = 'jop'`` inverts the
material's Jop law for ``g_loc`` instead of the linear one,
``I(mu) = I0 (mu - mu_s)_+ / (mu_2 - mu)_+`` (:data:`JOP_ROOM`).
Regularised as the local solver is: with ``G = g_+ + eps / mu_s`` (``g_+`` a smooth
positive part) the viscosity is ``eta_min + p_+ / G`` -- in a rigid zone the local
solver's ``mu_s p_+ / eps`` -- and ``mu = |gamma| / G``; ``g_loc``'s ratio
``(mu - mu_s)_+ / mu`` is written ``(|gamma| - mu_s G)_+ / sqrt(|gamma|^2 + eps^2)``.
The continuation (eps, then eta_min, the fallbacks) is the mu(I) solver's.
"""

from __future__ import annotations

import time

from .solver import (
    OUTLET,
    PRESSURE_SMOOTHING,
    QUADRATURE_DEGREE,
    Fields,
    HopperSolver,
    Stage,
)

#: The fluidity's Lagrange degree (P1 beside the Taylor-Hood pair; P2 was tried: the same
#: Newton failures at small eta_min, three times the fluidity's unknowns).
FLUIDITY_DEGREE = 1
#: The outlet's weak ``g = g_loc``: the penalty ``OUTLET_PENALTY (A d)^2 / h``, as the
#: walls' Nitsche penalty is in the momentum balance.
OUTLET_PENALTY = 100.0
#: Jop's local law inverted, ``I(mu) = I0 (mu - mu_s) / (mu_2 - mu)``: ``mu_2 - mu`` by its
#: smooth positive part, this fraction of ``mu_2 - mu_s`` wide (I finite, and rising, where
#: the fluidity's spreading takes mu past mu_2).
JOP_ROOM = 0.01


class NonlocalSolver(HopperSolver):
    """The hopper with mu(I) made nonlocal by the granular fluidity (module docstring)."""

    #: Where the first eps stage starts from (for the one-line error).
    FIRST_GUESS = "the local mu(I) flow (else the Stokes flow)"

    def _elements(self, bu, cell) -> list:
        """Taylor-Hood and the fluidity (Lagrange, :data:`FLUIDITY_DEGREE`)."""
        return [*super()._elements(bu, cell), bu.element("Lagrange", cell, FLUIDITY_DEGREE)]

    def _nonlocal_constants(self) -> None:
        P = self.p
        self.d_hat = P.particle_diameter / P.half
        self.b = (P.mu_2 - P.mu_s) / P.I0
        self.A = float(P.nonlocal_amplitude)
        # a Constant: solves at other amplitudes share the compiled forms (the JIT's cache)
        self.A_c = self.dolfinx.fem.Constant(self.mesh, self.PETSc.ScalarType(self.A))
        self.delta_mu = (self.A_c * P.particle_diameter / P.xi_cap) ** 2

    def fluidity_parts(self, u, p, g, on_axis: bool = False) -> dict:
        """The rheology's parts at ``(u, p, g)``: ``eta`` (with the floor), ``pp``
        (``p_+``), ``gam`` (``|gamma|``), ``mu`` (``|tau| / p`` of the flow part), ``g_loc``
        and ``m`` (the regularised ``|mu - mu_s|``), in the solver's units."""
        ufl, P = self.ufl, self.p
        pp = 0.5 * (p + ufl.sqrt(p * p + PRESSURE_SMOOTHING**2))
        Du = self.D(u, on_axis)
        gam = ufl.sqrt(2 * ufl.inner(Du, Du))
        floor = self.eps / P.mu_s
        G = 0.5 * (g + ufl.sqrt(g * g + floor**2)) + floor
        mu = gam / G
        S = ufl.sqrt(P.phi * pp) / self.d_hat  # sqrt(p / rho_p) / d
        x = gam - P.mu_s * G  # (mu - mu_s) G: its smooth positive part, eps wide
        x_pos = 0.5 * (x + ufl.sqrt(x * x + self.eps**2))
        excess = x_pos / ufl.sqrt(gam**2 + self.eps**2)  # (mu - mu_s)_+ / mu
        if P.fluidity_law == "jop":  # I(mu)/mu = I0 (mu - mu_s)_+ / (mu (mu_2 - mu))
            room = (P.mu_2 - P.mu_s) - x_pos / G  # mu_2 - mu, its positive part smooth
            c = JOP_ROOM * (P.mu_2 - P.mu_s)
            g_loc = S * P.I0 * excess / (0.5 * (room + ufl.sqrt(room * room + c * c)))
        else:  # I(mu)/mu = (mu - mu_s)_+ / (b mu)
            g_loc = S / self.b * excess
        return {
            "eta": self.eta_min + pp / G,
            "pp": pp,
            "gam": gam,
            "mu": mu,
            "g_loc": g_loc,
            # |mu - mu_s| smoothed: by the cap's delta, and by eps along the continuation
            # (the kink at mu = mu_s, every flowing zone's edge, is what Newton fails on)
            "m": ufl.sqrt((mu - P.mu_s) ** 2 + self.delta_mu**2 + self.eps**2),
        }

    def viscosity(self, u, p, on_axis: bool = False, g=None):
        """``(eta, p_+, |gamma|)`` at the fluidity ``g`` (default the iterate's)."""
        parts = self.fluidity_parts(u, p, self._g if g is None else g, on_axis)
        return parts["eta"], parts["pp"], parts["gam"]

    def _fluidity_residual(self, g, w, parts):
        ufl = self.ufl
        Ad2 = (self.A_c * self.d_hat) ** 2
        F = (
            (Ad2 * ufl.inner(ufl.grad(g), ufl.grad(w)) + parts["m"] * (g - parts["g_loc"]) * w)
            * self.r
            * self.dx
        )
        if self.p.fluidity_outlet == "local":  # g = g_loc on the outlet, weakly (a penalty)
            h = ufl.CellDiameter(self.mesh)
            F += OUTLET_PENALTY * Ad2 / h * (g - parts["g_loc"]) * w * self.r * self.ds(OUTLET)
        return F

    def _forms(self) -> None:
        fem, ufl, PETSc = self.dolfinx.fem, self.ufl, self.PETSc
        P, msh = self.p, self.mesh
        self._nonlocal_constants()
        self.eps = fem.Constant(msh, PETSc.ScalarType(P.eps[0]))
        self.eps_wall = fem.Constant(msh, PETSc.ScalarType(P.eps[0]))
        self.eta_min = fem.Constant(msh, PETSc.ScalarType(P.eta_min_start))
        u, p, g = ufl.split(self.w)
        v, q, w = ufl.TestFunctions(self.W)
        self._g = g
        x = ufl.SpatialCoordinate(msh)
        self.r = x[0] if self.axi else 1.0
        self.dx = ufl.dx(domain=msh, metadata={"quadrature_degree": QUADRATURE_DEGREE})
        self.ds = ufl.Measure(
            "ds", domain=msh, subdomain_data=self.facets, metadata={"quadrature_degree": 4}
        )
        parts = self.fluidity_parts(u, p, g)
        self.w_frozen = fem.Function(self.W)
        uf, pf, gf = ufl.split(self.w_frozen)
        frozen = self.fluidity_parts(uf, pf, gf)
        F = self._residual(u, p, v, q, parts["eta"], parts["pp"], self.r, self.dx)
        F += self._fluidity_residual(g, w, parts)
        # the Picard Jacobian: viscosity, wall direction and the fluidity's coefficients
        # frozen (the fluidity's equation then linear in g)
        F_frozen = self._residual(u, p, v, q, frozen["eta"], frozen["pp"], self.r, self.dx, uf)
        F_frozen += self._fluidity_residual(g, w, frozen)
        self.F, self.bcs = F, self._bcs()
        self.J_picard = ufl.derivative(F_frozen, self.w, ufl.TrialFunction(self.W))
        self._flux_forms(u)

    def stokes(self):
        """The first guess: the Stokes solve, then the local mu(I) flow at the first eps
        stage (:meth:`local_flow`; where it fails, the Stokes flow), the fluidity at the
        local law's value on it; the stage counts the Newton iterations."""
        st = super().stokes()
        t0 = time.perf_counter()
        self.phase = "local mu(I) flow (first guess)"
        stokes = self.w.x.array.copy()
        ok, its = self.local_flow()
        if not ok:
            self._set(stokes)
        self._local_fluidity()
        W, C = self.W_C(self.rates()["out"])
        return Stage("stokes", None, None, True, st.newton_iterations + its, W, C,
                     st.seconds + time.perf_counter() - t0)  # fmt: skip

    def local_flow(self) -> tuple[bool, int]:
        """Newton at the first eps stage on the local mu(I) flow of the material's Jop
        constants (the mu(I) solver's viscosity; the fluidity held at zero meanwhile), from
        the iterate: whether it converged, and its iterations. From the Stokes guess the
        coupled Newton fails at that stage on the CI's hopper (smooth walls) and the Picard
        rounds take 42 iterations; from the local flow it converges in 4 (7 for this). The
        linear law's flow (Jop's at ``I0 -> infinity``) was tried for the guess: its Newton
        failed there (a failed factorisation at its third iteration)."""
        from dolfinx.fem.petsc import NonlinearProblem

        P = self.p
        self.eps.value = self.eps_wall.value = P.eps[0]
        self.eta_min.value = P.eta_min_start
        if getattr(self, "_local_problem", None) is None:
            ufl = self.ufl
            u, p, g = ufl.split(self.w)
            v, q, w = ufl.TestFunctions(self.W)
            eta, pp, _ = HopperSolver.viscosity(self, u, p)
            F = self._residual(u, p, v, q, eta, pp, self.r, self.dx) + g * w * self.r * self.dx
            self._local_problem = self.watch(NonlinearProblem(
                F, self.w, bcs=self.bcs, petsc_options_prefix="hopperflow_local_",
                petsc_options=self.newton_options(),
            ))  # fmt: skip
        return self._solve_with(self._local_problem)

    def _local_fluidity(self) -> None:
        """The fluidity at the local law's value on the iterate's flow, ``|gamma| / mu(I)``."""
        fem, ufl = self.dolfinx.fem, self.ufl
        u, p, _ = self.w.split()
        P = self.p
        pp = 0.5 * (p + ufl.sqrt(p * p + PRESSURE_SMOOTHING**2))
        Du = self.D(u, on_axis=True)  # at the nodes: the axis's hoop rate by its limit
        gam = ufl.sqrt(2 * ufl.inner(Du, Du))
        S = ufl.sqrt(P.phi * pp) / self.d_hat
        inertial = gam / (S + 1e-12)
        if P.fluidity_law == "jop":
            mu = P.mu_s + (P.mu_2 - P.mu_s) * inertial / (P.I0 + inertial)
        else:
            mu = P.mu_s + self.b * inertial
        local = gam / mu  # g = |gamma| / mu(I), the local law's
        Vg, dofs = self.W.sub(2).collapse()
        f = fem.Function(Vg)
        f.interpolate(fem.Expression(local, Vg.element.interpolation_points))
        self.w.x.array[dofs] = f.x.array
        self.w.x.scatter_forward()

    def fields(self):
        self.phase = "measurements"
        return NonlocalFields(self)


class NonlocalFields(Fields):
    """The mu(I) solver's fields and the fluidity ``fluidity`` [1/s] and the cooperativity
    length ``xi`` [m] (capped as in the solve)."""

    #: The mu(I) solver's fields and the fluidity's two.
    NAMES = (*Fields.NAMES, "fluidity", "xi")

    def expressions(self, solver) -> dict:
        ufl = solver.ufl
        u, p, g = solver.w.split()
        parts = solver.fluidity_parts(u, p, g, on_axis=True)
        out = self.flow_expressions(solver, u, p, parts["eta"], parts["pp"], parts["gam"])
        _, _, T = self.scales(solver.p)
        out["fluidity"] = g / T
        out["xi"] = solver.A * solver.p.particle_diameter / ufl.sqrt(parts["m"])
        return out
