"""Deep-insertion cost benchmark (not a test): the deep demos to 680 um of travel (past the needle's 600 um length,
so the patch backing meets the skin) on two meshes at the path, the coarser one's events against the finer's.

    env/run python3 benchmarks/deep.py [plane-strain|axisymmetric] [--h MM MM ...] [--set KEY=VALUE ...] [--name NAME]
                                       [--keep DIR]

``plane-strain`` (the default): demos/deep_insertion_plane_strain.toml (a blade of the paper's needle profile into the
forearm skin, consumed strip, friction 0.3) at h = 12 and 8 um. ``axisymmetric``: demos/deep_insertion.toml (the
consumed core) at h = 16 and 8 um; the 8 um run takes the better part of an hour. ``--set`` overrides the scene
(as ``skinfem run --set``; e.g. ``cohesive.core_criterion="nonlocal"``), ``--name`` names the output
(deep_<model>_<name>.md), ``--keep`` writes each run's history and events into a folder of its own.

Prints and writes benchmarks/output/deep_<model>.md: per mesh the DOFs, wall time, steps, Newton iterations (kept +
in attempts cut back), cut-backs, the insertion force and its travel, the force's means over 200-350 and 400-600 um
of travel (the force is a sawtooth: in plane strain two meshes may follow two branches of the stroke, 40-55 % apart
over 200-350 um, docs/findings/deep.md), the frictional work per unit travel over 400-600 um (as a force; above the
friction part of the needle force where the skin slides on the needle faster than the needle moves, as when the
tented skin springs back at a burst of cutting) and the mean surface dimple (the tenting) there, the cut on the
path at 500 um of travel, the force and its friction part there, the travel at which the backing meets the skin
and the force then, the energy residual at 590 um (before the backing) as a share of the work; then each of the
coarser meshes' events against the finest mesh's. Forces in mN (per mm of blade in plane strain), lengths in um.
"""

from __future__ import annotations

import argparse
import platform
from datetime import date
from pathlib import Path

import numpy as np

from skinfem.report import markdown_table
from skinfem.scene import load_scene
from skinfem.simulation import run_or_stop

DEMOS = Path(__file__).resolve().parent.parent / "demos"
SCENES = {"plane-strain": (DEMOS / "deep_insertion_plane_strain.toml", (0.012, 0.008)),
          "axisymmetric": (DEMOS / "deep_insertion.toml", (0.016, 0.008))}
COMMON = ["output.render=false", "output.xdmf=false", "output.plots=false"]
#: The quantities compared between meshes (mesh-objective to the deep-insertion issue's 5 % or not).
COMPARED = ("insertion_force_mN", "insertion_travel_um", "mean_force_200_350_mN", "mean_force_400_600_mN",
            "friction_work_400_600_mN", "mean_dimple_400_600_um", "cut_500_um", "backing_travel_um", "backing_force_mN")


def _at(rows: list[dict], key: str, travel: float) -> float:
    t = np.array([r["needle_travel_mm"] for r in rows])
    return float(np.interp(travel, t, [r[key] for r in rows])) if rows and t[-1] >= travel else float("nan")


def _mean(rows: list[dict], key: str, a: float, b: float) -> float:
    """The mean of ``key`` over the travel window [a, b] (mm), the history linearly interpolated: a force that is a
    sawtooth (each eroded row a drop) compares between meshes by its mean, not by its value at one travel."""
    t = np.array([r["needle_travel_mm"] for r in rows])
    if not rows or t[-1] < b:
        return float("nan")
    s = np.linspace(a, b, 2001)
    return float(np.interp(s, t, [r[key] for r in rows]).mean())


def _rate(rows: list[dict], key: str, a: float, b: float) -> float:
    """The growth of the energy ``key`` (mJ) per mm of travel over [a, b] (mm): N, the mean force it takes up."""
    return (_at(rows, key, b) - _at(rows, key, a)) / (b - a)


