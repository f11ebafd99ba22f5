"""The linear solver inside Newton, chosen for the mesh once it is built.

A direct factorisation (MUMPS: Cholesky for the symmetric Jacobian of an energy, LU with friction) while it is the
faster and fits in memory; conjugate gradients (GMRES with friction) preconditioned by algebraic multigrid (GAMG
with the rigid-body near-nullspace) beyond that. The crossover is measured (``benchmarks/scaling.py solvers``, the
table in docs/benchmarks.md); the memory of a factorisation is :mod:`skinfem.cost`'s estimate against the memory
the machine has free. The choice and its reason are logged and written to ``analysis.txt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .cost import FACTOR_BYTES_PER_DOF

#: DOFs above which CG + GAMG solves a Newton system faster than MUMPS (None: never, in 2D the fill-in stays low).
CROSSOVER_DOFS: dict[int, int | None] = {2: None, 3: 400_000}
#: The share of the free memory a factorisation may take before the iterative solver is chosen instead.
MEMORY_SHARE = 0.5


def _iterative(symmetric: bool) -> dict:
    return {"ksp_type": "cg" if symmetric else "gmres", "ksp_pc_side": "left", "pc_type": "gamg",
            "ksp_norm_type": "unpreconditioned", "ksp_rtol": 1e-8, "ksp_max_it": 1000,
            "pc_gamg_threshold": 0.01, "mg_levels_ksp_type": "chebyshev", "mg_levels_pc_type": "jacobi"}


@dataclass(frozen=True)
class LinearSolver:
    """The chosen solver: a name, its PETSc options (under the scene's own) and why."""

    name: str
    reason: str
    options: dict = field(default_factory=dict)

    def describe(self) -> str:
        return f"linear solver: {self.name}: {self.reason}\n"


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


def choose(requested: str, dofs: int, gdim: int, symmetric: bool, scene_options: dict,
           free_GB: float | None = None) -> LinearSolver:
    """The linear solver for a mesh of ``dofs`` DOFs in ``gdim`` dimensions: ``requested`` is the scene's
    ``solver.linear_solver`` ('auto', 'direct' or 'iterative'); PETSc options of the scene that name a KSP or PC
    type win over any choice."""
    direct = LinearSolver(f"MUMPS {'Cholesky' if symmetric else 'LU'}", "", {} if symmetric else {"pc_type": "lu"})
    iterative = LinearSolver(f"{'CG' if symmetric else 'GMRES'} + GAMG", "", _iterative(symmetric))
    if "ksp_type" in scene_options or "pc_type" in scene_options:
        return LinearSolver("the scene's PETSc options", "solver.petsc_options names the Krylov method or the "
                            "preconditioner", direct.options)
    if requested == "direct":
        return LinearSolver(direct.name, "requested by the scene", direct.options)
    if requested == "iterative":
        return LinearSolver(iterative.name, "requested by the scene", iterative.options)
    memory = FACTOR_BYTES_PER_DOF[gdim] * dofs / 1e9
    free = free_memory_GB() if free_GB is None else free_GB
    if free is not None and memory > MEMORY_SHARE * free:
        return LinearSolver(iterative.name, f"chosen automatically: a factorisation of {dofs} DOFs needs about "
                            f"{memory:.3g} GB, more than {MEMORY_SHARE:.0%} of the {free:.3g} GB free",
                            iterative.options)
    crossover = CROSSOVER_DOFS[gdim]
    if crossover is not None and dofs > crossover:
        return LinearSolver(iterative.name, f"chosen automatically: {dofs} DOFs, above the {crossover} where it "
                            "overtakes MUMPS in 3D (docs/benchmarks.md)", iterative.options)
    where = (f"below the {crossover} DOFs where CG + GAMG overtakes it in 3D" if crossover is not None
             else "in 2D the factorisation stays the faster")
    return LinearSolver(direct.name, f"chosen automatically: {dofs} DOFs, {where}; about {memory:.3g} GB",
                        direct.options)
