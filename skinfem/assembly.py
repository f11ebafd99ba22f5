"""Every assembly of skinfem's forms, in one place: each first brings the material-point states up to date
(:func:`skinfem.material_points.refresh`), so no form is assembled with stresses of another displacement."""

from __future__ import annotations

import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI
from petsc4py import PETSc

from .material_points import refresh


def assemble_scalar(form) -> float:
    """Globally summed value of a compiled scalar form."""
    refresh(form)
    return form.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM)


def assemble_vector(b: PETSc.Vec, form) -> PETSc.Vec:
    """b = the compiled linear form, ghost contributions summed into their owners."""
    refresh(form)
    with b.localForm() as loc:
        loc.set(0.0)
    dolfinx.fem.petsc.assemble_vector(b, form)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return b


def assemble_matrix(A: PETSc.Mat, form, bcs=()) -> PETSc.Mat:
    """A = the compiled bilinear form, with identity rows and columns on the Dirichlet dofs of ``bcs``."""
    refresh(form)
    A.zeroEntries()
    dolfinx.fem.petsc.assemble_matrix(A, form, bcs=list(bcs))
    A.assemble()
    return A
