"""How the solve scales (not a test): linear solvers against DOF count, and ranks, on the 3D quarter indentation.

    env/run python3 benchmarks/scaling.py solvers --refine 0.5 1.0 1.4 2.0   # one Newton system per mesh
    env/run python3 benchmarks/scaling.py solvers --refine 2.5 --solver "MUMPS Cholesky, out of core"
    env/run python3 benchmarks/scaling.py ranks --refine 1.0                  # a run, serial and mpirun -n 2
    env/run python3 benchmarks/scaling.py bandwidth                           # the memory's, 1 and 2 ranks

``solvers``: the paper's scene on the quarter model, undeformed, the needle where it is half-way through the run
(the first Newton system of a step: contact, layers), solved by MUMPS Cholesky and by GMRES with algebraic multigrid
(GAMG, with the rigid-body near-nullspace) to the relative residual 1e-8; wall times of set-up (factorisation, or
the multigrid hierarchy) and solve, Krylov iterations, the solution's difference from the direct one, and memory
(MUMPS' own count, and the process's peak resident size). ``ranks``: the indentation to 20 um, serial and on 2
ranks, with the split of the wall time (PETSc's event log) and the force of both. ``bandwidth``: the memory
bandwidth one rank gets alone and each of two ranks gets together (a STREAM-like triad on arrays far larger than the
caches): what the machine gives two ranks in memory-bound work, to read beside a two-rank speed-up. Each writes
markdown to benchmarks/output/.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

import dolfinx
import dolfinx.fem.petsc
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from skinfem import linear
from skinfem import mesh as meshing
from skinfem.assembly import assemble_matrix, assemble_vector
from skinfem.problem import Problem
from skinfem.scene import load_scene
from skinfem.simulation import run
from skinfem.solver import rigid_body_modes
from skinfem.sweep import mpirun_environment

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "benchmarks" / "output"
COMMON = ["output.render=false", "output.xdmf=false", "output.plots=false", 'skin.model="quarter"',
          "mesh.fine_radius_mm=0.04"]
SOLVERS = {
    "MUMPS Cholesky": dict(ksp_type="preonly", pc_type="cholesky", pc_factor_mat_solver_type="mumps",
                           mat_mumps_icntl_14=200),
    "GMRES + GAMG": linear.iterative_options(),
    # the factors on disk (MUMPS_OOC_TMPDIR, /tmp by default): memory for the fronts being factorised only
    "MUMPS Cholesky, out of core": dict(ksp_type="preonly", pc_type="cholesky", pc_factor_mat_solver_type="mumps",
                                        mat_mumps_icntl_14=200, mat_mumps_icntl_22=1),
}
DEFAULT_SOLVERS = ["MUMPS Cholesky", "GMRES + GAMG"]


def _peak_rss_GB() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux


def newton_system(refine: float):
    """The Jacobian and residual of the quarter indentation, u = 0, the needle where it is half-way through."""
    scene = load_scene(None, [*COMMON, "motion.final_depth_mm=0.02", f"mesh.refine={refine}"])
    t = time.perf_counter()
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    mesh_s = time.perf_counter() - t
    problem.set_time(0.5 * scene.motion.end_time)  # the needle where it is half-way through the run
    u = problem.u
    v, du = ufl.TestFunction(problem.V), ufl.TrialFunction(problem.V)
    R = ufl.derivative(problem.energy(u), u, v)
    Rf, Jf = dolfinx.fem.form(R), dolfinx.fem.form(ufl.derivative(R, u, du))
    A, b = dolfinx.fem.petsc.create_matrix(Jf), dolfinx.fem.petsc.create_vector(Rf)
    t = time.perf_counter()
    assemble_matrix(A, Jf, problem.bcs)
    assemble_s = time.perf_counter() - t
    assemble_vector(b, Rf)
    dolfinx.fem.petsc.set_bc(b, problem.bcs, u.x.petsc_vec, -1.0)
    return problem, A, b, dict(mesh_s=mesh_s, assemble_s=assemble_s)


def solvers(refines: list[float], names: list[str]) -> None:
    comm = MPI.COMM_WORLD
    lines = [f"Linear solvers on the quarter indentation's Newton system ({date.today()}, {platform.node()}, "
             f"{comm.size} rank(s))", "",
             "| DOFs | solver | set-up (s) | solve (s) | total (s) | Krylov | difference from direct | "
             "relative residual | MUMPS memory (GB) | peak RSS (GB) |", "|" + "---|" * 10]
    for refine in refines:
        problem, A, b, info = newton_system(refine)
        dofs = A.getSize()[0]
        direct = None
        for name in names:
            options = SOLVERS[name]
            ksp = PETSc.KSP().create(comm)
            prefix = f"scaling{refine}_{name.split()[0]}_".replace(".", "p")
            ksp.setOptionsPrefix(prefix)
            opts = PETSc.Options()
            for k, val in options.items():
                opts[prefix + k] = val
            if options["pc_type"] == "gamg":
                A.setNearNullSpace(rigid_body_modes(problem.V, b))
            ksp.setOperators(A)
            ksp.setFromOptions()
            x = b.duplicate()
            t = time.perf_counter()
            ksp.setUp()
            setup = time.perf_counter() - t
            t = time.perf_counter()
            ksp.solve(b, x)
            solve = time.perf_counter() - t
            memory = float("nan")
            if options["pc_type"] == "cholesky":
                try:  # MUMPS' estimate of its memory, all ranks (MB): in core INFOG(17), out of core INFOG(27)
                    memory = ksp.getPC().getFactorMatrix().getMumpsInfog(27 if "mat_mumps_icntl_22" in options
                                                                         else 17) / 1e3
                except (AttributeError, PETSc.Error):
                    pass
            if options["pc_type"] == "cholesky" and direct is None:
                direct = x.copy()  # the first factorisation is the reference of the others
            diff = (x - direct).norm() / direct.norm() if direct is not None else float("nan")
            r = b.duplicate()
            A.mult(x, r)
            r.axpy(-1.0, b)
            residual = r.norm() / b.norm()  # ||A x - b|| / ||b||: the solve checked on its own
            r.destroy()
            if ksp.getConvergedReason() < 0:
                diff = float("nan")  # not converged (the reason is printed)
                print(f"{name} did not converge: reason {ksp.getConvergedReason()}", flush=True)
            rss = comm.allreduce(_peak_rss_GB(), op=MPI.SUM)
            lines.append(f"| {dofs} | {name} | {setup:.2f} | {solve:.2f} | {setup + solve:.2f} | "
                         f"{ksp.getIterationNumber()} | {diff:.1e} | {residual:.1e} | {memory:.2f} | {rss:.2f} |")
            if comm.rank == 0:
                print(lines[-1], f"(mesh {info['mesh_s']:.1f} s, assembly {info['assemble_s']:.2f} s)", flush=True)
            ksp.destroy()
            x.destroy()
            for k in options:
                opts.delValue(prefix + k)
        A.destroy()
        b.destroy()
    _write("solvers.md", lines)


EVENTS = {"Jacobian": ["SNESJacobianEval"], "residual": ["SNESFunctionEval"],
          "factorisation": ["MatCholFctrSym", "MatCholFctrNum", "MatLUFactorSym", "MatLUFactorNum"],
          "solves": ["MatSolve"]}


def _one_run(refine: float, overrides: list[str]) -> None:
    """Run the indentation (to 20 um) and print one JSON line on rank 0: wall, DOFs, iterations, split, force."""
    PETSc.Log.begin()
    scene = load_scene(None, [*COMMON, "motion.final_depth_mm=0.02", f"mesh.refine={refine}", *overrides])
    t = time.perf_counter()
    r = run(scene, None, log=lambda m: None)
    wall = time.perf_counter() - t
    split = {k: MPI.COMM_WORLD.allreduce(sum(float(PETSc.Log.Event(e).getPerfInfo()["time"]) for e in names),
                                         op=MPI.MAX) for k, names in EVENTS.items()}
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(dict(ranks=MPI.COMM_WORLD.size, dofs=r.dofs, wall=wall, steps=r.steps, newton=r.newton,
                              split=split, force=max(x["reaction_force_N"] for x in r.rows))), flush=True)


def _child(n: int, args: list[str]) -> dict:
    """This script run with ``args`` (a hidden subcommand) on ``n`` ranks: the last JSON line it printed."""
    cmd = [sys.executable, __file__, *args]
    if n > 1:
        cmd = ["mpirun", "-n", str(n), *cmd]
    with mpirun_environment(n) as env:
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, env=env)
    found = [line for line in p.stdout.splitlines() if line.startswith("{")]
    if p.returncode != 0 or not found:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
    return json.loads(found[-1])


def ranks(refines: list[float], overrides: list[str]) -> None:
    lines = [f"Ranks on the quarter indentation to 20 um ({date.today()}, {platform.node()})", "",
             "| DOFs | ranks | wall (s) | speed-up | Newton | s / Newton | Jacobian | residual | factorisation | "
             "solves | peak force (mN) |", "|" + "---|" * 11]
    for refine in refines:
        serial = None
        for n in (1, 2):
            d = _child(n, ["_run", "--refine", str(refine), *sum((["--set", o] for o in overrides), [])])
            serial = serial or d
            s = d["split"]
            per = d["wall"] / max(d["newton"], 1)
            lines.append(f"| {d['dofs']} | {n} | {d['wall']:.1f} | {serial['wall'] / d['wall']:.2f} | {d['newton']} | "
                         f"{per:.3f} | {s['Jacobian']:.1f} | {s['residual']:.1f} | {s['factorisation']:.1f} | "
                         f"{s['solves']:.1f} | {1e3 * d['force']:.4f} |")
            print(lines[-1], flush=True)
    _write("ranks.md", lines)


def _triad() -> None:
    """On every rank at once: a = b + s c on 2^25 doubles per array, ten times; one JSON line on rank 0 with the
    slowest rank's best time and the bytes moved (numpy's two passes: 5 arrays' traffic, 40 bytes an element)."""
    import numpy as np

    n = 2**25
    a, b, c = np.zeros(n), np.random.default_rng(1).random(n), np.random.default_rng(2).random(n)
    best = float("inf")
    for _ in range(10):
        MPI.COMM_WORLD.Barrier()
        t = time.perf_counter()
        np.multiply(c, 3.0, out=a)
        np.add(a, b, out=a)
        best = min(best, MPI.COMM_WORLD.allreduce(time.perf_counter() - t, op=MPI.MAX))
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(dict(ranks=MPI.COMM_WORLD.size, seconds=best, bytes_per_rank=40 * n)), flush=True)


