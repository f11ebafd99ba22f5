"""A thin owner of one PETSc SNES, wired to dolfinx assembly.

Each instance has its own options prefix; its options are put in PETSc's database only for ``setFromOptions`` and
then removed. A residual that is not finite (det F <= 0 gives NaN in the energy) is reported to SNES as a domain
error, so that the backtracking line search shortens the step. Divergence raises :class:`SolverError` naming PETSc's
reason and the node where the residual of the last iterate is largest (where the trouble is).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from petsc4py import PETSc

from .assembly import assemble_matrix, assemble_vector, compile_form, insert_structure
from .compat import petsc_option_used, snes_set_function_domain_error, snes_set_lag_preconditioner
from .line_search import FullOrSecant

_REASONS = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}
_KSP_REASONS = {v: k for k, v in vars(PETSc.KSP.ConvergedReason).items() if isinstance(v, int)}
#: MUMPS' error codes (INFOG(1) < 0) a scene's options or its size can cause, in words (MUMPS user guide, sec. 8)
_MUMPS_ERRORS = {
    -8: "its integer workspace was too small: raise solver.petsc_options mat_mumps_icntl_14 (extra workspace, %)",
    -9: "its workspace was too small: raise solver.petsc_options mat_mumps_icntl_14 (extra workspace, %)",
    -10: "the matrix is numerically singular",
    -13: "a memory allocation failed: the machine ran out of memory",
    -19: "the memory it may use (mat_mumps_icntl_23) is too small",
    -40: "the matrix is not positive definite",
}
#: MUMPS errors of a resource (memory, workspace) that the matrix's size sets, not its values: a shorter step
#: meets them again, so the stepper stops at once instead of cutting back.
RESOURCE_ERRORS = frozenset((-8, -9, -13, -19))
_counter = itertools.count()

#: Defaults: Newton with backtracking line search and a direct solve (MUMPS). Scene options override them.
DEFAULT_OPTIONS = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "bt",
    "ksp_type": "preonly",
    "pc_type": "cholesky",  # the Jacobian is the Hessian of an energy: symmetric
    "pc_factor_mat_solver_type": "mumps",
}
#: The scene's line searches (solver.line_search) -> PETSc's line search type; "full-or-secant" is PETSc's basic
#: search run after :class:`skinfem.line_search.FullOrSecant` has chosen the step.
LINE_SEARCHES = {"backtracking": "bt", "secant": "l2", "full-or-secant": "basic"}
#: With a reused factorisation: GMRES preconditioned (on the right, so that its tolerance is on the true residual)
#: by the last factorisation; an unconverged linear solve does not end the Newton solve, it forces a new one.
REUSE_OPTIONS = {
    "ksp_type": "gmres",
    "ksp_pc_side": "right",
    "ksp_rtol": 1e-8,
    "ksp_atol": 1e-14,
    "ksp_max_it": 60,
    "ksp_gmres_restart": 60,
    "snes_max_linear_solve_fail": 1000,
}


def reuse_options(options: dict) -> dict:
    """:data:`REUSE_OPTIONS` under a scene's PETSc ``options``: a scene that names its own Krylov method keeps all of
    its Krylov settings (CG, for one, takes no right preconditioning)."""
    if "ksp_type" in options:
        return {k: v for k, v in REUSE_OPTIONS.items() if not k.startswith("ksp_")}
    return dict(REUSE_OPTIONS)


def rigid_body_modes(V, template: PETSc.Vec) -> PETSc.NullSpace:
    """Orthonormal rigid-body modes of a vector Lagrange space (near-nullspace for algebraic multigrid)."""
    gdim = V.mesh.geometry.dim
    n = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:n, :gdim]
    modes = [template.duplicate() for _ in range(3 if gdim == 2 else 6)]
    for i in range(gdim):
        modes[i].array.reshape(-1, gdim)[:, i] = 1.0
    rotations = [(0, 1)] if gdim == 2 else [(0, 1), (1, 2), (2, 0)]
    for m, (i, j) in zip(modes[gdim:], rotations):
        a = m.array.reshape(-1, gdim)
        a[:, i], a[:, j] = -x[:, j], x[:, i]
    for k, m in enumerate(modes):  # Gram-Schmidt
        for prev in modes[:k]:
            m.axpy(-m.dot(prev), prev)
        m.scale(1.0 / m.norm())
    return PETSc.NullSpace().create(vectors=modes)


@dataclass
class Worst:
    """The node where the residual of a failed solve is largest: its reference and current positions (mm) and the
    norm of its nodal residual (non-finite where an element inverted)."""

    residual: float
    reference: np.ndarray
    current: np.ndarray

    def __str__(self) -> str:
        um = lambda p: "(" + ", ".join(f"{1e3 * c:.1f}" for c in p) + ") um"  # noqa: E731
        return f"largest nodal residual {self.residual:.3e} at {um(self.reference)}, now at {um(self.current)}"


class SolverError(RuntimeError):
    """A nonlinear solve that did not converge; ``reason`` is PETSc's SNESConvergedReason name, ``worst`` (if
    known) the node where the residual of the last iterate is largest."""

    def __init__(self, reason: str, iterations: int, residual: float, worst: Worst | None = None,
                 history: tuple[float, ...] = (), krylov: int = 0):
        where = f"; {worst}" if worst is not None else ""
        super().__init__(f"SNES diverged: {reason} after {iterations} Newton iterations (|F| = {residual:.3e}){where}")
        self.reason, self.iterations, self.residual, self.worst = reason, iterations, residual, worst
        self.history = history  # |F| (N) at the start and after each Newton iteration
        self.krylov = krylov

    def path(self) -> str:
        """How |F| went: its first, smallest and last values."""
        h = self.history
        if len(h) < 2:
            return f"|F| {self.residual:.2e}"
        return f"|F| {h[0]:.2e} -> min {min(h):.2e} -> {h[-1]:.2e}"

    @property
    def at_start(self) -> bool:
        """The initial guess itself was outside the residual's domain (no Newton step was taken)."""
        return self.reason == "DIVERGED_FUNCTION_DOMAIN" and self.iterations == 0

    @staticmethod
    def iterations_of(err: Exception) -> int:
        """The Newton iterations a failed attempt made: a SolverError's count; 0 for an arithmetic fault (a
        FloatingPointError carries none)."""
        return err.iterations if isinstance(err, SolverError) else 0


