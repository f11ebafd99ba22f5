"""The consumed core's loading averaged over a material length (the ``nonlocal`` criterion of
:mod:`skinfem.erosion`).

The local criterion compares each cell's own mean strain energy density W with W_c. Under a rounded edge W peaks
at the contact, so the finer the cells there, the higher the peak a front cell holds and the earlier it goes: the
erosion's decisions, and with them the force between the breakthrough and the deep stroke, follow the mesh
(docs/findings/deep.md). The nonlocal criterion instead erodes a front cell when the cell mean of the averaged
loading

    ybar - l^2 div grad ybar = W / W_c   in the living skin,    grad ybar . n = 0 on its boundary (the hole's too)

reaches 1 (Peerlings et al. 1996's implicit gradient average: in an infinite body ybar is W / W_c convolved with
the screened-Poisson kernel, which in 2D has the mean radius pi l / 2). The length l (mm) is a property of the
material's process zone, not of the mesh: once the cells resolve it (h well below l) the decisions converge with
the mesh. A uniform loading is its own average; the average is taken over the living cells only, so the eroded
hole neither dilutes it nor carries it. ybar is a P1 field; the solve is linear, symmetric positive definite,
one per accepted state.
"""

from __future__ import annotations

from collections.abc import Callable

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from .assembly import assemble_matrix, assemble_vector, compile_form

#: The eroded cells' mass, a fraction of the living cells' (nodes that only eroded cells hold stay at 0).
EMPTY_MASS = 1e-8


class GradientAverage:
    """The implicit-gradient average ybar (-) of a loading over the cells where ``alive`` (DG0) is 1, with length
    ``length`` (mm). ``source(v)``: the loading's linear form for a test function v, the integral of W / W_c v
    times the volume factor over the living cells (0 on eroded ones); ``weight``: that volume factor (2 pi r in
    axisymmetry)."""

    def __init__(self, msh: dolfinx.mesh.Mesh, source: Callable[[ufl.Argument], ufl.Form],
                 alive: dolfinx.fem.Function, weight, length: float):
        if not length > 0.0:
            raise ValueError(f"length = {length!r} mm: the average needs a length > 0")
        self.length = float(length)
        V = dolfinx.fem.functionspace(msh, ("Lagrange", 1))
        self.field = dolfinx.fem.Function(V, name="averaged_core_loading")
        p, q = ufl.TrialFunction(V), ufl.TestFunction(V)
        l2 = dolfinx.fem.Constant(msh, self.length ** 2)
        dx2 = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2})
        operator = (alive * (p * q + l2 * ufl.inner(ufl.grad(p), ufl.grad(q)))
                    + EMPTY_MASS * (1.0 - alive) * p * q) * weight * dx2
        self._a = compile_form(operator)
        self._L = compile_form(source(q))
        self._A = dolfinx.fem.petsc.create_matrix(self._a)
        self._b = dolfinx.fem.petsc.create_vector(self._L)
        self._ksp = PETSc.KSP().create(msh.comm)
        self._ksp.setType("cg")
        self._ksp.getPC().setType("jacobi")
        self._ksp.setTolerances(rtol=1e-12, atol=1e-30, max_it=10000)
        self._alive, self._comm = alive, msh.comm
        self._alive_then: np.ndarray | None = None  # the living cells the operator was assembled for
        self._b_then: np.ndarray | None = None  # the loading ``field`` was solved for (this rank's part)

    def update(self) -> dolfinx.fem.Function:
        """Solve for ybar at the present displacement (the operator reassembled when cells have eroded). The same
        operator and loading as the last solve (a state asked for again, as the reported front loading asks for the
        accepted state's) give the field already solved, without solving again."""
        alive = self._alive.x.array
        changed = self._alive_then is None or not np.array_equal(alive, self._alive_then)
        reassembled = self._comm.allreduce(changed, op=MPI.LOR)  # cells erode on some ranks only: all reassemble
        if reassembled:
            assemble_matrix(self._A, self._a)
            self._ksp.setOperators(self._A)
            self._alive_then = alive.copy()
        assemble_vector(self._b, self._L)
        same = not reassembled and self._b_then is not None and np.array_equal(self._b.array_r, self._b_then)
        if self._comm.allreduce(same, op=MPI.LAND):  # the solve is collective: every rank skips it or none
            return self.field
        self._b_then = None  # until this solve has converged
        self._ksp.solve(self._b, self.field.x.petsc_vec)
        reason = self._ksp.getConvergedReason()
        if reason <= 0:
            raise ArithmeticError(f"the core loading's average did not converge (KSP reason {reason})")
        self.field.x.scatter_forward()
        self._b_then = self._b.array_r.copy()
        return self.field
