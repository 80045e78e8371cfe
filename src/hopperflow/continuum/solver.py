"""Steady incompressible mu(I) flow in a hopper, planar (wedge) or axisymmetric (cone).

The model (Jop, Forterre & Pouliquen, Nature 441, 727, 2006) with inertia,

.. math::  \\rho_b (u\\cdot\\nabla) u = \\nabla\\cdot(-p I + 2\\eta D) + \\rho_b g,\\qquad
           \\nabla\\cdot u = 0,

is solved on half the hopper (the axis a symmetry line) in units of the outlet's
half-width ``R``: lengths ``R``, velocities ``sqrt(g R)``, stresses ``rho_b g R``,
viscosities ``rho_b sqrt(g R) R``. The viscosity is written bounded as ``p -> 0`` and
``|gamma| -> 0``,

.. math::  \\eta = \\eta_{min} + \\frac{\\mu_s p_+}{\\sqrt{|\\dot\\gamma|^2+\\epsilon^2}}
           + \\frac{(\\mu_2-\\mu_s)\\,p_+}{I_0 (R/d)\\sqrt{\\phi p_+} + |\\dot\\gamma|},

``|gamma| = sqrt(2 D:D)`` (the hoop rate ``u_r/r`` included in a cone), the last two
terms exactly ``mu(I) p / |gamma|`` at ``eps = 0`` with ``I = |gamma| d / sqrt(p/rho_p)``;
``p_+`` is a smooth positive part, ``(p + sqrt(p^2 + 1e-12))/2``. ``eps`` and
``eta_min`` are regularisations, not physics: ``eps`` is continued down until the flow
rate stops changing (by less than ``rtol`` over each of two stages), then ``eta_min`` is
halved down to its target and ``W`` is
extrapolated to ``eta_min = 0`` (Aitken's delta-squared on the last three halvings, a
linear extrapolation if they do not contract).

Taylor-Hood P2-P1 elements on a gmsh mesh refined towards the outlet; Newton (PETSc
SNES, the full Jacobian from UFL, a critical-point line search) with MUMPS; where Newton
stalls (the near-rigid zones make the full Jacobian nearly singular on fine meshes),
rounds of 40 Picard iterations (the viscosity frozen at each iterate) bring it close
enough for Newton to converge; the first guess a Stokes solve at a large constant
viscosity. Boundary conditions: outlet
traction-free (W is an output); top kept full, ``u_x = 0`` with a normal traction (the
surcharge, 0 by default); axis ``u_x = 0``; walls no-slip, or Coulomb slip with
``|tau| = mu_w p_+`` regularised as ``u_t / sqrt(|u_t|^2 + eps^2)`` and the
impermeability imposed by Nitsche's method (symmetric, penalty ``100 eta / h``).
Everything runs unchanged under ``mpiexec -n N``.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from ._engine import modules
from .inputs import ContinuumInputs

OUTLET, WALL, TOP, AXIS = 1, 2, 3, 4
QUADRATURE_DEGREE = 4
NITSCHE_PENALTY = 100.0  # symmetric Nitsche needs a large enough penalty for P2 (10 fails)
PICARD_ITERATIONS = 40  # a round of the fallback: fixed-point steps before Newton again
PICARD_ROUNDS = 2
STEP_CUTS = 3  # a failed continuation step is retried in 2, 4 and 8 pieces
#: An eps stage after one W settled over (it can only confirm it) is retried in 2 pieces,
#: without the slow fallbacks: where that fails the continuation stops at the stage before
#: (measured on the tall slot, H = 5 B, with NSD at mu = 0.3 and no-slip walls: the
#: confirming stage's 3 minutes of 8 pieces, Picard and pseudo-transient continuation
#: ended in failure all the same).
CONFIRMING_CUTS = 1
#: A Newton attempt still above this fraction of its first residual after
#: STALL_ITERATIONS iterations stops. Measured over every Newton attempt of the
#: microstructural model's solves in the DEM runs' hopper (36 cases): of the 31
#: converged attempts that took more than 10 iterations, the slowest (the trust region's)
#: stood at 0.46 of its first residual at the tenth and converged at the 21st (the cone
#: without NSD at mu = 1, Coulomb walls, eps = 0.00707); a tenth instead of a half would
#: have stopped 5 of the 31 (that one among them: tried, the solve of that cone stopped
#: its eps continuation at 0.01 instead of 0.005).
STALL_ITERATIONS = 10
STALL_FRACTION = 0.5
#: The eta_min halvings a solve needs before it may stop short of its target (with the
#: start, two floors: W's extrapolation to eta_min = 0 needs them).
MIN_ETA_MIN_STAGES = 1
#: Where not even the first halving converges, the floors above the start that W's
#: extrapolation to eta_min = 0 is taken from instead (multiples of the start). Measured
#: on the tall smooth-walled cone (the microstructural model, mu = 0.3): the first
#: halving fails at the outlet's rim, where p -> 0 leaves eta_min the only viscosity,
#: while the floors above the start converge; W is then reported at the start, its
#: eta_min error the longer extrapolation.
ETA_MIN_UP = (2.0, 4.0)
PRESSURE_SMOOTHING = 1e-6  # the p_+ smoothing, in units of rho_b g R
#: A Newton solve that stops on a small step (PETSc's SNORM_RELATIVE) counts as converged
#: only where its residual is within this of zero (1000 times ``snes_atol``): a trust
#: region whose radius has collapsed stops on a small step too, far from a solution.
#: Measured on the DEM runs' slot and cone: the trust region stopped so at residuals of
#: 2e-5 to 1.3e-4 (the W reported then moved by up to 0.3 % between two such states of
#: one mesh), where a converged stage ends at 1e-15 to 5e-11.
SMALL_STEP_RESIDUAL = 1e-7


class NotConverged(SolverError):
    """Newton failed at a continuation stage; ``stages`` holds the stages that did not."""

    def __init__(self, message, stages):
        super().__init__(message)
        self.stages = stages


@dataclass
class Stage:
    """One converged (or failed) continuation stage."""

    kind: str  # "stokes", "eps" or "eta_min"
    eps: float | None
    eta_min: float | None
    converged: bool
    newton_iterations: int
    W: float | None
    C: float | None
    seconds: float
    #: how it converged: "newton" (from the last stage's solution), "predictor" (Newton
    #: from the secant prediction), "picard", "trust" (the fallbacks) or "ptc"
    method: str = ""
    #: the pieces the step was taken in (1: whole; 2, 4 or 8 after failures)
    pieces: int = 1

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Solution:
    """What one solve produced (before the run directory)."""

    inputs: ContinuumInputs
    stages: list = field(default_factory=list)
    dofs: int = 0
    cells: int = 0
    ranks: int = 1
    eps_converged: float | None = None
    #: why the eta_min halvings stopped before their target (None: they reached it)
    eta_min_stopped: str | None = None
    #: the eps at which the Coulomb wall law's regularisation was held (None: not held)
    wall_eps_held: float | None = None
    #: where eta_min's stages failed at the last eps and ran at the eps stage before it:
    #: (the last eps, the eps they ran at, why they failed); None otherwise
    eps_back: tuple | None = None
    #: why the eps continuation stopped at a stage W had settled over (one stage, not the
    #: two of the test) instead of failing (None: it did not stop so)
    eps_stopped: str | None = None
    timings: dict = field(default_factory=dict)


def strain_rate(ufl, u, mesh, axisymmetric: bool, on_axis: bool = False):
    """``D = sym(grad u)``; axisymmetric ``(r, z)``: the 3x3 tensor with the hoop rate
    ``u_r / r`` (with ``on_axis``, its limit ``du_r/dr`` on the axis itself, for fields
    interpolated at nodes; quadrature points never lie on the axis)."""
    e = ufl.sym(ufl.grad(u))
    if not axisymmetric:
        return e
    x = ufl.SpatialCoordinate(mesh)
    hoop = u[0] / x[0]
    if on_axis:
        hoop = ufl.conditional(ufl.gt(x[0], 1e-12), hoop, ufl.grad(u)[0, 0])
    return ufl.as_tensor([[e[0, 0], e[0, 1], 0], [e[1, 0], e[1, 1], 0], [0, 0, hoop]])


def divergence(ufl, u, mesh, axisymmetric: bool):
    """``div u``; axisymmetric ``(r, z)``: ``du_r/dr + u_r/r + du_z/dz``."""
    if not axisymmetric:
        return ufl.div(u)
    return ufl.div(u) + u[0] / ufl.SpatialCoordinate(mesh)[0]


class HopperSolver:
    """The finite-element problem of one hopper; :meth:`solve` runs the continuation."""

    #: What a failed stage tried (for the one-line error).
    TRIED = (
        "Newton with a critical-point line search and LU, then Picard rounds, then "
        "pseudo-transient continuation"
    )
    #: Where the first eps stage starts from (for the one-line error).
    FIRST_GUESS = "the Stokes guess"

    def __init__(self, inputs: ContinuumInputs, comm=None, progress=None, interrupts=None):
        from .._signals import IDLE

        self.p = inputs
        self.progress = progress
        self.interrupts = IDLE if interrupts is None else interrupts
        dolfinx, ufl, basix_ufl, gmsh, MPI, PETSc = modules()
        self.dolfinx, self.ufl, self.basix_ufl, self.gmsh = dolfinx, ufl, basix_ufl, gmsh
        self.MPI, self.PETSc = MPI, PETSc
        self.comm = MPI.COMM_WORLD if comm is None else comm
        self.axi = inputs.geometry == "cone"
        self.phase = "meshing"
        t0 = time.perf_counter()
        self._mesh()
        self.t_mesh = time.perf_counter() - t0
        self.interrupts.check()
        self.phase = "assembly of the forms"
        self._spaces()
        self._forms()
        self.solution = Solution(inputs, dofs=self.dofs, cells=self.cells, ranks=self.comm.size)
        from .robust import Path

        self.path = Path()
        self.predictor = inputs.predictor
        self.ptc = inputs.pseudo_transient

    # --- geometry and mesh -----------------------------------------------------------------
    @property
    def H(self) -> float:
        """The fill height over the outlet's half-width (the solver's unit of length)."""
        return self.p.height / self.p.half

    @property
    def R_top(self) -> float:
        """The top's half-width over the outlet's."""
        return 1.0 + self.H * math.tan(self.p.alpha)

    def _mesh(self) -> None:
        from ._meshing import Session

        with Session(self.gmsh) as session:
            self.gmsh.model.add("hopper")
            if self.comm.rank == 0:
                self._geometry()
            session.generate(self.comm, self.interrupts)
            data = self.dolfinx.io.gmsh.model_to_mesh(
                self.gmsh.model, self.comm, 0, gdim=2, partitioner=self._partitioner()
            )
        self.mesh, self.facets = data.mesh, data.facet_tags

    def _geometry(self) -> None:
        """The hopper's cross-section in gmsh (rank 0), the element size growing from the
        outlet."""
        gmsh, p = self.gmsh, self.p
        h_out = p.h_outlet / p.half
        h_far = h_out * p.mesh_growth
        g = gmsh.model.geo
        if p.half_domain:
            corners = [(0, 0), (1.0, 0), (self.R_top, self.H), (0, self.H)]
            tags = (OUTLET, WALL, TOP, AXIS)
        else:  # the whole cross-section of a wedge
            corners = [(-1.0, 0), (1.0, 0), (self.R_top, self.H), (-self.R_top, self.H)]
            tags = (OUTLET, WALL, TOP, WALL)
        pts = [g.addPoint(x, z, 0) for x, z in corners]
        lines = [g.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
        surface = g.addPlaneSurface([g.addCurveLoop(lines)])
        g.synchronize()
        names = {OUTLET: "outlet", WALL: "wall", TOP: "top", AXIS: "axis"}
        for tag in dict.fromkeys(tags):
            group = [line for line, t in zip(lines, tags, strict=True) if t == tag]
            gmsh.model.addPhysicalGroup(1, group, tag, names[tag])
        gmsh.model.addPhysicalGroup(2, [surface], 1, "hopper")
        f = gmsh.model.mesh.field
        f.add("Distance", 1)
        f.setNumbers(1, "CurvesList", [lines[0]])
        f.setNumber(1, "Sampling", 200)
        f.add("Threshold", 2)
        f.setNumber(2, "InField", 1)
        f.setNumber(2, "SizeMin", h_out)
        f.setNumber(2, "SizeMax", h_far)
        f.setNumber(2, "DistMin", 0.25)
        f.setNumber(2, "DistMax", 0.25 + 4.0 * (h_far / h_out) * h_out)
        more = self._refinements(f, lines, h_far)
        if more:
            f.add("Min", 9)
            f.setNumbers(9, "FieldsList", [2, *more])
        f.setAsBackgroundMesh(9 if more else 2)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)

    def _refinements(self, f, lines, h_far) -> list:
        """Further gmsh size fields (their ids, 3 to 8), the smallest size wins: none for
        mu(I)."""
        return []

    def _partitioner(self):
        """The cell partitioner of the mesh (None: DOLFINx's default, no ghosts)."""
        return None

    # --- spaces, forms -------------------------------------------------------------------
    def _elements(self, bu, cell) -> list:
        """The mixed space's elements: Taylor-Hood P2-P1 (a model with more fields adds
        its own after them)."""
        return [bu.element("Lagrange", cell, 2, shape=(2,)), bu.element("Lagrange", cell, 1)]

    def _spaces(self) -> None:
        fem, bu = self.dolfinx.fem, self.basix_ufl
        self.W = fem.functionspace(
            self.mesh, bu.mixed_element(self._elements(bu, self.mesh.basix_cell()))
        )
        self.V, _ = self.W.sub(0).collapse()
        self.Q, _ = self.W.sub(1).collapse()
        self.w = fem.Function(self.W)
        imap = self.W.dofmap.index_map
        self.dofs = imap.size_global * self.W.dofmap.index_map_bs
        self.cells = self.mesh.topology.index_map(2).size_global

    def D(self, u, on_axis: bool = False):
        return strain_rate(self.ufl, u, self.mesh, self.axi, on_axis)

    def div(self, u):
        return divergence(self.ufl, u, self.mesh, self.axi)

    def i0_rate(self, pp):
        """The shear rate at which ``I = I0`` at the pressure ``pp`` (these units):
        ``I0 (R/d) sqrt(phi p)``, ``I = |gamma| (d/R) / sqrt(phi p)``."""
        P = self.p
        return P.I0 * (P.half / P.particle_diameter) * self.ufl.sqrt(P.phi * pp)

    def viscosity(self, u, p, on_axis: bool = False):
        ufl, P = self.ufl, self.p
        pp = 0.5 * (p + ufl.sqrt(p * p + PRESSURE_SMOOTHING**2))
        Du = self.D(u, on_axis)
        gam = ufl.sqrt(2 * ufl.inner(Du, Du))
        local = self.i0_rate(pp)
        return (
            (
                self.eta_min
                + P.mu_s * pp / ufl.sqrt(gam**2 + self.eps**2)
                + (P.mu_2 - P.mu_s) * pp / (local + gam)
            ),
            pp,
            gam,
        )

    def _forms(self) -> None:
        fem, ufl, PETSc = self.dolfinx.fem, self.ufl, self.PETSc
        P, msh = self.p, self.mesh
        self.eps = fem.Constant(msh, PETSc.ScalarType(P.eps[0]))
        self.eps_wall = fem.Constant(msh, PETSc.ScalarType(P.eps[0]))  # the wall law's
        self.eta_min = fem.Constant(msh, PETSc.ScalarType(P.eta_min_start))
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        x = ufl.SpatialCoordinate(msh)
        r = x[0] if self.axi else 1.0
        dx = ufl.dx(metadata={"quadrature_degree": QUADRATURE_DEGREE})
        ds = ufl.Measure(
            "ds", domain=msh, subdomain_data=self.facets, metadata={"quadrature_degree": 4}
        )
        self.ds, self.r = ds, r
        eta, pp, _ = self.viscosity(u, p)
        # the same residual with the viscosity and the wall's friction taken from a frozen
        # copy of the iterate: its derivative is the Picard (fixed-point) Jacobian, the
        # robust fallback where the full Newton Jacobian of the near-plastic law fails
        self.w_frozen = fem.Function(self.W)
        uf, pf = ufl.split(self.w_frozen)
        eta_f, pp_f, _ = self.viscosity(uf, pf)
        F = self._residual(u, p, v, q, eta, pp, r, dx, uf=None)
        F_frozen = self._residual(u, p, v, q, eta_f, pp_f, r, dx, uf=uf)
        self.F, self.bcs = F, self._bcs()
        self.J_picard = ufl.derivative(F_frozen, self.w, ufl.TrialFunction(self.W))
        self._flux_forms(u)

    def _bcs(self) -> list:
        """No-slip walls (Dirichlet, where asked); ``u_x = 0`` on the top and the axis."""
        fem = self.dolfinx.fem
        P, tdim = self.p, self.mesh.topology.dim
        bcs = []
        if P.wall == "no-slip":
            dofs = fem.locate_dofs_topological(
                (self.W.sub(0), self.V), tdim - 1, self.facets.find(WALL)
            )
            bcs.append(fem.dirichletbc(fem.Function(self.V), dofs, self.W.sub(0)))
        Vx, _ = self.W.sub(0).sub(0).collapse()
        zero_x = fem.Function(Vx)
        for tag in (TOP, AXIS) if P.half_domain else (TOP,):
            dofs = fem.locate_dofs_topological(
                (self.W.sub(0).sub(0), Vx), tdim - 1, self.facets.find(tag)
            )
            bcs.append(fem.dirichletbc(zero_x, dofs, self.W.sub(0).sub(0)))
        return bcs

    def _flux_forms(self, u) -> None:
        """The outlet's, the top's and the wall's flux of ``u`` and the outlet's area."""
        fem, ufl = self.dolfinx.fem, self.ufl
        n, r, ds = ufl.FacetNormal(self.mesh), self.r, self.ds
        self.flux_out = fem.form(ufl.dot(u, n) * r * ds(OUTLET))
        self.flux_top = fem.form(-ufl.dot(u, n) * r * ds(TOP))
        self.flux_wall = fem.form(ufl.dot(u, n) * r * ds(WALL))
        self.area = fem.form(r * ds(OUTLET))

    def _residual(self, u, p, v, q, eta, pp, r, dx, uf=None):
        """The weak momentum and mass balance; ``uf`` (a frozen velocity) makes the wall's
        slip direction frozen too (for the Picard Jacobian)."""
        F = self._balance(u, p, v, q, 2 * eta * self.ufl.inner(self.D(u), self.D(v)), r, dx)
        if self.p.wall == "coulomb":
            F += self._coulomb_terms(u, p, v, q, eta, pp, r, uf)
        return F

    def _balance(self, u, p, v, q, stress_work, r, dx):
        """The weak momentum and mass balance of steady incompressible flow under gravity
        (units of rho_b g R) with the deviatoric stress's work ``stress_work`` (its
        ``tau : D(v)``), and the top's surcharge: shared by every rheology."""
        ufl = self.ufl
        g = ufl.as_vector([0.0, -1.0])
        F = (
            (
                ufl.inner(ufl.grad(u) * u, v)
                + stress_work
                - p * self.div(v)
                - q * self.div(u)
                - ufl.inner(g, v)
            )
            * r
            * dx
        )
        return F + self.surcharge_work(v)

    def surcharge_work(self, v):
        """The top's surcharge on the test function ``v`` (its Constant made once: one
        compiled form for every surcharge, the quasi-steady sequence's solves share the
        JIT's cache)."""
        ufl, P = self.ufl, self.p
        if getattr(self, "surcharge_hat", None) is None:
            s_hat = P.surcharge / (P.rho_b * P.g * P.half)
            self.surcharge_hat = self.dolfinx.fem.Constant(self.mesh, self.PETSc.ScalarType(s_hat))
        return self.surcharge_hat * ufl.dot(ufl.FacetNormal(self.mesh), v) * self.r * self.ds(TOP)

    def top_load(self, v):
        """The surcharge's work on the test function ``v`` as a load (the right-hand side
        of the Stokes guess, so that the guess carries the top's stress too)."""
        ufl = self.ufl
        return -self.surcharge_hat * ufl.dot(ufl.FacetNormal(self.mesh), v) * self.r * self.ds(TOP)

    def _coulomb_terms(self, u, p, v, q, eta, pp, r, uf=None):
        ufl = self.ufl
        n = ufl.FacetNormal(self.mesh)

        def normal_stress(w, s):  # n.S.n of the Cauchy stress -s I + 2 eta D(w), 2-D part
            e = ufl.sym(ufl.grad(w))
            return -s + 2 * eta * ufl.dot(n, ufl.dot(e, n))

        return self._nitsche(u, v, normal_stress(u, p), normal_stress(v, q), eta, pp, uf)

    def _nitsche(self, u, v, tau_nn, sym_nn, eta, pp, uf=None):
        """Coulomb slip on the walls by Nitsche's method: the traction ``tau_nn`` of the
        state and ``sym_nn`` of the test functions (the symmetric term), the penalty's
        viscosity ``eta``, the friction ``mu_w p_+`` along the slip direction (of ``uf``,
        a frozen velocity, for the Picard Jacobian)."""
        ufl = self.ufl
        n = ufl.FacetNormal(self.mesh)
        h = ufl.CellDiameter(self.mesh)
        un, vn = ufl.dot(u, n), ufl.dot(v, n)
        ut = u - un * n
        vt = v - vn * n
        w = ut if uf is None else uf - ufl.dot(uf, n) * n  # the slip direction's velocity
        slip = ut / ufl.sqrt(ufl.dot(w, w) + self.eps_wall**2)
        mu_w = float(self.p.wall_friction)
        return (
            (
                -tau_nn * vn
                - sym_nn * un
                + NITSCHE_PENALTY * eta / h * un * vn
                + mu_w * pp * ufl.dot(slip, vt)
            )
            * self.r
            * self.ds(WALL)
        )

    # --- measurements ----------------------------------------------------------------------
    def assemble(self, form) -> float:
        return float(self.comm.allreduce(self.dolfinx.fem.assemble_scalar(form), op=self.MPI.SUM))

    def rates(self) -> dict:
        """The outlet's flux, the top's and the wall's (nondimensional, half domain)."""
        # the whole cone / both halves of a slot (or the whole slot, solved whole)
        factor = 2 * math.pi if self.axi else (2.0 if self.p.half_domain else 1.0)
        return {
            "out": factor * self.assemble(self.flux_out),
            "top": factor * self.assemble(self.flux_top),
            "wall": factor * self.assemble(self.flux_wall),
        }

    def W_C(self, Q: float) -> tuple[float, float]:
        """Dimensional W [kg/s] (per metre of slot for a wedge) and C from a flux ``Q``."""
        P = self.p
        m = 2 if self.axi else 1
        W = P.rho_b * math.sqrt(P.g) * P.half ** (m + 0.5) * Q
        C = Q * (P.half / P.outlet) ** (m + 0.5)
        return W, C

    # --- solving ---------------------------------------------------------------------------
    def _newton(self, prefix: str):
        from dolfinx.fem.petsc import NonlinearProblem

        return self.watch(
            NonlinearProblem(
                self.F, self.w, bcs=self.bcs, petsc_options_prefix=prefix,
                petsc_options=self.newton_options(),
            )
        )  # fmt: skip

    @staticmethod
    def newton_options() -> dict:
        """PETSc's options of every Newton solve (SNES, LU by MUMPS)."""
        return {
            "snes_type": "newtonls",
            "snes_linesearch_type": "cp",
            "snes_rtol": 1e-9,
            "snes_atol": 1e-10,
            # a Newton step below 1e-11 of the solution is round-off: converged
            "snes_stol": 1e-11,
            "snes_max_it": 40,
            "ksp_type": "preonly",
            "pc_type": "lu",
            "pc_factor_mat_solver_type": "mumps",
            # room for the delayed pivots of the ill-conditioned near-rigid zones
            "mat_mumps_icntl_14": 400,
        }

    def watch(self, problem, stall: bool = True):
        """Stop ``problem``'s Newton at its next iteration once a signal has come (on any
        rank: the check is collective, and every rank iterates in step), and, with
        ``stall``, once it stalls: still above half its first residual after
        :data:`STALL_ITERATIONS` iterations (where Newton converges at all it has done so
        by then, in these problems; a stalled one only burns time). Every Newton problem
        passes here once; one with interior-facet integrals (the microstructural model's)
        gets its Jacobian without the structural zeros of DOLFINx's pattern
        (:mod:`._sparsity`: the same iterates, each factorisation cheaper), unless the
        solver's residual has branches (every problem's residual is that one or is built
        from the same terms: the Picard's frozen coefficients, the pseudo-time term)."""
        from ._sparsity import drop_structural_zeros

        if getattr(self, "_patterns", None) is None:
            self._patterns = {}  # one per Jacobian form of this mesh (_sparsity)
        drop_structural_zeros(problem, form=self.F, cache=self._patterns)
        PETSc = self.PETSc
        first = {}

        def monitor(snes, it, norm):
            if it == 0:
                first["norm"] = norm
            if self.interrupts.interrupted():
                snes.setConvergedReason(PETSc.SNES.ConvergedReason.DIVERGED_FUNCTION_DOMAIN)
            elif stall and it >= STALL_ITERATIONS and norm > STALL_FRACTION * first["norm"]:
                snes.setConvergedReason(PETSc.SNES.ConvergedReason.DIVERGED_DTOL)

        problem.solver.setMonitor(monitor)
        return problem

    def fields(self):
        """The solution's fields (:class:`Fields`)."""
        self.phase = "measurements"
        return Fields(self)

    def stokes(self) -> Stage:
        """The first guess: a Stokes solve at a large constant viscosity (no-slip walls
        for Coulomb ones), any further sub-field (a fabric, a fluidity) zero."""
        from dolfinx.fem.petsc import LinearProblem

        ufl = self.ufl
        t0 = time.perf_counter()
        trial, test = ufl.TrialFunctions(self.W), ufl.TestFunctions(self.W)
        (uu, pt), (v, q) = trial[:2], test[:2]
        dx = ufl.dx(metadata={"quadrature_degree": QUADRATURE_DEGREE})
        r = self.r
        eta0 = 10.0  # a large viscosity: slow creeping flow, the shape of the first guess
        a = (
            2 * eta0 * ufl.inner(self.D(uu), self.D(v))
            - pt * self.div(v)
            - q * self.div(uu)
            + sum(ufl.inner(trial[i], test[i]) for i in range(2, len(trial)))
        ) * r * dx  # fmt: skip
        L = ufl.inner(ufl.as_vector([0.0, -1.0]), v) * r * dx + self.top_load(v)
        bcs = self.bcs
        if self.p.wall == "coulomb":  # the first guess with no-slip walls
            fem = self.dolfinx.fem
            tdim = self.mesh.topology.dim
            dofs = fem.locate_dofs_topological(
                (self.W.sub(0), self.V), tdim - 1, self.facets.find(WALL)
            )
            bcs = [*bcs, fem.dirichletbc(fem.Function(self.V), dofs, self.W.sub(0))]
        self.interrupts.check()
        lp = LinearProblem(
            a,
            L,
            bcs=bcs,
            petsc_options_prefix="hopperflow_stokes_",
            petsc_options={
                "ksp_type": "preonly",
                "pc_type": "lu",
                "pc_factor_mat_solver_type": "mumps",
            },
        )
        sol = lp.solve()
        self.w.x.array[:] = sol.x.array
        self.w.x.scatter_forward()
        Q = self.rates()["out"]
        W, C = self.W_C(Q)
        return Stage("stokes", None, None, True, 1, W, C, time.perf_counter() - t0)

    def _picard(self):
        """Newton's iteration with the Picard Jacobian (the viscosity frozen at each
        iterate): linear convergence, but robust where the full Jacobian is singular."""
        from dolfinx.fem.petsc import NonlinearProblem

        if getattr(self, "_picard_problem", None) is None:
            opts = {
                "snes_type": "newtonls",
                "snes_linesearch_type": "bt",
                "snes_rtol": 1e-9,
                "snes_atol": 1e-10,
                "snes_stol": 1e-11,
                "snes_max_it": PICARD_ITERATIONS,
                "ksp_type": "preonly",
                "pc_type": "lu",
                "pc_factor_mat_solver_type": "mumps",
            }
            prob = NonlinearProblem(
                self.F, self.w, bcs=self.bcs, J=self.J_picard,
                petsc_options_prefix="hopperflow_picard_", petsc_options=opts,
            )  # fmt: skip
            frozen = self.w_frozen

            def sync(snes, it):  # freeze the viscosity at the current iterate
                x = snes.getSolution()
                n = frozen.x.index_map.size_local * frozen.x.block_size
                frozen.x.array[:n] = x.array_r[:n]
                frozen.x.scatter_forward()

            prob.solver.setUpdate(sync)
            self._picard_problem = self.watch(prob, stall=False)
        return self._picard_problem

    def _solve_with(self, problem) -> tuple[bool, int]:
        try:
            problem.solve()
            reason = problem.solver.getConvergedReason()
            its = problem.solver.getIterationNumber()
            small_step = self.PETSc.SNES.ConvergedReason.CONVERGED_SNORM_RELATIVE
            if reason == small_step and not (
                problem.solver.getFunctionNorm() <= SMALL_STEP_RESIDUAL
            ):
                reason = -1  # stopped on a small step away from a solution: not converged
        except Exception:  # PETSc errors (a failed factorisation): a failed attempt
            reason, its = -1, problem.solver.getIterationNumber()
        self.interrupts.check()  # a signal stopped it (or came in a callback): raise it now
        if reason <= 0:  # a failed factorisation must not poison the next attempt
            problem.solver.getKSP().reset()
        ok = reason > 0 and bool(np.all(np.isfinite(self.w.x.array)))
        return bool(self.comm.allreduce(ok, op=self.MPI.LAND)), int(its)

    def _set(self, array) -> None:
        self.w.x.array[:] = array
        self.w.x.scatter_forward()

    def _back_to(self, array, eps: float, eta_min: float) -> None:
        """The iterate ``array`` and the regularisations it was solved at."""
        self._set(array)
        self.eta_min.value = eta_min
        self._regularise(eps)

    def _step(
        self, problem, kind: str, eps: float, eta_min: float, last_resort: bool = True
    ) -> Stage:
        """One stage at ``(eps, eta_min)``: Newton from the secant prediction (after two
        stages of the same parameter), then :meth:`_attempts` from the last solution (with
        ``last_resort`` their slow fallbacks too), then (with ``last_resort``)
        pseudo-transient continuation (:mod:`.robust`); the last solution kept if all
        fail."""
        from .robust import pseudo_transient

        t0 = time.perf_counter()
        self.phase = f"{kind} stage (eps = {eps:g}, eta_min = {eta_min:g})"
        self.eta_min.value = eta_min
        self._regularise(eps)
        start = self.w.x.array.copy()
        value = eps if kind == "eps" else eta_min
        its, how = 0, ""
        guess = self.path.predict(kind, value) if self.predictor else None
        if guess is not None:
            self._set(guess)
            ok, its = self._solve_with(self._first_attempt(problem))
            how = "predictor" if ok else ""
            if not ok:
                self._set(start)
        if not how:
            how, more = self._attempts(problem, start, last_resort)
            its += more
        if not how and self.ptc and last_resort:
            self._set(start)
            ok, more = pseudo_transient(self, problem)
            its += more
            how = "ptc" if ok else ""
        if not how:
            self._set(start)
            return Stage(kind, eps, eta_min, False, its, None, None, time.perf_counter() - t0)
        self.path.record(kind, value, self.w.x.array)
        W, C = self.W_C(self.rates()["out"])
        return Stage(kind, eps, eta_min, True, its, W, C, time.perf_counter() - t0, how)

    def _first_attempt(self, problem):
        """The Newton problem tried first from the prediction: the stage's own."""
        return problem

    def _attempts(self, problem, start, last_resort: bool = True) -> tuple[str, int]:
        """Newton from ``start`` (the iterate), then (with ``last_resort``) Picard rounds
        each followed by Newton; returns what converged ("" for nothing, the iterate back
        at ``start``) and the iterations."""
        ok, its = self._solve_with(problem)
        if ok:
            return "newton", its
        self._set(start)
        if not last_resort:
            return "", its
        for _ in range(PICARD_ROUNDS):
            ok, more = self._solve_with(self._picard())
            its += more
            if not np.all(np.isfinite(self.w.x.array)):
                break
            ok, more = self._solve_with(problem)
            its += more
            if ok:
                return "picard", its
        self._set(start)
        return "", its

    def _continue(self, problem, kind, start, target, eps_of, eta_of, stages, confirm=False):
        """Step the parameter from ``start`` to ``target`` (one stage of the schedule); when
        Newton fails, go back and take the step in 2, 4, 8 geometric pieces, the last with
        the slow fallbacks (Picard, pseudo-transient continuation) as the final resort (a
        smaller step is cheaper for Newton than they are for the whole). With ``confirm``
        (a stage that can only confirm a settled W, :meth:`_eps_schedule`) the step is
        tried whole and in :data:`CONFIRMING_CUTS` cuts, without the slow fallbacks. The
        stage returned counts the pieces and the whole time; a stage that fails leaves the
        state where it started (the last converged stage's), not at a piece."""
        t0, begin = time.perf_counter(), self.w.x.array.copy()
        # Psi-tc's budget is the stage's, from its first Psi-tc on (robust.PTC_SECONDS)
        self.ptc_stage, self.ptc_deadline = True, None
        try:
            return self._pieces(
                problem, kind, (start, target), eps_of, eta_of, stages, (t0, begin), confirm
            )
        finally:
            self.ptc_stage, self.ptc_deadline = False, None

    def _pieces(self, problem, kind, span, eps_of, eta_of, stages, since, confirm):
        """:meth:`_continue`'s loop over the step (``span``: from, to) and its pieces
        (``since``: the stage's start time and state)."""
        (start, target), (t0, begin) = span, since
        value, left, cuts, pieces = start, 1, 0, 0
        limit = CONFIRMING_CUTS if confirm else STEP_CUTS
        while True:
            t = target if left == 1 else value * (target / value) ** (1 / left)
            slow = cuts >= limit and not confirm
            st = self._step(problem, kind, eps_of(t), eta_of(t), last_resort=slow)
            if st.converged:
                value, left, pieces = t, left - 1, pieces + 1
                if left == 0:
                    st.pieces, st.seconds = pieces, time.perf_counter() - t0
                    stages.append(st)
                    self._report(st)
                    return st
                continue
            cuts += 1
            if cuts > limit:
                st.seconds = time.perf_counter() - t0
                stages.append(st)
                self._report(st)
                why = self._diagnosis(stages)
                self._back_to(begin, eps_of(start), eta_of(start))
                tried = (
                    "tried the step whole and in two pieces, Newton and the trust region only"
                    if confirm
                    else f"tried the step whole and cut in 2, 4 and 8, {self.TRIED}; Picard "
                    "and pseudo-transient continuation on the eighths only"
                )
                raise NotConverged(
                    f"Newton did not converge at the {kind} stage {target:g} (reached "
                    f"{value:g}; {tried}){why}",
                    stages,
                )
            left *= 2

    def _diagnosis(self, stages) -> str:
        """Where Newton stalled (the momentum residual's largest entry at the last
        converged state under the failed stage's parameters) and how much W still moved
        between the last two converged eps stages."""
        from .robust import residual_vector

        b = residual_vector(self)
        V, dofs = self.W.sub(0).collapse()
        dofs = np.asarray(dofs).ravel()
        n = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        local = dofs[dofs < n]
        vals = np.abs(b.array[local]) if len(local) else np.zeros(1)
        i = int(np.argmax(vals)) if len(local) else 0
        X = V.tabulate_dof_coordinates()
        bs = V.dofmap.index_map_bs
        pos = X[np.flatnonzero(dofs < n)[i] // bs][:2] if len(local) else np.zeros(2)
        best = self.comm.allreduce((float(vals[i]), tuple(pos)), op=self.MPI.MAXLOC)[1]
        b.destroy()
        x_mm, z_mm = (1e3 * self.p.half * c for c in best)
        a = self.p.alpha  # the distance from the wall x = R + z tan(alpha)
        wall_mm = abs((x_mm - 1e3 * self.p.half) * math.cos(a) - z_mm * math.sin(a))
        # a node on the wall is there to round-off (1e-15 mm): said so, not as a distance
        where = (
            "on the wall"
            if wall_mm < 1e-6 * 1e3 * self.p.half
            else f"{wall_mm:.2g} mm from the wall"
        )
        out = (
            f"; the residual is largest at x = {x_mm:.3g} mm, z = {z_mm:.3g} mm above the "
            f"outlet, {where}"
        )
        eps = [st for st in stages if st.kind == "eps" and st.converged]
        if len(eps) >= 2 and eps[-2].W:
            change = abs(eps[-1].W / eps[-2].W - 1)
            out += (
                f"; W changed by {100 * change:.2g} % from eps = {eps[-2].eps:g} to "
                f"{eps[-1].eps:g} (rtol {100 * self.p.rtol:g} %)"
            )
        return out

    #: the Coulomb wall law's regularisation is held here once it has had to stop (0: it
    #: follows eps)
    wall_eps_floor = 0.0

    def _regularise(self, eps: float) -> None:
        """eps at ``eps``, and the regularisations that follow it unless held (the
        Coulomb wall law's)."""
        self.eps.value = eps
        self.eps_wall.value = max(eps, self.wall_eps_floor)

    def _eps_stage(self, problem, e_prev: float, e: float, eta_min: float, sol,
                   confirm: bool = False) -> Stage:  # fmt: skip
        """The eps stage from ``e_prev`` to ``e`` at ``eta_min`` (``confirm``: see
        :meth:`_continue`); where it fails with Coulomb walls, again with the wall law's
        regularisation held (:meth:`_hold_wall_eps`)."""

        def stage():
            return self._continue(
                problem, "eps", e_prev, e, lambda t: t, lambda t: eta_min, sol.stages, confirm
            )

        try:
            return stage()
        except NotConverged:
            if not self._hold_wall_eps(e_prev, sol):
                raise
            return stage()

    def _eps_schedule(self, problem, first: Stage, sol) -> tuple:
        """The eps stages after the first (``first``, at ``eps[0]``) at eta_min's start,
        until W settles (:func:`eps_settled`: under ``rtol`` over two stages). A stage
        after one W settled over can only confirm it: it is tried whole and in two
        pieces, Newton and the trust region only (:data:`CONFIRMING_CUTS`), and where
        that fails the continuation stops at the settled stage instead of failing
        (``sol.eps_stopped``; the eps error is still W's largest change over the last two
        stages). Measured on the tall slot (H = 5 B; NSD, mu = 0.3, no-slip walls): W
        moved 1.25 % from eps = 0.1 to 0.03 and 0.15 % to 0.01, and no step towards
        0.005 converges, with every fallback either. Returns the last eps and the stage
        before it (its eps and solution: :meth:`_eta_min_from`'s way back)."""
        P = self.p
        Ws, e_prev, back = [first.W], P.eps[0], None
        for e in P.eps[1:]:
            kept = (e_prev, self.w.x.array.copy())
            held = self.wall_eps_floor
            confirm = eps_settled(Ws, P.rtol, stages=1)
            try:
                st = self._eps_stage(problem, e_prev, e, P.eta_min_start, sol, confirm)
            except NotConverged as exc:
                if not confirm:
                    raise
                self.wall_eps_floor, sol.wall_eps_held = held, held or None
                self._regularise(e_prev)
                sol.eps_converged = e_prev
                change = 100 * abs(Ws[-1] / Ws[-2] - 1)
                sol.eps_stopped = (
                    f"eps stopped at {e_prev:g} (W changed by {change:.2g} % over the stage "
                    f"before it, under rtol = {100 * P.rtol:g} %; the stage after it, tried "
                    "whole and in two pieces without the slow fallbacks, did not converge): "
                    + str(exc).split(" (reached")[0]
                )
                break
            Ws, e_prev, back = [*Ws, st.W], e, kept
            if eps_settled(Ws, P.rtol):
                sol.eps_converged = e
                break
        return e_prev, back

    def _hold_wall_eps(self, eps: float, sol) -> bool:
        """After an eps stage failed with Coulomb walls: hold the wall law's
        regularisation at ``eps`` (the last converged stage's) and let the bulk's go on.
        Measured on the tall cone at mu_w = 0.3: below eps ~ 0.004 the regularised
        friction ``u_t / sqrt(|u_t|^2 + eps^2)`` switches from stick to slip within a
        few cells of the wall and Newton, Picard and Psi-tc all fail there, while the
        stages above it moved W by less than 0.02 %. False where there is nothing to
        hold (no-slip walls, or held already)."""
        if self.p.wall != "coulomb" or self.wall_eps_floor:
            return False
        self.wall_eps_floor = sol.wall_eps_held = eps
        return True

    def _eta_min_stages(self, problem, eps: float, sol) -> None:
        """Halve eta_min from its start to its target at ``eps``. Where a floor does not
        converge (every fallback and cut tried) after at least :data:`MIN_ETA_MIN_STAGES`
        halvings, the solve stops at the last floor reached and says so
        (``sol.eta_min_stopped``): W's extrapolation to eta_min = 0 is from the floors
        reached, and its change is the measured eta_min error."""
        P = self.p
        em = P.eta_min_start
        while em > P.eta_min * (1 + 1e-12):
            nxt = max(em / 2, P.eta_min)
            try:
                self._continue(problem, "eta_min", em, nxt, lambda t: eps, lambda t: t, sol.stages)
            except NotConverged as exc:
                done = [s for s in sol.stages
                        if s.kind == "eta_min" and s.converged and s.eps == eps]  # fmt: skip
                if not done and MIN_ETA_MIN_STAGES and self._eta_min_up(problem, eps, sol, exc):
                    return
                if len(done) < MIN_ETA_MIN_STAGES:
                    raise
                reached = done[-1].eta_min  # _continue left the state there
                sol.eta_min_stopped = (
                    f"eta_min stopped at {reached:g} (target {P.eta_min:g}): "
                    + str(exc).split(" (reached")[0]
                )
                return
            em = nxt

    def _eta_min_from(self, problem, eps: float, back, sol) -> float:
        """eta_min's stages (:meth:`_eta_min_stages`) at the last eps, ``eps``; where they
        fail there (not even the floors above the start converge), at the eps stage
        before it instead: ``back`` is its eps and solution, solved again there (an eps
        stage after the last, so that W's eps error is its change between the two) and
        said in ``sol.eps_back``. Measured on the tall smooth-walled slot with the
        microstructural model: at the last eps (0.005, reached only by the trust region)
        no step in eta_min converges, either way, while the stage before it (0.01) had
        converged from the secant prediction. Returns the eps they ran at."""
        try:
            self._eta_min_stages(problem, eps, sol)
            return eps
        except NotConverged as exc:
            if back is None:
                raise
            e_back, state = back
            self._set(state)
            st = self._step(problem, "eps", e_back, self.p.eta_min_start)
            if not st.converged:  # its own solution: cannot happen, kept honest
                raise exc from None
            sol.stages.append(st)
            self._report(st)
            sol.eps_back = (eps, e_back, str(exc).split(" (reached")[0])
            if sol.eps_converged is not None:
                sol.eps_converged = e_back
            self._eta_min_stages(problem, e_back, sol)
            return e_back

    def _eta_min_up(self, problem, eps: float, sol, exc) -> bool:
        """Where the first eta_min halving failed (``exc``): the floors of
        :data:`ETA_MIN_UP` above the start, then the start again (its own solution, kept),
        so that W is extrapolated to eta_min = 0 from three floors at and above the start
        and reported at the start (``sol.eta_min_stopped`` says so). False (the state
        back at the start) where a floor above it fails too."""
        P = self.p
        em0 = P.eta_min_start
        kept = self.w.x.array.copy()
        floors, below = [em0 * f for f in ETA_MIN_UP], em0
        try:
            for em in floors:
                self._continue(problem, "eta_min", below, em, lambda t: eps, lambda t: t,
                               sol.stages)  # fmt: skip
                below = em
        except NotConverged:
            self._back_to(kept, eps, em0)
            return False
        self._set(kept)
        st = self._step(problem, "eta_min", eps, em0)
        if not st.converged:  # cannot happen from its own solution; kept honest
            self._set(kept)
            return False
        sol.stages.append(st)
        self._report(st)
        sol.eta_min_stopped = (
            f"eta_min stopped at {em0:g} (target {P.eta_min:g}): "
            + str(exc).split(" (reached")[0]
            + f"; {em0:g} is its start, and the floors "
            + " and ".join(f"{f:g}" for f in floors)
            + " above it were solved for the extrapolation"
        )
        return True

    def _report(self, st: Stage) -> None:
        if self.progress is not None and self.comm.rank == 0:
            self.progress(st)

    def transfer(self, other) -> None:
        """Take ``other``'s solution (a solver of the same model on another mesh, in the
        same units: the previous fill of a quasi-steady sequence) as this one's iterate,
        each sub-field interpolated at this mesh's nodes (DOLFINx's non-matching
        interpolation), the nodes first moved into ``other``'s domain by a stretch in
        height that keeps the outlet's neighbourhood and takes the top to the top
        (:func:`_stretch_to`): the free surface's stress-free state where it belongs
        (a cut of the taller solve puts its overburden on the new top, which Newton at the
        final eta_min does not recover from)."""
        fem = self.dolfinx.fem
        cells = np.arange(self.mesh.topology.index_map(2).size_local, dtype=np.int32)
        x = self.mesh.geometry.x
        kept = x.copy()
        try:
            _stretch_to(x, self.H, other.H, math.tan(self.p.alpha))
            for i in range(self.W.num_sub_spaces):
                V_to, to_w = self.W.sub(i).collapse()
                V_from, from_w = other.W.sub(i).collapse()
                src, dst = fem.Function(V_from), fem.Function(V_to)
                src.x.array[:] = other.w.x.array[from_w]
                data = fem.create_interpolation_data(V_to, V_from, cells, padding=1e-8)
                dst.interpolate_nonmatching(src, cells, data)
                self.w.x.array[to_w] = dst.x.array
        finally:
            x[:] = kept
        self.w.x.scatter_forward()

    def warm_constants(self) -> None:
        """The continuation's parameters at their final values, other than eps and
        eta_min (none for mu(I); the fabric's coupling on for the microstructural model)."""

    def solve_from(self, previous, eps: float) -> Solution:
        """The steady solve started from ``previous`` (a converged solver of the same model,
        the previous fill of a quasi-steady sequence) instead of the Stokes guess: at the
        final ``eta_min``, one stage at the eps stage before ``eps`` (where ``previous``
        stopped), then the eps stages down until W changes by less than ``rtol`` over one
        stage (the cold solve's test over two has shown where W settles; here at the
        final eta_min). No Stokes guess, no coupling stages, no
        eta_min halvings (so no extrapolation to eta_min = 0)."""
        return _warm_start(self, previous, eps)

    def solve_at(self, other) -> Solution:
        """The solve at ``other``'s last converged regularisation (its eps and eta_min, and
        the Coulomb wall law's eps where ``other`` held it), started from ``other``'s
        field interpolated onto this mesh (:meth:`transfer`): ``other`` is a converged
        solver of the same inputs on another mesh, as in the mesh study. First Newton at
        that regularisation directly (without the slow fallbacks); where it fails, at the
        same eps from the start of eta_min's halvings down to ``other``'s floor
        (:meth:`_eta_min_stages`, every fallback; where they stop short, W's
        extrapolation to eta_min = 0 is this mesh's own). No eps continuation, so every
        mesh is solved at the same eps (a cold solve's own schedule can settle at another
        eps on another mesh). Raises :class:`NotConverged` where that fails too."""
        done = [s for s in other.solution.stages if s.converged and s.kind != "stokes"]
        if not done:
            raise NotConverged("the solve to start from has no converged stage", [])
        last, sol, P = done[-1], self.solution, self.p
        t0 = time.perf_counter()
        self.phase = "finer mesh's field, interpolated"
        self.transfer(other)
        self.warm_constants()
        self.wall_eps_floor = other.wall_eps_floor
        problem = self._newton("hopperflow_at_")
        start = self.w.x.array.copy()
        at_start = last.eta_min >= P.eta_min_start * (1 - 1e-12)
        try:
            st = self._step(problem, "eps", last.eps, last.eta_min, last_resort=at_start)
            sol.stages.append(st)
            self._report(st)
            if not st.converged and at_start:
                raise NotConverged(
                    f"Newton did not converge at eps = {last.eps:g}, eta_min = "
                    f"{last.eta_min:g} from the finer mesh's field",
                    sol.stages,
                )
            if not st.converged:
                self._set(start)
                st = self._step(problem, "eps", last.eps, P.eta_min_start)
                sol.stages.append(st)
                self._report(st)
                if not st.converged:
                    raise NotConverged(
                        f"Newton did not converge at eps = {last.eps:g} from the finer "
                        "mesh's field",
                        sol.stages,
                    )
                self.ptc = False  # a coarser mesh's floor is its own, not worth Psi-tc's time
                self._eta_min_stages(problem, last.eps, sol)
            sol.eps_converged = other.solution.eps_converged
            sol.wall_eps_held = other.solution.wall_eps_held
            self.eps_final = last.eps
        finally:
            sol.timings = {"mesh_s": self.t_mesh, "solve_s": time.perf_counter() - t0}
        return sol

    def first_guess_detail(self) -> str:
        """What the first-stage failure adds about the first guess (nothing here)."""
        return ""

    def solve(self) -> Solution:
        P = self.p
        sol = self.solution
        t0 = time.perf_counter()
        self.phase = "Stokes guess"
        st = self.stokes()
        sol.stages.append(st)
        self._report(st)
        self.phase = "Newton's set-up (its forms and matrix pattern)"
        problem = self._newton("hopperflow_")
        em0 = P.eta_min_start
        try:
            first = self._step(problem, "eps", P.eps[0], em0)
            if not first.converged:
                sol.stages.append(first)
                raise NotConverged(
                    f"Newton did not converge at the first eps stage ({P.eps[0]:g}) from "
                    f"{self.FIRST_GUESS}{self.first_guess_detail()}",
                    sol.stages,
                )
            sol.stages.append(first)
            self._report(first)
            e_prev, back = self._eps_schedule(problem, first, sol)
            self._eta_min_from(problem, e_prev, back, sol)
        finally:
            sol.timings = {"mesh_s": self.t_mesh, "solve_s": time.perf_counter() - t0}
        return sol


def eps_settled(Ws, rtol: float, stages: int = 2) -> bool:
    """The eps continuation's test: W (at the converged eps stages, in order) changed by
    less than ``rtol`` over each of the last ``stages`` stages (two from a cold start: one
    small change can be W passing through a value on its way elsewhere; one for a warm
    start, whose neighbour's cold solve has shown where W settles)."""
    if len(Ws) < stages + 1:
        return False
    return all(abs(b / a - 1) < rtol for a, b in itertools.pairwise(Ws[-stages - 1 :]))


def _stretch_to(x, H: float, H_from: float, tan_alpha: float) -> None:
    """Move the points ``x`` (N, 3) of a hopper of height ``H`` into one of height
    ``H_from`` (the same walls), in place: ``z' = z + (H_from - H)(z/H)^2`` (the outlet's
    neighbourhood kept, the top taken to the top) and ``x`` scaled with the width."""
    if abs(H_from - H) <= 1e-12 * H:
        return
    z = x[:, 1].copy()
    zp = z + (H_from - H) * (z / H) ** 2
    x[:, 0] *= (1 + zp * tan_alpha) / (1 + z * tan_alpha)
    x[:, 1] = zp


def _warm_start(solver, previous, eps: float) -> Solution:
    """:meth:`HopperSolver.solve_from`, the schedule (a function: the solvers share it)."""
    P, sol = solver.p, solver.solution
    t0 = time.perf_counter()
    solver.phase = "previous solve's field, interpolated"
    solver.transfer(previous)
    solver.warm_constants()
    problem = solver._newton("hopperflow_warm_")
    try:
        above = [e for e in P.eps if e > eps * (1 + 1e-12)]
        e_prev = above[-1] if above else eps
        prev = solver._step(problem, "eps", e_prev, P.eta_min)
        sol.stages.append(prev)
        solver._report(prev)
        if not prev.converged:
            raise NotConverged(
                f"Newton did not converge at eps = {e_prev:g} from the previous solve's field",
                sol.stages,
            )
        Ws = [prev.W]
        for e in (e for e in P.eps if e < e_prev * (1 - 1e-12)):
            st = solver._continue(problem, "eps", e_prev, e, lambda t: t, lambda t: P.eta_min,
                                  sol.stages)  # fmt: skip
            Ws, e_prev = [*Ws, st.W], e
            if eps_settled(Ws, P.rtol, stages=1):
                sol.eps_converged = e
                break
        solver.eps_final = e_prev
    finally:
        sol.timings = {"mesh_s": solver.t_mesh, "solve_s": time.perf_counter() - t0}
    return sol


def extrapolate_eta_min(stages) -> dict:
    """W and C at ``eta_min -> 0`` from the halving stages: Aitken's delta-squared on the
    last three (the differences contract geometrically), else linear in the last two."""
    start = [s for s in stages if s.kind == "eps" and s.converged]
    # the floors at the last converged eps (HopperSolver._eta_min_from may have gone back
    # to the one before), in falling order: the halvings' own, or the floors above the
    # start and the start solved again after them (HopperSolver._eta_min_up)
    eps = start[-1].eps if start else None
    pts = [(s.eta_min, s.W, s.C) for s in stages
           if s.kind == "eta_min" and s.converged and (eps is None or s.eps == eps)]  # fmt: skip
    pts = sorted({e: (e, W, C) for e, W, C in pts}.values(), key=lambda t: -t[0])
    if len(pts) < 3 and start and (not pts or start[-1].eta_min > pts[0][0]):
        # the last eps stage is the first floor (eta_min_start): a third point where the
        # halvings stopped short
        pts = [(start[-1].eta_min, start[-1].W, start[-1].C), *pts]
    if len(pts) < 2:
        return {"W": None, "C": None, "method": "too few eta_min stages"}
    if len(pts) >= 3:
        (_, W1, _), (_, W2, C2), (_, W3, C3) = pts[-3:]
        d1, d2 = W2 - W1, W3 - W2
        ratio = d2 / d1 if d1 else 0.0
        if 0 < ratio < 0.9:
            k = ratio / (1 - ratio)
            return {
                "W": W3 + d2 * k,
                "C": C3 + (C3 - C2) * k,
                "method": "Aitken on the last three halvings "
                f"(differences contract by {ratio:.3f})",
                "contraction": ratio,
            }
    (e2, W2, C2), (e3, W3, C3) = pts[-2:]
    s = e3 / (e2 - e3)
    return {
        "W": W3 - (W2 - W3) * s,
        "C": C3 - (C2 - C3) * s,
        "method": "linear in eta_min through the last two",
    }


class Fields:
    """The solution's fields as P1 functions (SI units), and sampling at points on any rank.

    ``speed`` [m/s], ``p`` [Pa], ``eta`` [Pa s], ``gamma`` [1/s], ``I`` [-], and the
    compressive-positive stresses ``sxx, szz, sxz`` [Pa] (Cartesian, x across, z up).
    """

    NAMES = ("speed", "p", "eta", "gamma", "I", "sxx", "szz", "sxz", "ux", "uz")
    #: What the figures draw over the hopper.
    GRID_NAMES = ("speed", "p", "I")

    def __init__(self, solver: HopperSolver):
        fem = solver.dolfinx.fem
        self.solver = solver
        X = solver.Q.element.interpolation_points
        self.functions = {}
        for name, ex in self.expressions(solver).items():
            f = fem.Function(solver.Q, name=name)
            f.interpolate(fem.Expression(ex, X))
            self.functions[name] = f

    @staticmethod
    def scales(P) -> tuple[float, float, float]:
        """The velocity, stress and time scales of the solver's units."""
        return math.sqrt(P.g * P.half), P.rho_b * P.g * P.half, math.sqrt(P.half / P.g)

    def expressions(self, solver) -> dict:
        """The UFL expressions of the fields, by name (SI units)."""
        u, p = solver.w.split()
        return self.flow_expressions(solver, u, p, *solver.viscosity(u, p, on_axis=True))

    def flow_expressions(self, solver, u, p, eta, pp, gam) -> dict:
        """:meth:`expressions` from the velocity ``u``, the pressure ``p`` and the
        viscosity's ``(eta, p_+, |gamma|)``."""
        ufl, P = solver.ufl, solver.p
        U, S, T = self.scales(P)
        e = ufl.sym(ufl.grad(u))
        return {
            "speed": U * ufl.sqrt(ufl.dot(u, u)),
            "p": S * p,
            "eta": S * T * eta,
            "gamma": gam / T,
            "I": gam * (P.particle_diameter / P.half) / ufl.sqrt(P.phi * pp),
            "sxx": S * (p - 2 * eta * e[0, 0]),
            "szz": S * (p - 2 * eta * e[1, 1]),
            "sxz": S * (-2 * eta * e[0, 1]),
            "ux": U * u[0],
            "uz": U * u[1],
        }

    def sample(self, points, names=None) -> dict:
        """Values at ``points`` (N, 2) in metres, NaN outside the domain; every rank gets
        all of them."""
        names = self.NAMES if names is None else names
        geom = self.solver.dolfinx.geometry
        comm = self.solver.comm
        R = self.solver.p.half
        pts = np.zeros((len(points), 3))
        pts[:, :2] = np.asarray(points, dtype=float) / R
        msh = self.solver.mesh
        tree = geom.bb_tree(msh, msh.topology.dim)
        cand = geom.compute_collisions_points(tree, pts)
        hit = geom.compute_colliding_cells(msh, cand, pts)
        idx, cells = [], []
        for i in range(len(pts)):
            c = hit.links(i)
            if len(c):
                idx.append(i)
                cells.append(c[0])
        out = {}
        for name in names:
            local = np.full(len(pts), np.nan)
            if idx:
                vals = self.functions[name].eval(pts[idx], np.asarray(cells, dtype=np.int32))
                local[idx] = vals[:, 0]
            gathered = comm.allgather(local)
            merged = np.full(len(pts), np.nan)
            for g in gathered:  # the first rank that holds a point gives its value
                take = np.isnan(merged) & ~np.isnan(g)
                merged[take] = g[take]
            out[name] = merged
        return out

    def write_vtx(self, directory) -> list:
        """The fields for ParaView: ``fields.bp`` (ADIOS2/VTX) on the mesh in metres."""
        from pathlib import Path

        io = self.solver.dolfinx.io
        msh = self.solver.mesh
        R = self.solver.p.half
        x = msh.geometry.x
        x *= R  # the mesh in metres while writing
        try:
            path = Path(directory) / "fields.bp"
            with io.VTXWriter(
                self.solver.comm, path, list(self.functions.values()), engine="BP4"
            ) as vtx:
                vtx.write(0.0)
        finally:
            x /= R
        return [path]