class LinearSolverResourceError(RuntimeError):
    """The linear solver ran out of memory or workspace (:data:`RESOURCE_ERRORS`): the matrix's size decides that,
    so a shorter step fails alike. Not a :class:`SolverError`: nothing that retries a failed solve (a cut-back, a
    snap's relaxation) catches it; the stepper stops the run with it."""


@dataclass
class SolveStats:
    newton: int
    krylov: int
    residual: float
    reason: str
    settle_newton: int = 0  # of ``newton``, those spent re-balancing at the step's load (erosion): not its hardness


class NonlinearSolver:
    """Solve F(u) = 0 with Jacobian J for the dolfinx Function ``u`` under Dirichlet ``bcs``."""

    def __init__(self, F, J, u: dolfinx.fem.Function, bcs, options: dict | None = None,
                 rtol: float = 1e-9, atol: float = 1e-10, max_it: int = 25, prefix: str | None = None,
                 form_options: dict | None = None, refactor_krylov: int | None = None, matrix_type: str = "aij",
                 factor_type: str = "", stall_iterations: int = 0, line_search: str | None = None):
        """``refactor_krylov``: None factorises every Jacobian (a direct solve); a number keeps the last
        factorisation as GMRES's preconditioner until a linear solve needs more Krylov iterations than that (or
        fails, or a Newton solve fails), and factorises the next Jacobian then. ``matrix_type``: PETSc's storage
        of the Jacobian ('aij' or 'baij'); ``factor_type``: that of a copy of it, ``P``, that the factorisation
        reads ('sbaij': the upper triangle of blocks, or 'aij'; '': none, ``P`` is the Jacobian; :mod:`skinfem.linear`).
        ``stall_iterations``: a solve whose residual norm has not halved over that many iterations is given up as
        failed (0: only the budget ``max_it`` ends one). ``line_search``: a key of :data:`LINE_SEARCHES` (None:
        the options', backtracking by default); PETSc options naming a line search type win."""
        fo = form_options or {}
        self.refactor_krylov = refactor_krylov
        self._refactor = False  # the next Jacobian is factorised
        self._fault: Exception | None = None  # raised inside a callback during the current solve
        self.u, self.bcs = u, list(bcs)
        self.F = compile_form(F, fo.get("jit"))
        self.J = compile_form(J, fo.get("jit"))
        self.b = dolfinx.fem.petsc.create_vector(self.F)
        self.A = dolfinx.fem.petsc.create_matrix(self.J, matrix_type)
        self.P = self.A  # the matrix the preconditioner (the factorisation) is built from
        self.factor_type = factor_type
        if factor_type:
            insert_structure(self.A, self.J, self.bcs)  # for the copy's
            self.P = self.A.convert(factor_type, out=PETSc.Mat())  # a copy (without ``out``: in place)
        self.x = u.x.petsc_vec.copy()
        comm = u.function_space.mesh.comm
        self.snes = PETSc.SNES().create(comm)
        self.prefix = prefix or f"skinfem{next(_counter)}_"
        self.snes.setOptionsPrefix(self.prefix)
        opts = PETSc.Options()
        merged = {**DEFAULT_OPTIONS, **(reuse_options(options or {}) if refactor_krylov is not None else {}),
                  "snes_rtol": rtol, "snes_atol": atol, "snes_stol": 0.0, "snes_max_it": max_it,
                  **({"snes_linesearch_type": LINE_SEARCHES[line_search]} if line_search else {}), **(options or {})}
        for k, v in merged.items():
            opts[self.prefix + k] = v
        if merged.get("pc_type") == "gamg":
            self.A.setNearNullSpace(rigid_body_modes(u.function_space, self.b))
        self.snes.setConvergenceHistory(reset=True)
        self.stall_iterations = stall_iterations
        self._stalled = False
        if stall_iterations:
            self.snes.setConvergenceTest(self._converged)
        self.search: FullOrSecant | None = None
        if line_search == "full-or-secant" and merged["snes_linesearch_type"] == "basic":
            self.search = FullOrSecant(lambda x, b: self.assemble_residual(x, b), self.x, self.b, comm)
            self.snes.setLineSearchPreCheck(self._precheck)
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A, self.P)
        self.snes.setFromOptions()
        self.snes.getKSP().setFromOptions()
        _set_mumps_controls(self.snes.getKSP(), self.A, self.P, merged)
        if refactor_krylov is not None:
            snes_set_lag_preconditioner(self.snes, -2, persists=True)
        for k in merged:
            opts.delValue(self.prefix + k)

    # A Python exception must not cross PETSc's C frames (it would end the solve as "internal error", its cause
    # lost): the callbacks catch it. An arithmetic error (a pointwise law dividing by a crushed cell's stretch) is
    # a state outside the residual's domain, like a NaN: SNES backs off. Any other is a fault; the solve is stopped
    # by a domain error and the exception raised again, unchanged, once SNES has returned.
    def _precheck(self, x, y):
        search = self.search  # set: the pre-check is installed with it
        assert search is not None
        try:
            return search.precheck(x, y, self.snes.getFunction()[0])
        except Exception as err:  # noqa: BLE001  (raised again by _solve; the step is left as it is)
            self._fault = self._fault or err
            search.forget()
            return False

    def _residual(self, snes, x, b):
        if self.search is not None and self.search.kept(x, b):  # the pre-check's accepted full step
            return
        try:
            bad = self.assemble_residual(x, b)
        except ArithmeticError:
            bad = True
        except Exception as err:  # noqa: BLE001  (raised again by _solve)
            self._fault = self._fault or err
            bad = True
        if bad or self._fault is not None:
            snes_set_function_domain_error(snes)

    def _converged(self, snes, it, norms):
        """PETSc's default test (the residual norm below atol, or below rtol times the first; NaN; growth past
        the divergence tolerance), and the stall: |F| above half its value ``stall_iterations`` iterations before."""
        fnorm = norms[2]
        history = snes.getConvergenceHistory()[0]  # |F| of this solve's iterations, this one last
        first = history[0] if it else fnorm
        rtol, atol = snes.getTolerances()[:2]
        reason = PETSc.SNES.ConvergedReason
        if not np.isfinite(fnorm):
            return reason.DIVERGED_FNORM_NAN
        if fnorm < atol:
            return reason.CONVERGED_FNORM_ABS
        if it and fnorm <= rtol * first:
            return reason.CONVERGED_FNORM_RELATIVE
        divtol = snes.getDivergenceTolerance()
        if it and divtol > 0 and fnorm > divtol * first:
            return reason.DIVERGED_DTOL
        k = self.stall_iterations
        if it >= k and fnorm > 0.5 * history[it - k]:
            self._stalled = True
            return reason.DIVERGED_DTOL
        return reason.ITERATING

    def assemble_residual(self, x, b) -> bool:
        """b = F(x) with the Dirichlet rows x - g; True (on every rank) if F is not finite somewhere."""
        x.copy(self.u.x.petsc_vec)
        self.u.x.scatter_forward()
        # No lifting: solve() puts the Dirichlet values into the initial guess and the Newton updates are zero
        # there, so every iterate satisfies them and A (x - g) vanishes on their columns.
        assemble_vector(b, self.F)
        dolfinx.fem.petsc.set_bc(b, self.bcs, x, -1.0)
        bad = not np.all(np.isfinite(b.array_r))
        return bool(self.u.function_space.mesh.comm.allreduce(bad))

    def _jacobian(self, snes, x, A, P):
        try:
            self._assemble_jacobian(snes, A)
        except ArithmeticError as err:  # the next residual, at this state or past it, is outside the domain too
            self._fault = self._fault or FloatingPointError(f"the Jacobian: {err}")
        except Exception as err:  # noqa: BLE001  (raised again by _solve)
            self._fault = self._fault or err

    def _assemble_jacobian(self, snes, A):
        assemble_matrix(A, self.J, self.bcs)
        if self.factor_type:
            A.convert(self.factor_type, out=self.P)
        if self.refactor_krylov is None:
            return
        ksp = snes.getKSP()  # its last solve (the first Jacobian is factorised by the lag -2 set at start)
        if self._refactor or ksp.getConvergedReason() < 0 or ksp.getIterationNumber() > self.refactor_krylov:
            snes_set_lag_preconditioner(snes, -2)  # SNES decides after this callback: factorise this one, then keep
        self._refactor = False

    def assemble_jacobian(self) -> PETSc.Mat:
        """The Jacobian at the current ``u`` (identity rows on the Dirichlet dofs), in the solver's own matrix."""
        self._assemble_jacobian(self.snes, self.A)
        return self.A

    def newton_decrement(self) -> float:
        """Half the Newton decrement at the current ``u``, 1/2 F^T J^-1 F: the energy one Newton step would release
        by the quadratic model of a potential whose gradient is F (mJ for a potential in mJ)."""
        self.u.x.petsc_vec.copy(self.x)
        self.assemble_residual(self.x, self.b)
        self.assemble_jacobian()
        du = self.b.duplicate()
        ksp = self.snes.getKSP()
        ksp.setOperators(self.A, self.P)
        ksp.solve(self.b, du)
        decrement = 0.5 * self.b.dot(du)
        du.destroy()
        return float(decrement)

    @property
    def max_it(self) -> int:
        """The Newton iteration budget of a solve."""
        return self.snes.getTolerances()[3]

    def solve(self, fallback: np.ndarray | None = None, max_it: int | None = None) -> SolveStats:
        """Solve from the current value of ``u`` (the initial guess); ``u`` holds the solution on return, or the
        last iterate on failure. If the guess is outside the residual's domain (det F <= 0 before any Newton step)
        and ``fallback`` (a dof array, e.g. the last converged state) is given, start again from it. ``max_it``:
        this solve's Newton budget instead of the solver's."""
        budget = self.max_it
        if max_it is not None:
            self.snes.setTolerances(max_it=max_it)
        try:
            try:
                return self._solve()
            except SolverError as err:
                self._refactor = True  # the retry (here, or the stepper's cut-back step) starts afresh
                if fallback is None or not err.at_start:
                    raise
                self.u.x.array[:] = fallback
                return self._solve()
        finally:
            self.snes.setTolerances(max_it=budget)

    def _solve(self) -> SolveStats:
        dolfinx.fem.petsc.set_bc(self.u.x.petsc_vec, self.bcs)
        self.u.x.petsc_vec.copy(self.x)
        self._fault = None
        self._stalled = False
        if self.search is not None:
            self.search.forget()
        self.snes.solve(None, self.x)
        fault, self._fault = self._fault, None
        if fault is not None and not isinstance(fault, ArithmeticError):
            raise fault
        reason = self.snes.getConvergedReason()
        its = self.snes.getIterationNumber()
        res = self.snes.getFunctionNorm()
        self.x.copy(self.u.x.petsc_vec)
        self.u.x.scatter_forward()
        name = "DIVERGED_STALL" if self._stalled else _REASONS.get(reason, str(reason))
        mumps = 0
        if name == "DIVERGED_LINEAR_SOLVE":
            text, mumps = self._linear_failure()
            name += text
        if reason <= 0 or not np.isfinite(res):
            history = tuple(float(r) for r in self.snes.getConvergenceHistory()[0])
            err = SolverError(name, its, res, self._worst(), history, self.snes.getLinearSolveIterations())
            if mumps in RESOURCE_ERRORS:
                raise LinearSolverResourceError(str(err))
            raise err
        return SolveStats(its, self.snes.getLinearSolveIterations(), res, name)

    def _linear_failure(self) -> tuple[str, int]:
        """Why the last linear solve failed: the Krylov method's reason and, from MUMPS, its error code (the text,
        and MUMPS' INFOG(1), the same on every rank; 0 if none)."""
        ksp = self.snes.getKSP()
        text = f" (the linear solve: {_KSP_REASONS.get(ksp.getConvergedReason(), str(ksp.getConvergedReason()))}"
        pc = ksp.getPC()
        if _factorised_by_mumps(pc):
            try:
                info = pc.getFactorMatrix().getMumpsInfog(1)
            except PETSc.Error:  # no factor matrix to ask: the reason above is all there is
                info = 0
            if info < 0:
                text += f"; MUMPS error INFOG(1) = {info}: " + _MUMPS_ERRORS.get(info, "see MUMPS' user guide")
            return text + ")", min(info, 0)
        return text + ")", 0

    def _worst(self) -> Worst:
        """Where the residual of the current iterate is largest (over all ranks)."""
        try:
            self.assemble_residual(self.x, self.b)
        except ArithmeticError:  # outside the domain everywhere, as far as this iterate tells
            self.b.array[:] = np.nan
        V = self.u.function_space
        bs, n = V.dofmap.index_map_bs, V.dofmap.index_map.size_local
        r = np.linalg.norm(np.nan_to_num(self.b.array_r.reshape(-1, bs)[:n], nan=np.inf), axis=1)
        i = int(np.argmax(r)) if n else -1
        gdim = V.mesh.geometry.dim
        X = V.tabulate_dof_coordinates()[i, :gdim] if n else np.zeros(gdim)
        u = self.u.x.array.reshape(-1, bs)[i, :gdim] if n else np.zeros(gdim)
        found = V.mesh.comm.allgather((float(r[i]) if n else -1.0, X, X + u))
        best = max(found, key=lambda f: f[0])
        return Worst(best[0], best[1], best[2])

    def destroy(self) -> None:
        for obj in (self.snes, self.A, self.b, self.x) + ((self.P,) if self.factor_type else ()):
            obj.destroy()
        if self.search is not None:
            self.search.destroy()


