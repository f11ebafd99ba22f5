"""Indentation benchmark (not a test): the paper's scene, axisymmetric and 3D quarter, three mesh levels each.

Prints, per level: DOFs, wall time, steps, Newton and Krylov iterations per step, the peak force and its error
against the finest level (and, for three levels, against the Richardson extrapolate). Writes a markdown table to
benchmarks/output/indentation.md.

    env/run python3 benchmarks/indentation.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from datetime import date
from pathlib import Path

from mpi4py import MPI

from skinfem.scene import load_scene
from skinfem.simulation import run

COMMON = ["output.render=false", "output.xdmf=false", "output.plots=false"]


def study(model: str, depth_mm: float, refines: list[float], extra: list[str]) -> list[dict]:
    rows = []
    for ref in refines:
        scene = load_scene(None, [f'skin.model="{model}"', f"motion.final_depth_mm={depth_mm}",
                                  f"mesh.refine={ref}", *COMMON, *extra])
        t0 = time.perf_counter()
        r = run(scene, None, log=lambda m: None)
        wall = time.perf_counter() - t0
        rows.append(dict(model=model, depth_um=depth_mm * 1e3, refine=ref, h_um=scene.mesh.h_path * 1e3,
                         dofs=r.dofs, wall_s=wall, steps=r.steps, newton_per_step=r.newton / r.steps,
                         krylov_per_step=r.krylov / r.steps, cutbacks=r.cutbacks,
                         peak_force_N=max(x["reaction_force_N"] for x in r.rows)))
        if MPI.COMM_WORLD.rank == 0:
            print(rows[-1], flush=True)
    f = [x["peak_force_N"] for x in rows]
    extrap = None
    if len(f) == 3 and (f[1] - f[0]) * (f[2] - f[1]) > 0 and abs(f[1] - f[0]) > abs(f[2] - f[1]):
        r = refines[1] / refines[0]
        p = max(0.5, min(6.0, math.log(abs((f[1] - f[0]) / (f[2] - f[1]))) / math.log(r)))
        extrap = f[2] + (f[2] - f[1]) / (r**p - 1)
    for x in rows:
        x["err_vs_finest"] = x["peak_force_N"] / f[-1] - 1
        x["err_vs_extrap"] = (x["peak_force_N"] / extrap - 1) if extrap else float("nan")
    return rows


def _percent(x: float) -> str:
    return "—" if math.isnan(x) else f"{x * 100:+.2f} %"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller levels (a few minutes)")
    args = ap.parse_args()
    rows = []
    if args.quick:
        rows += study("axisymmetric", 0.1, [0.5, 1.0, 2.0], [])
        rows += study("quarter", 0.02, [0.4, 0.6, 0.8], ["mesh.fine_radius_mm=0.04"])
    else:
        rows += study("axisymmetric", 0.1, [1.0, 2.0, 4.0], [])
        rows += study("quarter", 0.02, [0.5, 0.7071, 1.0], ["mesh.fine_radius_mm=0.04"])
    # the independent reference for 3D: the finest axisymmetric level, run to the same depth
    axi_refine = [x for x in rows if x["model"] == "axisymmetric"][-1]["refine"]
    reference = {}
    for x in rows:
        depth = x["depth_um"] * 1e-3
        if depth not in reference:
            reference[depth] = study("axisymmetric", depth, [axi_refine], [])[0]["peak_force_N"]
        x["vs_axi"] = x["peak_force_N"] / reference[depth] - 1
    if MPI.COMM_WORLD.rank != 0:
        return
    head = ("| model | depth (um) | h at path (um) | DOFs | wall (s) | steps | Newton/step | Krylov/step | "
            "peak force (mN) | vs finest | vs extrapolated | vs finest axisymmetric at that depth |")
    lines = [f"Indentation benchmark, {date.today()}, {platform.node()} ({platform.machine()}, "
             f"{MPI.COMM_WORLD.size} rank(s)), skinfem defaults (P2, MUMPS Cholesky)", "", head,
             "|" + "---|" * 12]
    for x in rows:
        lines.append(f"| {x['model']} | {x['depth_um']:.0f} | {x['h_um']:.2f} | {x['dofs']} | {x['wall_s']:.1f} | "
                     f"{x['steps']} | {x['newton_per_step']:.1f} | {x['krylov_per_step']:.1f} | "
                     f"{x['peak_force_N'] * 1e3:.4f} | {x['err_vs_finest'] * 100:+.2f} % | "
                     f"{_percent(x['err_vs_extrap'])} | {x['vs_axi'] * 100:+.2f} % |")
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(__file__).resolve().parent / "output"
    out.mkdir(exist_ok=True)
    (out / "indentation.md").write_text(text)


if __name__ == "__main__":
    main()