def one(path: Path, h: float, overrides: list[str], keep: Path | None = None) -> dict:
    """One run of the scene at ``path`` with ``h`` (mm) at the path and ``overrides``: its cost and events;
    ``keep``: a folder to write the run into (its history, events and summary), None to compute only."""
    scene = load_scene(path, [*COMMON, *overrides, f"mesh.size_path_mm={h}"])
    r, status = run_or_stop(scene, keep, log=lambda m: None)
    ev, rows, nan = r.events_by_name, r.rows, float("nan")
    ins, back = ev.get("insertion_force"), ev.get("backing_contact")
    work = _at(rows, "external_work_mJ", 0.59)
    row = dict(h_um=h * 1e3, dofs=r.dofs, wall_min=r.wall / 60.0, steps=r.steps,
               newton=f"{r.newton} + {sum(int(x['failed_newton_iterations']) for x in rows)}", cutbacks=r.cutbacks,
               insertion_force_mN=1e3 * ins.reaction_force_N if ins else nan,
               insertion_travel_um=1e3 * ins.needle_travel_mm if ins else nan,
               mean_force_200_350_mN=1e3 * _mean(rows, "reaction_force_N", 0.2, 0.35),
               mean_force_400_600_mN=1e3 * _mean(rows, "reaction_force_N", 0.4, 0.6),
               friction_work_400_600_mN=1e3 * _rate(rows, "friction_dissipation_mJ", 0.4, 0.6),
               mean_dimple_400_600_um=1e3 * _mean(rows, "surface_dimple_mm", 0.4, 0.6),
               cut_500_um=1e3 * _at(rows, "crack_through_mm", 0.5),
               force_500_mN=1e3 * _at(rows, "reaction_force_N", 0.5),
               friction_500_mN=1e3 * _at(rows, "friction_force_N", 0.5),
               backing_travel_um=1e3 * back.needle_travel_mm if back else nan,
               backing_force_mN=1e3 * back.reaction_force_N if back else nan,
               residual_590=_at(rows, "energy_residual_mJ", 0.59) / work if work else nan, status=status or "done")
    print(row, flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description="the deep demos to 680 um on two meshes at the path")
    ap.add_argument("model", nargs="?", default="plane-strain", choices=sorted(SCENES))
    ap.add_argument("--h", nargs="+", type=float, metavar="MM", help="the path meshes (mm)")
    ap.add_argument("--set", nargs="+", action="extend", default=[], metavar="KEY=VALUE", dest="overrides",
                    help="scene overrides, as skinfem run --set")
    ap.add_argument("--name", help="names the output: deep_<model>_<name>.md")
    ap.add_argument("--keep", type=Path, metavar="DIR",
                    help="write each run into DIR/h<um>um (new or empty folders): its history and events")
    args = ap.parse_args()
    model, overrides = args.model, args.overrides
    path, meshes = SCENES[model]
    if args.h:
        meshes = tuple(args.h)
    name = f"{model}_{args.name}" if args.name else model
    folders = {h: args.keep / f"h{h * 1e3:g}um" for h in meshes} if args.keep else {}
    for folder in folders.values():
        if folder.exists() and any(folder.iterdir()):
            ap.error(f"--keep {args.keep}: {folder} already holds files (a run folder must be new or empty)")
    rows = [one(path, h, overrides, folders.get(h)) for h in sorted(meshes, reverse=True)]
    ref = rows[-1]
    text = [f"Deep insertion, {model} ({path.name}{', ' + ', '.join(overrides) if overrides else ''}), "
            f"{date.today()}, {platform.node()} ({platform.machine()}, 1 rank), to 680 um of travel; forces in mN"
            + (" per mm of blade" if model == "plane-strain" else ""), "", markdown_table(rows)]
    if len(rows) > 1:
        errors = [dict(h_um=r["h_um"], **{k: f"{100 * (r[k] / ref[k] - 1):+.1f} %" for k in COMPARED})
                  for r in rows[:-1]]
        text += ["", f"Against h = {ref['h_um']:g} um:", "", markdown_table(errors)]
    out = Path(__file__).resolve().parent / "output"
    out.mkdir(exist_ok=True)
    (out / f"deep_{name}.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
