"""Command line: ``skinfem validate SCENE``, ``skinfem run SCENE --out DIR [--set section.key=value ...]`` and
``skinfem study NAME SCENE --out DIR`` (see :mod:`skinfem.studies`).

Exit status: 0 done, 1 the run stopped (its outputs up to there are readable), 2 the input was refused (nothing was
built), 3 an internal error (set SKINFEM_DEBUG=1 for the traceback). With several MPI ranks an error on one rank
ends them all."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="skinfem", description="Microneedle insertion into layered skin (FEniCSx).")
    sub = p.add_subparsers(dest="command", required=True)
    for name, text in (("validate", "check a scene file and print the resolved scene and its estimated cost"),
                       ("run", "run a scene and write history.csv, fields.xdmf and plots"),
                       ("study", "run a study of a scene (see skinfem.studies), the paper beside ours"),
                       ("sweep", "run a scene over the product of a grid of values (see skinfem.sweep)")):
        s = sub.add_parser(name, help=text)
        if name == "study":
            from .studies import STUDIES

            s.add_argument("study", choices=sorted(STUDIES))
        s.add_argument("scene", nargs="?", help="scene TOML file (omit for the paper's default scene)")
        s.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a scene field (TOML value), e.g. --set needle.tip_radius_mm=0.01")
        s.add_argument("--force", action="store_true",
                       help="run a scene whose estimated cost (cells, DOFs, memory, output) exceeds the budget")
        if name in ("run", "study"):
            s.add_argument("--quiet", action="store_true", help="no progress line or step lines")
        if name == "run":
            s.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint (its "
                           "scene.toml, on any number of ranks); no SCENE, --set or --out")
        if name == "sweep":
            s.add_argument("--grid", action="append", required=True, metavar="SECTION.KEY=[V1, V2, ...]",
                           help="a field and its values (TOML list); several --grid make their product")
            s.add_argument("--jobs", type=int, default=1, help="points run at once (processes)")
            s.add_argument("--ranks", type=int, default=1, help="MPI ranks of each point")
            s.add_argument("--out", required=True, help="output folder; a rerun skips the points that finished")
        if name in ("run", "study"):
            s.add_argument("--out", required=name == "study", help="output folder (new or empty, unless --overwrite)")
            s.add_argument("--overwrite", action="store_true", help="empty an output folder that holds files")
        else:
            s.add_argument("--quiet", action="store_true", help="print nothing when the scene is valid")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _main(args)
    except Exception as err:  # no traceback reaches a user; every rank ends
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
        if os.environ.get("SKINFEM_DEBUG"):
            raise
        print(f"skinfem: internal error on rank {comm.rank}: {type(err).__name__}: {err} (set SKINFEM_DEBUG=1 for "
              "the traceback, and please report it)", file=sys.stderr, flush=True)
        if comm.size > 1:
            comm.Abort(3)
        return 3


def _main(args) -> int:
    from .output import OutputError
    from .preflight import preflight
    from .scene import SceneError, load_run_scene, load_scene

    resume = getattr(args, "resume", None)
    try:
        if resume is not None:
            if args.scene or args.overrides or args.out:
                raise SceneError(f"--resume {resume} continues that run with its own scene.toml: give no SCENE, "
                                 "--set or --out")
            scene_file = Path(resume) / "scene.toml"
            if not scene_file.is_file():
                raise SceneError(f"--resume {resume}: no scene.toml there (not a skinfem run's folder)")
            args.out = resume
            scene = load_run_scene(scene_file)
        else:
            if args.command == "run" and not args.out:
                raise SceneError("run needs --out DIR (or --resume DIR)")
            scene = load_scene(args.scene, args.overrides)
        estimate = preflight(scene, force=args.force)
    except SceneError as err:
        print(f"skinfem: {err}", file=sys.stderr)
        return 2
    if args.command == "validate":
        from .preflight import warnings

        for note in warnings(scene):
            print(f"skinfem: warning: {note}", file=sys.stderr)
        if not args.quiet:
            print(scene.to_toml(), end="")
            print(f"# estimated cost: {estimate.describe()}")
        return 0

    try:
        if args.command == "sweep":
            from . import sweep

            if args.jobs < 1 or args.ranks < 1:
                print(f"skinfem: --jobs {args.jobs} and --ranks {args.ranks} must be >= 1", file=sys.stderr)
                return 2
            try:
                table = sweep.run(args.scene, args.overrides, args.grid, Path(args.out), args.jobs, args.ranks)
            except SceneError as err:
                print(f"skinfem: {err}", file=sys.stderr)
                return 2
            failed = [row["point"] for row in table if not str(row["status"]).startswith(("completed", "finished"))]
            print(f"skinfem sweep: {len(table)} points, {len(failed)} not completed; table in {args.out}/sweep.md")
            return 1 if failed else 0
        if args.command == "study":
            from .studies import STUDIES

            STUDIES[args.study](args.scene, args.overrides, Path(args.out), overwrite=args.overwrite, quiet=args.quiet)
            return 0
        from .checkpoint import CheckpointError
        from .simulation import RunError, run

        try:
            run(scene, args.out, overwrite=args.overwrite, force=args.force, resume=resume is not None,
                quiet=args.quiet)
        except RunError as err:
            print(f"skinfem: {err}", file=sys.stderr)
            return 1
        except CheckpointError as err:
            print(f"skinfem: {err}", file=sys.stderr)
            return 2
    except (OutputError, SceneError) as err:  # SceneError: a study's variant over the budget (run's preflight)
        print(f"skinfem: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
