"""Studies: families of runs with the reference paper's numbers beside ours, one command each.

``skinfem study NAME SCENE --out DIR`` runs the scene with each variant of the study and writes
``NAME.csv`` (one row per variant: ours and, where it has one, the paper's value), ``NAME.md`` (the same as a
markdown table) and the variants' run folders. A variant that stops early is reported with the depth it reached
and the reason, never dropped. Every row also says where its stroke ended, for studies run to depth: the travel at
which the patch's backing met the skin, and at the last row the force, friction's part of it, the cut's depth and
the share of the needle's length below the deformed surface.

- ``tip-radius``: the paper's Table 4 (tip radius 5, 10, 20, 22 um at base radius 100 um; max reaction force and
  max skin stress);
- ``tip-shape``: rounded cone against flat-tipped frustum at each Table 4 radius (the paper's "tip radius" is
  ambiguous);
- ``depth-time``: one run, tip depth and crack extent against time (the paper's Fig. 5: epidermis passed at
  about 0.5 s, dermis bottom at about 2.5 s at 0.36 mm/s).
- ``speed``: the paper's Table 3 speeds (0.01 ... 1 mm/s, ramped in the scene's ramp time) to the scene's final
  depth, three ways: elastic skin with the analysis chosen automatically (quasi-static at these speeds), elastic
  skin with implicit dynamics (inertia), and viscoelastic skin quasi-statically (viscosity); a scene that names its
  analysis (the deep scenes: dynamics crosses their erosion snaps) two ways, elastic and viscoelastic, with it. The
  paper's simulated time and the travel it implies beside each speed; ``vs_elastic``: the force at one depth against
  the same speed's elastic run (the quasi-static one when the analysis is automatic). Also ``speed.png`` (force at
  one depth against speed), ``speed_force_time.png`` and ``speed_force_depth.png`` (the runs' force histories).
- ``depth-speed``: the depth reached in 2.5 s at each Table 3 speed (the paper's Fig. 6), with the crack extent.
- ``impact``: a needle of 1 mg (the paper's) and a 100 mg patch-like mass fired at 1, 2, 5, 10, 20 m/s into the
  scene's skin: deepest point, peak force, how the run ended, energy given to the skin. Also ``impact.png``.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path

from mpi4py import MPI

from .events import force_at_depth
from .report import figure, markdown_table
from .scene import Scene, SceneError, load_scene

TABLE4 = {5: (0.06, 75.0), 10: (0.27, 74.0), 20: (1.22, 73.3), 22: (1.77, 73.3)}  # um: (N, MPa), paper Table 4


def _summarise(label: str, scene, result, error: str = "") -> dict:
    rows = result.rows
    ev = result.events_by_name
    vm = [max(r[k] for r in rows) for k in rows[0] if k.startswith("max_von_mises")] if rows else []
    peak, punct, ins = ev.get("peak_force"), ev.get("epidermis_puncture"), ev.get("insertion_force")
    balanced = ev.get("balanced_insertion_force", ins)  # the insertion force where its row is balanced
    deepest = ev.get("deepest")
    return dict(variant=label, model=scene.skin.model, force_unit="N/mm" if scene.skin.model == "plane-strain" else "N",
                peak_force=peak.reaction_force_N if peak else "", peak_depth_mm=peak.needle_depth_mm if peak else "",
                puncture_depth_mm=punct.needle_depth_mm if punct else "", puncture_time_s=punct.time_s if punct else "",
                insertion_force=ins.reaction_force_N if ins else "",
                insertion_depth_mm=ins.needle_depth_mm if ins else "",
                insertion_force_balanced=balanced.reaction_force_N if balanced else "",
                deepest_mm=deepest.needle_depth_mm if deepest else "", max_von_mises_MPa=max(vm) if vm else "",
                **_stroke(scene, rows, ev.get("backing_contact")),
                dofs=result.dofs, steps=result.steps, newton=result.newton, cutbacks=result.cutbacks,
                wall_s=result.wall, status=error or "completed")


def _stroke(scene, rows: list[dict], backing) -> dict:
    """Where a deep stroke ended: the travel at which the patch's backing met the skin, and at the last row the
    needle force (and friction's part of it), the crack or hole's depth below the original surface, and the share of
    the needle's length below the deformed surface (the summary's ``inserted_fraction`` is the cut's share)."""
    if not rows:
        return {}
    last = rows[-1]
    return dict(backing_travel_mm=backing.needle_travel_mm if backing else "",
                end_travel_mm=last["needle_travel_mm"], end_force=last["reaction_force_N"],
                end_friction_force=last["friction_force_N"], end_cut_mm=last["crack_through_mm"],
                end_tip_below_surface_fraction=last["tip_below_deformed_surface_mm"] / scene.needle.length_mm)


def _run_variants(name: str, variants: list[tuple[str, list[str], dict]], scene_path, overrides, out: Path,
                  overwrite: bool = False, quiet: bool = False):
    """Run each (label, overrides, paper values) variant; write the table as it grows. Returns (table, results).
    A variant whose scene does not validate (e.g. a mesh too coarse for a smaller tip) is a row saying why, with
    an empty result; the others still run."""
    from .output import prepare
    from .simulation import RunResult, run_or_stop

    prepare(out, MPI.COMM_WORLD, overwrite)  # refused if it holds files, before anything runs
    scenes: dict[str, Scene | str] = {}
    for label, extra, _ in variants:  # every variant validated before any is run
        try:
            scenes[label] = load_scene(scene_path, list(overrides) + extra)
        except SceneError as err:
            scenes[label] = f"not run: {err}"
            _say(f"skinfem study {name}: {label}: {scenes[label]}")
    table, results = [], []
    for label, extra, paper in variants:
        scene = scenes[label]
        if isinstance(scene, str):
            table.append(dict(variant=label, status=scene, **paper))
            results.append(RunResult(rows=[], dofs=0, steps=0, newton=0, krylov=0, cutbacks=0, wall=0.0, out=None))
            _write(name, table, out)
            continue
        result, status = run_or_stop(scene, out / label, quiet=quiet)
        if status != "completed":
            _say(f"skinfem study {name}: {label}: {status}")
        row = _summarise(label, scene, result, "" if status == "completed" else status)
        row.update(paper)
        table.append(row)
        results.append(result)
        _write(name, table, out)
    return table, results


def _say(msg: str) -> None:
    if MPI.COMM_WORLD.rank == 0:
        print(msg, flush=True)


def _write(name: str, table: list[dict], out: Path) -> None:
    if MPI.COMM_WORLD.rank != 0:
        return
    keys = list(dict.fromkeys(k for row in table for k in row))
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(table)
    (out / f"{name}.md").write_text(markdown_table(table) + "\n")


def tip_radius(scene_path, overrides, out: Path, shapes: tuple[str, ...] | None = None,
               overwrite: bool = False, quiet: bool = False) -> list[dict]:
    """Table 4's tip radii with the scene's needle shape, or with each of ``shapes``."""
    variants = []
    for shape in shapes or (load_scene(scene_path, overrides).needle.shape,):
        for r_um, (force, stress) in TABLE4.items():
            extra = [f"needle.tip_radius_mm={r_um * 1e-3}"] + ([f"needle.shape={shape}"] if shapes else [])
            variants.append((f"{shape}-{r_um}um", extra, dict(paper_max_force_N=force, paper_max_stress_MPa=stress)))
    name = "tip_shape" if shapes else "tip_radius"
    return _run_variants(name, variants, scene_path, overrides, out, overwrite, quiet)[0]


def depth_time(scene_path, overrides, out: Path, overwrite: bool = False, quiet: bool = False) -> list[dict]:
    """One run; also ``depth_time.png``: tip depth and crack extent against time, the paper's Fig. 5 times marked."""
    from .output import depth_time_plot

    paper = dict(paper_epidermis_passed_s=0.5, paper_dermis_bottom_s=2.5)
    table, (result,) = _run_variants("depth_time", [("run", [], paper)], scene_path, overrides, out, overwrite,
                                       quiet)
    scene = load_scene(scene_path, overrides)
    if result.rows:
        depth_time_plot(result.rows, out / "depth_time.png", scene.title, scene.skin.layers[0].thickness_mm,
                        {"paper: epidermis passed": 0.5, "paper: dermis bottom": 2.5})
    return table


TABLE3 = {0.01: 40.0, 0.04: 10.0, 0.09: 6.0, 0.16: 5.0, 0.25: 4.0, 0.36: 3.0, 1.0: 2.0}  # mm/s: s (0.016 read 0.16)
#: Prony series of the ``speed`` study's viscoelastic variant, for layers without their own: illustrative, not
#: fitted to skin data: half of the isochoric stiffness relaxes, in three decades spanning the Table 3 loading
#: times (0.1-10 s).
STUDY_PRONY = "[{g = 0.2, tau_s = 0.1}, {g = 0.2, tau_s = 1.0}, {g = 0.1, tau_s = 10.0}]"
IMPACT_SPEEDS_M_PER_S = (1.0, 2.0, 5.0, 10.0, 20.0)
IMPACT_MASSES_MG = (1.0, 100.0)


def speed(scene_path, overrides, out: Path, overwrite: bool = False, quiet: bool = False) -> list[dict]:
    base = load_scene(scene_path, overrides)
    visco = [f"skin.layers.{i}.prony={STUDY_PRONY}" for i, layer in enumerate(base.skin.layers) if not layer.prony]
    if base.motion.drive != "velocity":
        raise SceneError(f"the speed study prescribes the needle's speed: motion.drive = {base.motion.drive!r} "
                         "should be 'velocity'")
    ramp = base.motion.ramp_time_s
    ways = _speed_ways(base.solver.analysis)
    variants = []
    for v, t in TABLE3.items():
        paper = dict(speed_mm_per_s=v, paper_time_s=t, paper_travel_mm=v * (t - 0.5 * 0.1),
                     paper_max_force_N=7.0 if v == 1.0 else "")
        common = [f"motion.velocity_mm_per_s={v}", f"motion.ramp_time_s={ramp}"]
        variants += [(f"{way}-{v}", common + [f'solver.analysis="{analysis}"'] + (visco if viscous else []),
                      dict(paper, skin="viscoelastic" if viscous else "elastic"))
                     for way, analysis, viscous in ways]
    reference = ways[0][0]  # the elastic run each speed's forces are compared with
    table, results = _run_variants("speed", variants, scene_path, overrides, out, overwrite, quiet)
    # forces compared at one depth: the shallowest end of all runs (a dynamic run reports the alpha-level depth)
    d_ref = min((res.rows[-1]["needle_depth_mm"] for res in results if res.rows), default=0.0)
    ref = {}
    for row, result in zip(table, results):
        row["analysis"] = result.regime.analysis if result.regime else ""
        row["depth_at_end_mm"] = result.rows[-1]["needle_depth_mm"] if result.rows else ""
        row["reference_depth_mm"] = d_ref
        row["force_at_reference_depth"] = force_at_depth(result.rows, d_ref)
        if row["variant"].startswith(reference + "-"):
            ref[row["speed_mm_per_s"]] = row["force_at_reference_depth"]
    viscous = next(way for way, _, v in ways if v)
    slowest = next((r for r in table if r["variant"] == f"{viscous}-{min(TABLE3)}"), None)
    for row in table:
        f = row["force_at_reference_depth"]
        if ref.get(row["speed_mm_per_s"]) and f != "":
            row["vs_elastic"] = f / ref[row["speed_mm_per_s"]] - 1.0  # the same speed's first elastic way
        if slowest and row["skin"] == "viscoelastic" and slowest["force_at_reference_depth"] and f != "":
            row["vs_slowest_viscoelastic"] = f / slowest["force_at_reference_depth"] - 1.0
    _write("speed", table, out)
    per_mm = base.skin.model == "plane-strain"  # a blade's force is per mm of its width
    _speed_plot(table, ways, out / "speed.png", base.title, per_mm)
    curves = [(r["variant"], res.rows) for r, res in zip(table, results)]
    _curves_plot(curves, out / "speed_force_time.png", base.title, x="time_s", per_mm=per_mm)
    _curves_plot(curves, out / "speed_force_depth.png", base.title, per_mm=per_mm)
    return table


def _curves_plot(curves: list[tuple[str, list[dict]]], path, title, x: str = "needle_depth_mm", per_mm: bool = False):
    """Force against depth (or time) of each run, one panel per variant family."""
    families = list(dict.fromkeys(label.rsplit("-", 1)[0] for label, _ in curves))
    with figure(path, title, panels=len(families), size=(4.2 * len(families), 3.4)) as axes:
        for ax, fam in zip(axes if len(families) > 1 else [axes], families):
            for label, rows in curves:
                if label.rsplit("-", 1)[0] == fam and rows:
                    ax.plot([r[x] * (1e3 if x.endswith("_mm") else 1) for r in rows],
                            [r["reaction_force_N"] * 1e3 for r in rows], label=label.rsplit("-", 1)[1])
            ax.set_title(f"{fam}", fontsize=8)
            ax.set_xlabel("tip depth (um)" if x.endswith("_mm") else "time (s)")
            if x == "time_s":
                ax.set_xscale("log")
            ax.set_ylabel("reaction force (mN per mm of blade)" if per_mm else "reaction force (mN)")


def _speed_ways(analysis: str) -> list[tuple[str, str, bool]]:
    """The speed study's ways to run each speed: (label, solver.analysis, viscoelastic). A scene that leaves its
    analysis to the automatic choice is run elastic with it (quasi-static at these speeds), elastic with implicit
    dynamics, and viscoelastic with the automatic choice; a scene that names its analysis (a deep scene, whose
    eroded rows are snaps only dynamics crosses) is run elastic and viscoelastic with it."""
    if analysis == "auto":
        return [("elastic-auto", "auto", False), ("elastic-dynamic", "dynamic", False), ("viscoelastic", "auto", True)]
    return [(f"elastic-{analysis}", analysis, False), (f"viscoelastic-{analysis}", analysis, True)]


def _speed_plot(table, ways, path, title, per_mm: bool):
    with figure(path, title) as ax:
        names = {"elastic-auto": "elastic, quasi-static", "elastic-dynamic": "elastic, dynamic",
                 "viscoelastic": "viscoelastic (illustrative Prony)"}
        for prefix, label in ((way, names.get(way, way.replace("-", ", "))) for way, _, _ in ways):
            pts = [(r["speed_mm_per_s"], r["force_at_reference_depth"]) for r in table
                   if r["variant"].startswith(prefix + "-") and r["force_at_reference_depth"] != ""]
            if pts:
                ax.plot(*zip(*pts), "o-", label=label)
        if not per_mm:  # the paper's force is a whole needle's, not a blade's per mm
            ax.plot([1.0], [7.0], "k*", ms=10, label="paper: ~7 N at 1 mm/s")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("needle speed (mm/s)")
        unit = "N per mm of blade" if per_mm else "N"
        ax.set_ylabel(f"reaction force at {table[0]['reference_depth_mm'] * 1e3:.1f} um ({unit})")


def impact(scene_path, overrides, out: Path, overwrite: bool = False, quiet: bool = False) -> list[dict]:
    base = load_scene(scene_path, overrides)
    depth = base.motion.final_depth_mm or 0.3
    variants = []
    for m in IMPACT_MASSES_MG:
        for v_ms in IMPACT_SPEEDS_M_PER_S:
            v = v_ms * 1e3  # mm/s
            step = 2e-3 / v  # 2 um of travel a step at the impact speed
            motion = (f'motion={{drive = "impact", needle_mass_mg = {m!r}, impact_velocity_mm_per_s = {v!r}, '
                      f'final_time_s = {4.0 * depth / v!r}, final_depth_mm = {depth!r}}}')  # the scene's replaced
            variants.append((f"m{m:g}mg-v{v_ms:g}", [motion, 'solver.analysis="auto"', f"solver.dt_max_s={step}",
                                                     f"solver.dt_initial_s={step / 2}"],
                             dict(mass_mg=m, impact_velocity_m_per_s=v_ms)))
    table, results = _run_variants("impact", variants, scene_path, overrides, out, overwrite, quiet)
    for row, result in zip(table, results):
        rows = result.rows
        e0 = 0.5 * row["mass_mg"] * 1e-9 * (row["impact_velocity_m_per_s"] * 1e3) ** 2
        row["impact_energy_mJ"] = e0
        row["ended"] = result.stop_reason or row["status"]
        if rows:
            last = rows[-1]
            row["needle_velocity_at_end_mm_per_s"] = last["needle_velocity_mm_per_s"]
            row["energy_to_skin"] = 1.0 - last["needle_kinetic_energy_mJ"] / e0  # + drive work (none here)
    _write("impact", table, out)
    _impact_plot(table, out / "impact.png", base.title)
    return table


def _impact_plot(table, path, title):
    with figure(path, title, panels=2, size=(8.5, 3.4)) as (a1, a2):
        for m in IMPACT_MASSES_MG:
            rows = [r for r in table if r["mass_mg"] == m and r.get("deepest_mm", "") != ""]
            v = [r["impact_velocity_m_per_s"] for r in rows]
            a1.plot(v, [r["deepest_mm"] * 1e3 for r in rows], "o-", label=f"{m:g} mg")
            a2.plot(v, [r["peak_force"] * 1e3 for r in rows], "o-", label=f"{m:g} mg")
            for r in rows:  # runs that stopped are marked
                if r["status"] != "completed":
                    a1.plot(r["impact_velocity_m_per_s"], r["deepest_mm"] * 1e3, "kx")
        a1.set_ylabel("deepest tip depth (um; x: run stopped there)")
        a2.set_ylabel("peak force (mN)")
        for ax in (a1, a2):
            ax.set_xlabel("impact velocity (m/s)")


def depth_speed(scene_path, overrides, out: Path, overwrite: bool = False, quiet: bool = False) -> list[dict]:
    """The paper's Fig. 6: how deep the needle gets in 2.5 s at each Table 3 speed (0.2 mm/s "just penetrates the
    epidermis" in the paper). Each run ends at 2.5 s or at the scene's final depth; reported: the tip depth
    (prescribed: the travel), and what a designer means by "penetrates": the crack's extent and the layer cut."""
    base = load_scene(scene_path, overrides)
    variants = [(f"v{v}", [f"motion.velocity_mm_per_s={v}", "motion.final_time_s=2.5"],
                 dict(speed_mm_per_s=v, paper_speed_just_through_epidermis_mm_per_s=0.2))
                for v in TABLE3]
    table, results = _run_variants("depth_speed", variants, scene_path, overrides, out, overwrite, quiet)
    top = base.skin.layers[0].thickness_mm
    for row, result in zip(table, results):
        if result.rows:
            last = result.rows[-1]
            row.update(time_at_end_s=last["time_s"], tip_depth_at_end_mm=last["needle_depth_mm"],
                       crack_through_at_end_mm=last["crack_through_mm"],
                       damaged_depth_at_end_mm=last["crack_damaged_depth_mm"],
                       epidermis_punctured=last["crack_through_mm"] >= top - 1e-9)
    _write("depth_speed", table, out)
    return table


STUDIES: dict[str, Callable[..., list[dict]]] = {
    "tip-radius": tip_radius,
    "tip-shape": lambda s, o, out, overwrite=False, quiet=False: tip_radius(s, o, out, ("rounded-cone", "frustum"),
                                                                          overwrite, quiet),
    "depth-time": depth_time,
    "speed": speed,
    "impact": impact,
    "depth-speed": depth_speed,
}
