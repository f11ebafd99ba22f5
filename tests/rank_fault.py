"""Run by tests/test_solver.py under ``mpirun -n 2``: a fault in the local part of the residual's assembly on
rank 1 only, an arithmetic one and another; each rank writes what its solve raised, then solves again, into
``rank<r>.txt`` in the folder given."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parent))
import skinfem.assembly as assembly  # noqa: E402
from skinfem.solver import NonlinearSolver, SolverError  # noqa: E402
from test_solver import _block  # noqa: E402

comm = MPI.COMM_WORLD
lines = []
for raised in (ZeroDivisionError("a crushed cell"), KeyError("a fault")):
    u, R, J, bcs = _block(lambda x: np.vstack([0.3 * x[0] ** 2, 0.1 * x[1] * x[0]]))
    s = NonlinearSolver(R, J, u, bcs)
    base, calls = assembly.refresh, []

    def failing(form, base=base, raised=raised, calls=calls):
        calls.append(1)
        if comm.rank == 1 and len(calls) >= 3:
            raise raised
        return base(form)

    assembly.refresh = failing
    try:
        s.solve()
        outcome = "converged"
    except SolverError as err:
        outcome = f"SolverError {err.reason}"
    except Exception as err:  # noqa: BLE001  (what the rank raised is the output)
        outcome = f"{type(err).__name__} {err}"
    assembly.refresh = base
    lines.append(f"rank {comm.rank} {type(raised).__name__}: {outcome}; again {s.solve().reason}")
(Path(sys.argv[1]) / f"rank{comm.rank}.txt").write_text("\n".join(lines) + "\n")
