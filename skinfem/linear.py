"""The linear solver inside Newton, chosen for the mesh once it is built.

A direct factorisation (MUMPS: Cholesky for the symmetric Jacobian of an energy, LU with friction) while it fits in
memory; beyond that the same factorisation out of core (its factors on disk, in MUMPS_OOC_TMPDIR or /tmp, memory for
the fronts being factorised only) while that fits and the disk holds the factors; GMRES preconditioned by algebraic
multigrid (GAMG with the rigid-body near-nullspace) beyond both. On the
Newton systems of skinfem's scenes (penalty contact on a curved needle, layers 180x apart in stiffness, kappa = 20
mu) the multigrid path needs hundreds of Krylov iterations and does not overtake the factorisation in the range
measured (``benchmarks/scaling.py solvers``, docs/benchmarks.md), so memory alone decides: the factorisation's is
:mod:`skinfem.cost`'s estimate, against the memory the machine has free. The choice and its reason are logged and
written to ``analysis.txt``.

The Jacobian is assembled in PETSc's block storage (BAIJ, one block per pair of nodes) for the factorisations:
dolfinx inserts the element matrices a block at a time and PETSc multiplies by whole blocks (GMRES on a kept
factorisation), both cheaper than in the scalar AIJ storage (docs/benchmarks.md). MUMPS' LU (friction) reads it
as it is. MUMPS' Cholesky takes no BAIJ matrix: it reads a copy, the upper triangle of blocks (SBAIJ) on one rank
and AIJ on more (PETSc 3.22 cannot copy a distributed BAIJ matrix to SBAIJ), with the same numbers, so the same
factors. The iterative path, and any solver a scene names itself, assemble in AIJ.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field, replace

from .cost import FACTOR_BYTES_PER_DOF

#: The share of the free memory a factorisation may take before the iterative solver is chosen instead.
MEMORY_SHARE = 0.5
#: solver.factorisation = "auto" keeps the factorisation across Newton iterations from this many DOFs in 3D, where
#: a factorisation costs tens of triangular solves (measured: docs/benchmarks.md).
REUSE_FROM_DOFS_3D = 30_000
ITERATIVE = "GMRES + GAMG"
#: Memory of an out-of-core factorisation over the in-core one (MUMPS' own estimates: 5.87 GB out of core at 502 k DOFs
#: in 3D against about 22 GB in core, docs/benchmarks.md), with a margin.
OUT_OF_CORE_SHARE = 0.3


def iterative_options() -> dict:
    """GMRES (right-preconditioned: its tolerance is on the true residual) with GAMG: CG breaks down on the
    indefinite Jacobians a step starts from (a curved needle's contact Hessian with the predictor's penetration, a
    softening crack, a snap)."""
    return {"ksp_type": "gmres", "ksp_pc_side": "right", "ksp_gmres_restart": 100, "ksp_rtol": 1e-8,
            "ksp_max_it": 1000, "pc_type": "gamg"}


@dataclass(frozen=True)
class LinearSolver:
    """The chosen solver: a name, its PETSc options (under the scene's own) and why."""

    name: str
    reason: str
    options: dict = field(default_factory=dict)
    reuse: bool = False  # the factorisation (or multigrid hierarchy) kept across Newton iterations
    matrix_type: str = "aij"  # PETSc's storage of the Jacobian (``dolfinx.fem.petsc.create_matrix``)
    factor_type: str = ""  # the storage of a copy that the factorisation reads ('sbaij', 'aij'); '': none

    def describe(self) -> str:
        blocks = ", the Jacobian stored in blocks of a node's components (BAIJ)" if self.matrix_type == "baij" else ""
        if self.factor_type:
            blocks += f", factorised from a copy in {self.factor_type.upper()}"
        kept = ("\n  the factorisation is kept as GMRES's preconditioner across Newton iterations (refactorised when "
                "a solve needs more than solver.refactor_krylov iterations)" if self.reuse else "")
        return f"linear solver: {self.name}: {self.reason}{blocks}{kept}\n"


def free_memory_GB() -> float | None:
    """MemAvailable of /proc/meminfo (GB); None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1e6
    except OSError:
        pass
    return None


def free_disk_GB() -> float:
    """Free space where MUMPS writes out-of-core factors (MUMPS_OOC_TMPDIR, else /tmp), GB."""
    return shutil.disk_usage(os.environ.get("MUMPS_OOC_TMPDIR", "/tmp")).free / 1e9


def choose(requested: str, dofs: int, gdim: int, symmetric: bool, scene_options: dict,
           free_GB: float | None = None, factorisation: str = "every-iteration",
           disk_GB: float | None = None, ranks: int = 1) -> LinearSolver:
    """The linear solver for a mesh of ``dofs`` DOFs in ``gdim`` dimensions on ``ranks`` MPI ranks: ``requested``
    is the scene's ``solver.linear_solver`` ('auto', 'direct' or 'iterative'), ``factorisation`` its
    ``solver.factorisation``; PETSc options of the scene that name a KSP or PC type win over any choice.
    ``free_GB``, ``disk_GB``: the free memory and disk (read from the machine when not given)."""
    solver = _choose(requested, dofs, gdim, symmetric, scene_options, free_GB, disk_GB, ranks)
    reuse = factorisation == "reused" or (factorisation == "auto" and gdim == 3 and dofs >= REUSE_FROM_DOFS_3D)
    return replace(solver, reuse=reuse)


def _choose(requested: str, dofs: int, gdim: int, symmetric: bool, scene_options: dict,
            free_GB: float | None, disk_GB: float | None, ranks: int) -> LinearSolver:
    direct, direct_options = f"MUMPS {'Cholesky' if symmetric else 'LU'}", ({} if symmetric else {"pc_type": "lu"})
    copy = "" if not symmetric else "sbaij" if ranks == 1 else "aij"  # what Cholesky reads (module docstring)

    def factorised(name: str, reason: str, options: dict) -> LinearSolver:
        """A MUMPS factorisation, its Jacobian in block storage (and Cholesky's copy)."""
        return LinearSolver(name, reason, options, matrix_type="baij", factor_type=copy)

    if "ksp_type" in scene_options or "pc_type" in scene_options:
        return LinearSolver("the scene's PETSc options", "solver.petsc_options names the Krylov method or the "
                            "preconditioner", direct_options)
    if requested == "direct":
        return factorised(direct, "requested by the scene", direct_options)
    if requested == "iterative":
        return LinearSolver(ITERATIVE, "requested by the scene", iterative_options())
    memory = FACTOR_BYTES_PER_DOF[gdim] * dofs / 1e9
    free = free_memory_GB() if free_GB is None else free_GB
    if free is not None and memory > MEMORY_SHARE * free:
        too_big = (f"a factorisation of {dofs} DOFs needs about {memory:.3g} GB, more than {MEMORY_SHARE:.0%} of the "
                   f"{free:.3g} GB free")
        disk = free_disk_GB() if disk_GB is None else disk_GB
        if OUT_OF_CORE_SHARE * memory <= MEMORY_SHARE * free and memory <= MEMORY_SHARE * disk:
            return factorised(f"{direct}, out of core", f"chosen automatically: {too_big}; out of core about "
                              f"{OUT_OF_CORE_SHARE * memory:.3g} GB, its factors on disk ({disk:.3g} GB free)",
                              {**direct_options, "mat_mumps_icntl_22": 1})
        return LinearSolver(ITERATIVE, f"chosen automatically: {too_big}, and out of core "
                            f"{OUT_OF_CORE_SHARE * memory:.3g} GB with {disk:.3g} GB of disk free",
                            iterative_options())
    return factorised(direct, f"chosen automatically: {dofs} DOFs, a factorisation of about {memory:.3g} GB"
                      + (f" of the {free:.3g} GB free" if free is not None else ""), direct_options)