def bandwidth() -> None:
    lines = [f"Memory bandwidth, a triad on every rank at once ({date.today()}, {platform.node()})", "",
             "| ranks | GB/s per rank | GB/s in all | in all against one rank |", "|---|---|---|---|"]
    alone = None
    for n in (1, 2):
        d = _child(n, ["_triad"])
        per = d["bytes_per_rank"] / d["seconds"] / 1e9
        alone = alone or per
        lines.append(f"| {n} | {per:.2f} | {n * per:.2f} | {n * per / alone:.2f} |")
        print(lines[-1], flush=True)
    _write("bandwidth.md", lines)


def _write(name: str, lines: list[str]) -> None:
    if MPI.COMM_WORLD.rank == 0:
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / name).write_text("\n".join(lines) + "\n")
        print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["solvers", "ranks", "bandwidth", "_run", "_triad"])
    ap.add_argument("--refine", type=float, nargs="+", default=[1.0])
    ap.add_argument("--set", action="append", default=[], help="scene override, as for skinfem run")
    ap.add_argument("--solver", choices=list(SOLVERS), action="append", help=f"default: {DEFAULT_SOLVERS}")
    args = ap.parse_args()
    if args.what == "solvers":
        solvers(args.refine, args.solver or DEFAULT_SOLVERS)
    elif args.what == "ranks":
        ranks(args.refine, args.set)
    elif args.what == "bandwidth":
        bandwidth()
    elif args.what == "_triad":
        _triad()
    else:
        _one_run(args.refine[0], args.set)


if __name__ == "__main__":
    main()
