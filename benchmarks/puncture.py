"""Puncture benchmark (not a test): the plane-strain puncture scene (demos/puncture_plane_strain.toml) through the
epidermis, at three meshes, and the sensitivity to the cohesive law's initial stiffness K (a numerical parameter)
and to the viscous regularisation of its softening (off by default).

Prints and writes benchmarks/output/puncture.md: per run DOFs, wall time, steps, Newton iterations, cutbacks, peak
force (N per mm of blade), travel at epidermis puncture, and their errors against the finest mesh.

    env/run python3 benchmarks/puncture.py [mesh|stiffness|viscosity|all|axisymmetric|strip|quarter]

``axisymmetric`` (not in ``all``): the axisymmetric consumed core (demos/puncture_axisymmetric.toml, whole needle) at
h = 10, 8 and 6 um to 120 um of travel, past the hole through the epidermis, for both core criteria (local, the default,
and Griffith); errors against the finest mesh of each.

``strip`` (not in ``all``): the 3D quarter model (demos/puncture_quarter.toml, h = 12 um, quasi-static to 93.6 um of
travel, just before the snap) for cohesive radii 25 um (the paper's), 100 um and the whole plane, and the 100 um strip
with a 6 um tip zone (the mesh check); forces for the whole needle.

``quarter`` (not in ``all``): the 3D quarter model as the demo runs it (hybrid, the epidermis snap crossed by dynamic
relaxation), through the snap to 100 um of travel, at h = 20, 15, 12 and 10 um (``mesh.refine`` 0.6, 0.8, 1,
1.2); peak force and the travel at the first force drop (the 3D puncture), errors against h = 10 um.
"""

from __future__ import annotations

import platform
import sys
from datetime import date
from pathlib import Path

from skinfem import physics
from skinfem.events import force_at_depth
from skinfem.scene import load_scene
from skinfem.simulation import run_or_stop

SCENE = Path(__file__).resolve().parent.parent / "demos" / "puncture_plane_strain.toml"
COMMON = ["output.render=false", "output.xdmf=false", "output.plots=false", "motion.final_depth_mm=0.17"]
#: the plane-strain demo as its published tables ran it (since 2026-12-25 the demo takes the hybrid analysis)
DYNAMIC = ['solver.analysis="dynamic"', 'solver.cutback="halving"']


def one(label: str, extra: list[str]) -> dict:
    scene = load_scene(SCENE, COMMON + DYNAMIC + extra)
    r, status = run_or_stop(scene, log=lambda m: None)
    ev = r.events_by_name
    peak, punct = ev.get("insertion_force"), ev.get("epidermis_puncture")
    row = dict(run=label, h_um=scene.mesh.h_path * 1e3, K_N_per_mm3=physics.cohesive_law(scene).K, dofs=r.dofs,
               wall_s=r.wall, steps=r.steps, newton=r.newton, cutbacks=r.cutbacks,
               peak_force_N_per_mm=peak.reaction_force_N if peak else float("nan"),
               peak_depth_um=peak.needle_depth_mm * 1e3 if peak else float("nan"),
               puncture_depth_um=punct.needle_depth_mm * 1e3 if punct else float("nan"),
               force_after_N_per_mm=r.rows[-1]["reaction_force_N"] if r.rows else float("nan"),
               dissipation_mJ_per_mm=r.rows[-1]["cohesive_dissipation_mJ"] if r.rows else float("nan"),
               status=status)
    print(row, flush=True)
    return row


def one3d(label: str, extra: list[str]) -> dict:
    scene = load_scene(SCENE.parent / "puncture_quarter.toml", COMMON + [
        "mesh.size_path_mm=0.012", "motion.final_time_s=0.31", 'solver.analysis="quasi-static"', *extra])
    r, status = run_or_stop(scene, log=lambda m: None)
    ev = r.events_by_name
    edge = ev.get("crack_at_cohesive_edge")
    row = dict(run=label, dofs=r.dofs, wall_s=r.wall, steps=r.steps, newton=r.newton, cutbacks=r.cutbacks,
               force_90um_mN=1e3 * (force_at_depth(r.rows, 0.09) or float("nan")),
               force_end_mN=1e3 * r.rows[-1]["reaction_force_N"],
               travel_end_um=1e3 * r.rows[-1]["needle_travel_mm"],
               reach_um=1e3 * r.rows[-1]["crack_damaged_radius_mm"],
               edge_at_um=1e3 * edge.needle_travel_mm if edge else float("nan"), status=status)
    print(row, flush=True)
    return row


def one_quarter(label: str, extra: list[str]) -> dict:
    scene = load_scene(SCENE.parent / "puncture_quarter.toml", COMMON + ["motion.final_depth_mm=0.1", *extra])
    r, status = run_or_stop(scene, log=lambda m: None)
    ev = r.events_by_name
    peak, drop = ev.get("peak_force"), ev.get("first_force_drop")
    nan = float("nan")
    last = r.rows[-1] if r.rows else {}
    row = dict(run=label, h_um=scene.mesh.h_path * 1e3, dofs=r.dofs, wall_s=r.wall, steps=r.steps, newton=r.newton,
               krylov=r.krylov, cutbacks=r.cutbacks, peak_force_mN=1e3 * peak.reaction_force_N if peak else nan,
               peak_travel_um=1e3 * peak.needle_travel_mm if peak else nan,
               first_drop_travel_um=1e3 * drop.needle_travel_mm if drop else nan,
               force_100um_mN=1e3 * last.get("reaction_force_N", nan),
               relaxed_share=last.get("energy_residual_mJ", nan) / last.get("external_work_mJ", nan), status=status)
    print(row, flush=True)
    return row


