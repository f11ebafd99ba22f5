"""Every assembly of skinfem's forms, in one place: each first brings the material-point states up to date
(:func:`skinfem.material_points.refresh`), so no form is assembled with stresses of another displacement.

A Python exception in that local work on one rank must not leave the others waiting in the assembly's
communication: each assembly agrees on success across the ranks before it communicates, and a failure on one rank
is raised on every rank (:class:`RankFault` on the others, an :class:`ArithmeticError` if the failure was one)."""

from __future__ import annotations

import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI
from petsc4py import PETSc

from .material_points import reduced, refresh


class RankFault(RuntimeError):
    """Another rank failed in the local part of an assembly (its exception named in the message)."""


class RankArithmeticFault(RankFault, ArithmeticError):
    """Another rank's local work was outside the residual's domain (an arithmetic error there)."""


def _agreed(comm: MPI.Comm, local):
    """``local()`` (this rank's share, no communication), then every rank learns whether all succeeded; a failure
    anywhere is raised everywhere."""
    if comm.size == 1:
        return local()
    try:
        out, err = local(), None
    except Exception as e:  # noqa: BLE001  (raised again below, on every rank)
        out, err = None, e
    if not comm.allreduce(err is not None, op=MPI.LOR):
        return out
    faults = comm.allgather(None if err is None else (type(err).__name__, str(err), isinstance(err, ArithmeticError)))
    if err is not None:
        raise err
    rank, (name, text, arithmetic) = next((r, f) for r, f in enumerate(faults) if f is not None)
    raise (RankArithmeticFault if arithmetic else RankFault)(f"on rank {rank}: {name}: {text}")


def compile_form(form, jit_options: dict | None = None) -> dolfinx.fem.Form:
    """The UFL ``form`` compiled for skinfem's assemblies: without the material points' terms that vanish where
    they are evaluated (:func:`skinfem.material_points.reduced`)."""
    return dolfinx.fem.form(reduced(form), jit_options=jit_options)


def assemble_scalar(form) -> float:
    """Globally summed value of a compiled scalar form."""
    def local():
        refresh(form)
        return dolfinx.fem.assemble_scalar(form)

    comm = form.mesh.comm
    return comm.allreduce(_agreed(comm, local), op=MPI.SUM)


def assemble_vector(b: PETSc.Vec, form) -> PETSc.Vec:
    """b = the compiled linear form, ghost contributions summed into their owners."""

    def local():
        refresh(form)
        with b.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b, form)

    _agreed(form.mesh.comm, local)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return b


def insert_structure(A: PETSc.Mat, form, bcs=()) -> PETSc.Mat:
    """A new matrix of ``form`` given its nonzero structure, which dolfinx leaves empty until the first assembly (a
    copy of A in another storage takes it from there): the form's element matrices inserted once, from the material
    points as they stand. Their values mean nothing; :func:`assemble_matrix` replaces them."""
    dolfinx.fem.petsc.assemble_matrix(A, form, bcs=list(bcs))
    A.assemble()
    return A


def assemble_matrix(A: PETSc.Mat, form, bcs=()) -> PETSc.Mat:
    """A = the compiled bilinear form, with identity rows and columns on the Dirichlet dofs of ``bcs``."""
    _agreed(form.mesh.comm, lambda: refresh(form))  # (dolfinx's matrix assembly flushes: it communicates)
    A.zeroEntries()
    dolfinx.fem.petsc.assemble_matrix(A, form, bcs=list(bcs))
    A.assemble()
    return A
