"""Where a Newton iteration's time goes (not a test): a scene run under PETSc's event log, and the split of its
wall time into material-point evaluation, residual and Jacobian assembly, factorisation, triangular solves and the
rest (Python, output, gmsh), per Newton iteration. Runs each named variant of the scene side by side.

    env/run python3 benchmarks/profile.py                  # 2D plane strain and 3D quarter, both Ogden paths
    env/run python3 benchmarks/profile.py --model quarter --depth 0.04 --set mesh.size_path_mm=0.012
    env/run python3 benchmarks/profile.py --resume RUN --steps 3   # a few steps of a checkpointed run, per storage

With ``--resume``, each storage variant of the Jacobian (:data:`STORAGE`) continues its own copy of the run folder
RUN (the folder itself is left as it is) for ``--steps`` steps: the same states, the same Newton path.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import tempfile
import time
from datetime import date
from pathlib import Path

from mpi4py import MPI
from petsc4py import PETSc

from skinfem import stepping
from skinfem.scene import load_run_scene, load_scene
from skinfem.simulation import run

COMMON = ["output.render=false", "output.xdmf=false", "output.plots=false"]
SCENES = {  # model -> (scene file, travel (mm) profiled, the scene's settings of the published tables)
    "plane-strain": ("demos/puncture_plane_strain.toml", 0.06,
                     ['solver.analysis="dynamic"', 'solver.cutback="halving"']),  # the demo before 2026-12-25
    "quarter": ("demos/puncture_quarter.toml", 0.04, []),
}
FRESH = 'solver.factorisation="every-iteration"'
VARIANTS = {  # the route taken, step by step: the starting point first
    "symbolic q4": [FRESH, 'mesh.ogden_evaluation="symbolic"', "mesh.quadrature_degree=4"],
    "pointwise q4": [FRESH, 'mesh.ogden_evaluation="pointwise"', "mesh.quadrature_degree=4"],
    "pointwise q2": [FRESH, 'mesh.ogden_evaluation="pointwise"', "mesh.quadrature_degree=2"],
    "q2 reused": ['mesh.ogden_evaluation="pointwise"', "mesh.quadrature_degree=2", 'solver.factorisation="reused"'],
}
#: A resumed run's variants: the solver options added to its scene. With friction the automatic choice is MUMPS' LU
#: on the block storage (BAIJ); the same LU named by the scene runs on the scalar storage (AIJ) (skinfem.linear).
STORAGE = {
    "automatic (LU: blocks)": {},
    "scalar storage (AIJ)": {"pc_type": "lu", "pc_factor_mat_solver_type": "mumps"},
}
# PETSc events (and skinfem's own) -> the split's columns
EVENTS = {
    "material points": ["skinfem:MaterialPoints"],
    "residual": ["SNESFunctionEval"],
    "Jacobian": ["SNESJacobianEval"],
    "factorisation": ["MatCholFctrSym", "MatCholFctrNum", "MatLUFactorSym", "MatLUFactorNum"],
    "solves": ["MatSolve"],
}


def _event_time(name: str) -> float:
    info = PETSc.Log.Event(name).getPerfInfo()
    return MPI.COMM_WORLD.allreduce(float(info["time"]), op=MPI.MAX)


def _event_count(names: list[str]) -> int:
    return MPI.COMM_WORLD.allreduce(sum(int(PETSc.Log.Event(e).getPerfInfo()["count"]) for e in names), op=MPI.MAX)


#: The numeric factorisations (one per factorised Jacobian)
NUMERIC = ["MatCholFctrNum", "MatLUFactorNum"]


def _measured(go):
    """Run ``go()`` (a run, returning its result and wall time) under the event log: the result, its wall and
    the split of that wall into the EVENTS columns and the rest, and the numeric factorisations it made."""
    before = {k: sum(_event_time(e) for e in names) for k, names in EVENTS.items()}
    factorised = _event_count(NUMERIC)
    r, wall = go()
    split = {k: sum(_event_time(e) for e in names) - before[k] for k, names in EVENTS.items()}
    # the material points are evaluated inside the residual assembly (and after the step, for the reports)
    split["residual"] = max(split["residual"] - split["material points"], 0.0)
    split["rest"] = wall - sum(split.values())
    return r, wall, split, _event_count(NUMERIC) - factorised


def profile(path: str, depth: float, overrides: list[str]) -> dict:
    scene = load_scene(Path(path), [f"motion.final_depth_mm={depth}", *COMMON, *overrides])

    def go():
        r = run(scene, None, log=lambda m: None)
        return r, r.wall
    r, wall, split, factorisations = _measured(go)
    return dict(dofs=r.dofs, steps=r.steps, newton=r.newton, failed=r.failed_newton, krylov=r.krylov, wall=wall,
                factorisations=factorisations, force=max(x["reaction_force_N"] for x in r.rows), split=split)


def _limited(steps: int):
    """Stepper.run ending after ``steps`` steps (through its ``on_step`` contract: a reason ends the run)."""
    whole = stepping.Stepper.run

    def run_steps(self, control, on_step=None, **kw):
        taken = [0]

        def count(info):
            taken[0] += 1
            reason = on_step(info) if on_step is not None else None
            return reason or ("profiled" if taken[0] >= steps else None)
        return whole(self, control, on_step=count, **kw)
    return run_steps


def profile_resumed(folder: Path, steps: int, options: dict) -> dict:
    """``steps`` steps of the checkpointed run in ``folder`` continued on a copy, its PETSc options with
    ``options`` added, under the event log."""
    comm = MPI.COMM_WORLD
    tmp = comm.bcast(tempfile.mkdtemp(prefix="skinfem-profile-", dir="/tmp") if comm.rank == 0 else None)
    copy = Path(tmp) / folder.name
    if comm.rank == 0:
        shutil.copytree(folder, copy)
    comm.barrier()
    scene = load_run_scene(copy / "scene.toml")
    solver = scene.solver.model_copy(update={"petsc_options": {**scene.solver.petsc_options, **options}})
    resumed = scene.model_copy(update={"solver": solver})

    def go():
        start = time.perf_counter()
        r = run(resumed, copy, resume=True, log=lambda m: None)
        return r, comm.allreduce(time.perf_counter() - start, op=MPI.MAX)  # with the set-up: mesh, forms, checkpoint
    whole = stepping.Stepper.run
    stepping.Stepper.run = _limited(steps)  # type: ignore[method-assign]
    try:
        r, wall, split, factorisations = _measured(go)
    finally:
        stepping.Stepper.run = whole  # type: ignore[method-assign]
        comm.barrier()
        if comm.rank == 0:
            shutil.rmtree(tmp)
    new = r.rows[-steps:]  # the history holds the run's earlier steps too
    return dict(dofs=r.dofs, steps=len(new), newton=sum(int(x["newton_iterations"]) for x in new),
                failed=sum(int(x["failed_newton_iterations"]) for x in new),
                krylov=sum(int(x["krylov_iterations"]) for x in new), wall=wall, factorisations=factorisations,
                force=r.rows[-1]["reaction_force_N"], split=split)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", choices=sorted(SCENES), action="append")
    ap.add_argument("--depth", type=float, help="needle travel profiled (mm)")
    ap.add_argument("--set", action="append", default=[], help="scene override, as for skinfem run")
    ap.add_argument("--variant", choices=list(VARIANTS), action="append")
    ap.add_argument("--resume", type=Path, help="a checkpointed run's folder: profile its next steps instead")
    ap.add_argument("--steps", type=int, default=3, help="steps of the resumed run profiled")
    args = ap.parse_args()
    PETSc.Log.begin()
    lines = [f"# Newton-iteration profile ({date.today()}, {platform.node()}, {MPI.COMM_WORLD.size} rank(s))", "",
             "| model | variant | DOFs | steps | Newton (kept + cut back) | Krylov | factorisations | wall (s) | "
             "s / Newton | " + " | ".join(EVENTS) + " | rest | peak (last, resumed) force (mN) |",
             "|" + "---|" * (11 + len(EVENTS))]
    if args.resume is not None:
        label = f"{args.resume.name}, resumed for {args.steps} steps"
        runs = [(label, name, lambda o=options: profile_resumed(args.resume, args.steps, o))
                for name, options in STORAGE.items()]
    else:
        runs = [(model, name, lambda m=model, v=name: profile(SCENES[m][0], args.depth or SCENES[m][1],
                                                              [*SCENES[m][2], *VARIANTS[v], *args.set]))
                for model in args.model or list(SCENES) for name in args.variant or list(VARIANTS)]
    for model, name, measure in runs:
        p = measure()
        n = max(p["newton"] + p["failed"], 1)  # every iteration made, those of the attempts cut back too
        cols = " | ".join(f"{p['split'][k] / n:.3f}" for k in [*EVENTS, "rest"])
        lines.append(f"| {model} | {name} | {p['dofs']} | {p['steps']} | {p['newton']} + {p['failed']} | "
                     f"{p['krylov']} | {p['factorisations']} | {p['wall']:.1f} | {p['wall'] / n:.3f} | "
                     f"{cols} | {1e3 * p['force']:.4f} |")
        if MPI.COMM_WORLD.rank == 0:
            print(lines[-1], flush=True)
    if MPI.COMM_WORLD.rank == 0:
        out = Path("benchmarks/output")
        out.mkdir(parents=True, exist_ok=True)
        (out / "profile.md").write_text("\n".join(lines) + "\n\nColumns after 'wall': seconds per Newton iteration.\n")
        print("\n".join(lines))


if __name__ == "__main__":
    main()