def one_axi(label: str, extra: list[str]) -> dict:
    scene = load_scene(SCENE.parent / "puncture_axisymmetric.toml", COMMON + ["motion.final_depth_mm=0.12", *extra])
    r, status = run_or_stop(scene, log=lambda m: None)
    ev = r.events_by_name
    peak, punct, drop = ev.get("insertion_force"), ev.get("epidermis_puncture"), ev.get("first_force_drop")
    nan = float("nan")
    row = dict(run=label, criterion=scene.cohesive.core_criterion, h_um=scene.mesh.h_path * 1e3, dofs=r.dofs,
               wall_s=r.wall, steps=r.steps, newton=r.newton, krylov=r.krylov, cutbacks=r.cutbacks,
               insertion_force_mN=1e3 * peak.reaction_force_N if peak else nan,
               insertion_travel_um=1e3 * peak.needle_travel_mm if peak else nan,
               first_drop_travel_um=1e3 * drop.needle_travel_mm if drop else nan,
               puncture_travel_um=1e3 * punct.needle_travel_mm if punct else nan,
               force_120um_mN=1e3 * (force_at_depth(r.rows, 0.12) or nan),
               eroded_energy_uJ=1e3 * r.rows[-1]["eroded_energy_mJ"] if r.rows else nan, status=status)
    print(row, flush=True)
    return row


def table(rows: list[dict], ref: dict, key: str = "peak_force_N_per_mm", second: str | None = "puncture_depth_um"
          ) -> str:
    compared = [k for k in (key, second) if k]
    keys = list(rows[0]) + [f"{k} vs ref" for k in compared]
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        r = dict(r)
        for k in compared:
            r[f"{k} vs ref"] = f"{100 * (r[k] / ref[k] - 1):+.2f} %"
        out.append("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values()) + " |")
    return "\n".join(out)


def main() -> None:
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    text = [f"Puncture benchmark, {date.today()}, {platform.node()} ({platform.machine()}, 1 rank), plane strain, "
            "P2, generalized-alpha (rho_inf 0.5), 0.36 mm/s; forces per mm of blade"]
    if what in ("mesh", "all"):
        rows = [one(f"h {h * 1e3:g} um", [f"mesh.size_path_mm={h}"]) for h in (0.008, 0.0057, 0.004)]
        text += ["", "Mesh (reference: the finest)", "", table(rows, rows[-1])]
    if what in ("stiffness", "all"):
        base = physics.cohesive_law(load_scene(SCENE, COMMON + ["mesh.size_path_mm=0.008"])).K
        rows = [one(f"K x {f:g}", ["mesh.size_path_mm=0.008", f"cohesive.stiffness_N_per_mm3={base * f}"])
                for f in (1.0, 0.1, 10.0)]
        rows.append(one("paper as printed (delta0 0.091 mm: K 8.06)", [
            "mesh.size_path_mm=0.008", f"cohesive.stiffness_N_per_mm3={0.7333 / 0.091}"]))
        text += ["", "Initial stiffness K of the cohesive law (h = 8 um; reference: the default K)", "",
                 table(rows, rows[0])]
    if what in ("viscosity", "all"):
        rows = [one(f"eta {eta:g} s", ["mesh.size_path_mm=0.008", f"cohesive.viscosity_s={eta}"])
                for eta in (0.0, 1e-4, 1e-3, 1e-2)]
        text += ["", "Viscous regularisation eta of the softening (h = 8 um; reference: none)", "",
                 table(rows, rows[0])]
    if what == "axisymmetric":
        text = [f"Axisymmetric puncture benchmark, {date.today()}, {platform.node()} ({platform.machine()}, 1 rank), "
                "consumed core, P2, hybrid + dynamic relaxation, 0.36 mm/s, to 120 um of travel; forces for the "
                "whole needle"]
        for criterion in ("griffith", "local"):
            rows = [one_axi(f"h {h * 1e3:g} um", [f"mesh.size_path_mm={h}", f'cohesive.core_criterion="{criterion}"'])
                    for h in (0.01, 0.008, 0.006)]
            text += ["", f"Core criterion {criterion!r} (reference: the finest mesh)", "",
                     table(rows, rows[-1], "insertion_force_mN", "puncture_travel_um")]
    if what == "strip":
        rows = [one3d(f"radius {rc * 1e3:g} um", [f"cohesive.radius_mm={rc}"]) for rc in (0.025, 0.1, 0.3)]
        rows.append(one3d("radius 100 um, tip zone 6 um", ["cohesive.radius_mm=0.1", "mesh.size_tip_mm=0.006"]))
        text = [f"3D crack strip benchmark, {date.today()}, {platform.node()} ({platform.machine()}, 1 rank), quarter "
                "model, P2, quasi-static, h = 12 um, to 93.6 um of travel; forces for the whole needle", "",
                "Cohesive radius (reference: the whole plane) and the mesh check", "",
                table(rows, rows[2], "force_end_mN", "force_90um_mN")]
    if what == "quarter":
        rows = [one_quarter(f"h {12 / f:g} um", [f"mesh.refine={f}"]) for f in (0.6, 0.8, 1.0, 1.2)]
        text = [f"3D puncture benchmark, {date.today()}, {platform.node()} ({platform.machine()}, 1 rank), quarter "
                "model (demos/puncture_quarter.toml), P2, hybrid + dynamic relaxation, 0.36 mm/s, to 100 um of "
                "travel; forces for the whole needle; relaxed_share = energy residual / work at the end (the snap's "
                "kinetic energy, removed)", "", "Mesh (reference: the finest)", "",
                table(rows, rows[-1], "peak_force_mN", "first_drop_travel_um")]
    out = Path(__file__).resolve().parent / "output"
    out.mkdir(exist_ok=True)
    (out / f"puncture_{what}.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