def _factorised_by_mumps(pc: PETSc.PC) -> bool:
    return pc.getType() in ("cholesky", "lu") and pc.getFactorSolverType() == "mumps"


def _set_mumps_controls(ksp: PETSc.KSP, A: PETSc.Mat, P: PETSc.Mat, options: dict) -> None:
    """MUMPS reads its ICNTL/CNTL options at the first factorisation, after a solver's options have left the database:
    they are set on the factor matrix here instead (MUMPS keeps them until then)."""
    controls = {k: v for k, v in options.items() if k.startswith(("mat_mumps_icntl_", "mat_mumps_cntl_"))}
    pc = ksp.getPC()
    if not controls or not _factorised_by_mumps(pc):
        return
    ksp.setOperators(A, P)
    pc.setFactorSetUpSolverType()
    F = pc.getFactorMatrix()
    for k, v in controls.items():
        which = int(k.rsplit("_", 1)[1])
        if "_icntl_" in k:
            F.setMumpsIcntl(which, int(v))
        else:
            F.setMumpsCntl(which, float(v))


def check_petsc_options(options: dict, symmetric: bool = True, reused: bool = False) -> list[str]:
    """Problems with a scene's PETSc ``options`` (names without the leading dash), found before any mesh is built
    by solving a small SPD system with them under a private prefix: a value PETSc refuses, and a name no PETSc
    object read (a misspelling). One line per problem, naming the option, its value and PETSc's word. ``reused``:
    with the Krylov options of a reused factorisation (:data:`REUSE_OPTIONS`)."""
    prefix = f"skinfemcheck{next(_counter)}_"
    merged = {**DEFAULT_OPTIONS, **(reuse_options(options) if reused else {}),
              **({} if symmetric else {"pc_type": "lu"}), **options}
    opts = PETSc.Options()
    problems = []
    for k, v in merged.items():
        opts[prefix + k] = v
    n = 6
    A = PETSc.Mat().createAIJ([n, n], nnz=3, comm=PETSc.COMM_SELF)
    for i in range(n):  # the 1D Laplacian: SPD, so every solver type applies
        A.setValue(i, i, 2.0)
        if i > 0:
            A.setValue(i, i - 1, -1.0)
            A.setValue(i - 1, i, -1.0)
    A.assemble()
    b, x = A.createVecLeft(), A.createVecRight()
    snes = PETSc.SNES().create(PETSc.COMM_SELF)
    snes.setOptionsPrefix(prefix)
    snes.setFunction(lambda s, X, F: (A.mult(X, F), F.axpy(-1.0, b)), A.createVecLeft())
    snes.setJacobian(lambda s, X, J, P: None, A, A)
    b.set(1.0)
    PETSc.Sys.pushErrorHandler("ignore")  # PETSc's own traceback would reach the user
    try:
        snes.setFromOptions()
        snes.solve(None, x)
    except PETSc.Error as err:
        bad = ", ".join(f"{k} = {v!r}" for k, v in options.items())
        problems.append(f"solver.petsc_options ({bad}): PETSc refused them (error {err.ierr}: "
                        f"{_petsc_error_text(err)})")
    finally:
        PETSc.Sys.popErrorHandler()
    if not problems:
        for k, v in options.items():
            if petsc_option_used(prefix + k) is False:
                problems.append(f"solver.petsc_options.{k} = {v!r}: no PETSc solver object reads this option "
                                "(misspelt, or it needs another solver type)")
    for k in merged:
        opts.delValue(prefix + k)
    for obj in (snes, A, b, x):
        obj.destroy()
    return problems


def _petsc_error_text(err) -> str:
    text = {56: "no support for this operation or value", 62: "invalid argument", 63: "argument out of range",
            86: "unknown type"}.get(err.ierr, "see the PETSc manual")
    return text
